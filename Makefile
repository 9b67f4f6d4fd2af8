# Both targets create .venv and install the project into it the first time (or when
# pyproject.toml, setup.py or the board's C changes: the install compiles the C agent);
# after that they only run.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
STAMP := $(VENV)/.installed-stamp

.PHONY: bench test browser clean

$(STAMP): pyproject.toml setup.py $(wildcard board/*.[ch] board/host/*)
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e '.[test,cluster,parquet,smp]'
	touch $(STAMP)

bench: $(STAMP)
	$(VENV)/bin/mrs bench --jobs 2 --out out/bench

# the review page's tests drive a real Chromium (Playwright): Debian's, installed here when
# missing and the machine lets us; without one those tests are skipped, saying why
browser:
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && \
	  { apt-get install -y -qq --no-install-recommends chromium >/dev/null 2>&1 || \
	    { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq --no-install-recommends chromium >/dev/null 2>&1; }; }; } || \
	  echo "no Chromium could be installed: the review page's browser tests will be skipped"

# two workers, one a core (pyproject's --dist loadgroup keeps the fault campaign on one)
test: $(STAMP) browser
	$(VENV)/bin/python -m pytest -n 2

clean:
	rm -rf $(VENV) out
