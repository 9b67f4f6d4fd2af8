"""The review page in a real browser: Playwright driving headless Chromium (Debian's,
which ``make test`` installs where it can) on ``mrs logs review`` of two emulated rides —
no console errors, every plot drawn with a trace per ride that has the signal, ticking a
ride overlays it, the cursor moves on every linked plot and a zoom on one moves them all,
the parameter diff lists exactly the parameter changed; an hour's log opens in under 3 s.
And the drawing's decimation (min and max per pixel column) against the records."""
import shutil
import time

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tests.ride_files import repeated
from tools.review import page as review_page
from tools.logs import ridefile

pytestmark = pytest.mark.timeout(300)
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
TIME_PLOTS = ("travel", "shaft velocity", "coil current", "saddle acceleration", "bars acceleration",
              "front axle acceleration", "rear axle acceleration")


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("no Chromium on this machine (make test installs Debian's where it can: apt-get as root)")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=ARGS)
        yield b
        b.close()


def opened(browser, path):
    """A page on ``path`` once its plots are drawn, and the errors it logged."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(path.as_uri())
    page.wait_for_function("window.review && window.review.ready", timeout=30_000)
    return page, errors


@pytest.fixture(scope="module")
def review(two_rides, tmp_path_factory):
    from tools import cli
    _, files, _ = two_rides
    out = tmp_path_factory.mktemp("review") / "review.html"
    assert cli.main(["logs", "review", *map(str, files), "--out", str(out)]) == 0
    return out


def plots(page):
    return page.evaluate("window.review.allPlots.map(d => ({id: d.id, name: d.dataset.name, "
                         "traces: d.data.length, visible: d.data.filter(t => t.visible === true).length}))")


def test_every_plot_is_drawn_a_trace_a_ride_without_errors(browser, review):
    page, errors = opened(browser, review)
    drawn = plots(page)
    names = [p["name"] for p in drawn]
    assert names == [*TIME_PLOTS, "travel", "shaft velocity", "saddle acceleration PSD"]
    assert all(p["traces"] == 2 for p in drawn), drawn          # two rev-2 rides: each has every signal
    assert all(p["visible"] == 1 for p in drawn)                 # the first ride drawn at first
    assert page.locator("#ride-list tr").count() == 3            # a header and a row a ride
    assert errors == []
    page.close()


def test_ticking_a_ride_overlays_it_everywhere(browser, review):
    page, errors = opened(browser, review)
    events = page.locator("#events tr.event.parameter").count()
    page.click("#ride-1")
    page.wait_for_function("window.review.allPlots.every(d => d.data.filter(t => t.visible === true).length === 2)")
    assert page.evaluate("window.review.selected()") == [0, 1]
    # ride 2's change of sky_gain joins the events, and its line the time plots
    assert page.locator("#events tr.event.parameter").count() == events + 1
    shapes = page.evaluate("window.review.timePlots[0].layout.shapes.filter(s => s.name === 'parameter').length")
    assert shapes == 1
    page.click("#ride-0")
    page.wait_for_function("window.review.allPlots.every(d => d.data.filter(t => t.visible === true).length === 1)")
    assert page.evaluate("window.review.allPlots.every(d => d.data[1].visible === true)")
    assert errors == []
    page.close()


def test_the_events_are_marked_on_the_plots_and_listed(browser, review, two_rides):
    """Ride 1's bottom-outs (root-garden), and with ride 2 ticked its fail-safe (the
    saddle sensor disconnected at 7 s) and its change of sky_gain: a row each and a line
    on every time plot."""
    from tools.logs import ride_travel
    _, files, _ = two_rides
    first, second = (ridefile.load(f) for f in files)
    full, stop = ride_travel.limits("g-zero")
    bottoms = [len(ride_travel.stop_entries(rf.stroke_mm, stop)) for rf in (first, second)]
    page, errors = opened(browser, review)

    def marked(kind):
        rows = page.locator(f"#events tr.event.{kind}").count()
        lines = page.evaluate(f"window.review.timePlots.map(d => d.layout.shapes.filter(s => s.name === '{kind}').length)")
        return rows, lines
    assert bottoms[0] >= 1
    assert marked("bottom-out") == (bottoms[0], [bottoms[0]] * len(TIME_PLOTS))
    assert marked("fail-safe") == (0, [0] * len(TIME_PLOTS))
    page.click("#ride-1")
    page.wait_for_function("window.review.selected().length === 2")
    assert marked("bottom-out")[0] == sum(bottoms)
    rows, lines = marked("fail-safe")
    assert rows >= 1 and lines == [rows] * len(TIME_PLOTS)
    when = page.evaluate("[...document.querySelectorAll('#events tr.event.fail-safe')].map(r => +r.cells[1].textContent)")
    assert 7.0 <= when[0] < 7.6 and "saddle_z" in page.locator("#events tr.event.fail-safe").first.text_content()
    assert marked("parameter") == (1, [1] * len(TIME_PLOTS))
    assert errors == []
    page.close()


def test_the_cursor_and_the_zoom_move_on_every_linked_plot(browser, review):
    page, errors = opened(browser, review)
    page.locator("#series-3").hover()                          # the saddle's plot, at its middle
    page.wait_for_function("window.review.cursor() !== null")
    x = page.evaluate("window.review.cursor()")
    assert 2.0 < x < 8.0                                       # about the middle of a 10 s ride
    cursors = page.evaluate("window.review.timePlots.map(d => d.layout.shapes"
                            ".filter(s => s.name === 'cursor').map(s => s.x0))")
    assert cursors == [[x]] * len(TIME_PLOTS)
    page.evaluate("Plotly.relayout(window.review.timePlots[2], {'xaxis.range': [3, 4]})")
    page.wait_for_function("window.review.timePlots.every(d => d.layout.xaxis.range[0] === 3)")
    ranges = page.evaluate("window.review.timePlots.map(d => d.layout.xaxis.range)")
    assert ranges == [[3, 4]] * len(TIME_PLOTS)
    assert errors == []
    page.close()


def test_the_parameter_diff_lists_exactly_what_changed(browser, review):
    page, _ = opened(browser, review)
    rows = page.evaluate("[...document.querySelectorAll('#param-diff tr.param')]"
                         ".map(r => [...r.cells].map(c => c.textContent))")
    assert rows == [["sky_gain", "500 uA/mm/s", "900 uA/mm/s → 1200 uA/mm/s at 5 s"]]
    page.close()


def test_an_hours_log_opens_in_under_3_s(browser, two_rides, tmp_path):
    from tools import cli
    _, files, _ = two_rides
    long = tmp_path / "hour.bin"
    long.write_bytes(repeated(files[0].read_bytes(), 360))
    rf = ridefile.load(long)
    assert 59.5 * 60 < rf.duration_s < 61 * 60
    out = tmp_path / "hour.html"
    assert cli.main(["logs", "review", str(long), "--out", str(out)]) == 0
    assert out.stat().st_size <= 10e6
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    t = time.perf_counter()
    page.goto(out.as_uri())
    page.wait_for_function("window.review && window.review.ready", timeout=30_000)
    seconds = time.perf_counter() - t
    assert seconds < 3.0, seconds
    # every column's extreme is kept: the hour's deepest stroke is on the page
    top = page.evaluate("Math.max(...window.review.timePlots[0].data[0].y)")
    assert top == pytest.approx(float(rf.stroke_mm.max()), rel=1e-4)
    page.close()


def test_the_bench_report_opens_on_the_same_page(browser, tmp_path):
    from tools import cli
    out = tmp_path / "bench"
    assert cli.main(["bench", "--scenario", "bump-50", "--strategy", "passive-soft", "skyhook", "onoff",
                     "--duration", "1.2", "--out", str(out)]) == 0
    page, errors = opened(browser, out / "review-bump-50.html")
    drawn = plots(page)
    assert len(drawn) == 4 + 2 + 1 and all(p["traces"] == 3 for p in drawn)
    assert page.locator("#ride-list tr").count() == 4
    page.locator("#series-0").hover()
    page.wait_for_function("window.review.cursor() !== null")
    assert errors == []
    page.close()


@settings(max_examples=100, deadline=None)
@given(n=st.integers(1, 30_000), columns=st.integers(1, 500), seed=st.integers(0, 2 ** 32 - 1))
def test_decimation_keeps_every_columns_extremes_in_time_order(n, columns, seed):
    rng = np.random.default_rng(seed)
    x = np.arange(n) * 0.005
    y = np.cumsum(rng.normal(size=n)) + (rng.random(n) < 0.001) * 50
    dx, dy = review_page.decimate(x, y, columns)
    assert len(dx) <= max(n, 2) and len(dx) <= max(2 * columns, n if n <= 2 * columns else 0)
    assert np.all(np.diff(dx) >= 0)
    if n > 2 * columns:
        edges = np.linspace(0, n, columns + 1).astype(int)
        for a, b, k in zip(edges[:-1], edges[1:], range(columns)):
            assert {dy[2 * k], dy[2 * k + 1]} == {y[a:b].min(), y[a:b].max()}
        at = np.round(dx / 0.005).astype(int)              # the samples kept are the records'
        assert (y[at] == dy).all()
    else:
        assert (dy == y).all()


def test_the_advice_is_a_section_of_the_review_page(browser, two_rides, tmp_path):
    from tools import cli
    from tools.bench import suite
    _, files, _ = two_rides
    advised, plain = tmp_path / "advised.html", tmp_path / "plain.html"
    assert cli.main(["logs", "advise", str(files[0]), "--speed", "4", "--jobs", "1", "--generations", "0",
                     "--review", str(advised)]) == 0
    page, errors = opened(browser, advised)
    rows = page.eval_on_selector_all("#advice tr.advice", "rs => rs.map(r => r.cells[2].textContent)")
    assert sorted(rows) == sorted(suite.pick_strategies(None)) and not errors
    assert "on this ride" in page.inner_text("#advice-lines")
    page.close()
    assert cli.main(["logs", "review", str(files[0]), "--out", str(plain)]) == 0
    page, errors = opened(browser, plain)
    assert page.eval_on_selector("#advice-section", "s => s.style.display") == "none" and not errors
    page.close()
