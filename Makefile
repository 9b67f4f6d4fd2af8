# Both targets create .venv and install the project into it the first time (or when
# pyproject.toml, setup.py or the board's C changes: the install compiles the C agent);
# after that they only run.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
STAMP := $(VENV)/.installed-stamp

.PHONY: bench test clean

$(STAMP): pyproject.toml setup.py $(wildcard board/*.[ch] board/host/*)
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e '.[test,cluster,parquet,smp]'
	touch $(STAMP)

bench: $(STAMP)
	$(VENV)/bin/mrs bench --jobs 2 --out out/bench

# two workers, one a core (pyproject's --dist loadgroup keeps the fault campaign on one)
test: $(STAMP)
	$(VENV)/bin/python -m pytest -n 2

clean:
	rm -rf $(VENV) out
