"""The review page: one self-contained HTML file (plotly.js inlined: no network) that
shows rides side by side — ``mrs logs review`` for ride logs, ``mrs bench`` for its
scenarios' rides.

The page is built from plain data (``Review``): the rides with their setup, time series
(each drawn one trace per ride, all sharing one time axis: zoom one, the others follow;
hover one, a cursor line moves on all), histograms overlaid across rides, PSDs, events
(bottom-outs, fail-safe, parameter changes: lines on the time plots and rows of a table)
and the parameter diff. A ride list with a box per ride chooses which rides are drawn:
ticking one overlays it on every plot.

Each time series is decimated for drawing to ``COLUMNS`` pixel columns with each column's
minimum and maximum kept in time order (``decimate``): a peak, a bottom-out's travel,
is never dropped, and an hour of 1 kHz records draws as fast as a minute's.
"""
import html
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tools.errors import UserError

# plotly.js's basic bundle, npm's plotly.js-basic-dist-min 4.2.0 (MIT, its LICENSE beside it),
# kept in the repository: plotly (PyPI) inlines only the full bundle, which takes 1.8 s
# to start in headless Chromium on this project's 2-core machine against the basic one's
# 0.36 s, and the page needs no more than scatter and bar traces
PLOTLY_JS = "plotly-basic.min.js"
COLUMNS = 2000                  # pixel columns a time series is decimated to
DIGITS = 5                      # significant digits of the numbers in the page


@dataclass
class Review:
    title: str
    rides: list                          # [{"label": str, "info": {column: text}}]
    series: list = field(default_factory=list)     # [Plot] over time, linked
    histograms: list = field(default_factory=list)  # [Plot] of bars, overlaid
    spectra: list = field(default_factory=list)     # [Plot] log-log
    events: list = field(default_factory=list)      # [(ride index, t_s, kind, text)]
    diff: dict = None                    # parameter → [cell text per ride]
    selected: tuple = (0,)               # rides drawn when the page opens
    notes: list = field(default_factory=list)
    advice: dict = None                  # {"lines": [str], "header": [str], "rows": [[str]]}: mrs logs advise's


@dataclass
class Plot:
    name: str
    xlabel: str
    ylabel: str
    traces: list                         # [(ride index, x, y)]


def decimate(x, y, columns=COLUMNS):
    """(x, y) with at most 2·``columns`` points: per column of equal time, its minimum and
    its maximum, in time order."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = len(y)
    if n <= 2 * columns:
        return x, y
    edges = np.linspace(0, n, columns + 1).astype(np.int64)
    starts = edges[:-1]
    lo = np.minimum.reduceat(y, starts)
    hi = np.maximum.reduceat(y, starts)
    # where in each column its minimum and maximum lie, to keep them in time order
    col = np.repeat(np.arange(columns), np.diff(edges))
    i_lo = _arg_at(y, col, lo, starts)
    i_hi = _arg_at(y, col, hi, starts)
    first = np.minimum(i_lo, i_hi)
    second = np.maximum(i_lo, i_hi)
    idx = np.column_stack([first, second]).ravel()
    return x[idx], y[idx]


def _arg_at(y, col, value, starts):
    """Per column, the first index whose y equals the column's ``value``."""
    hit = np.flatnonzero(y == value[col])
    first = np.full(len(starts), -1, dtype=np.int64)
    cols = col[hit]
    keep = np.r_[True, cols[1:] != cols[:-1]]
    first[cols[keep]] = hit[keep]
    return np.where(first < 0, starts, first)          # a column of NaN (a gap): its first


def _round(v):
    """The values to DIGITS significant digits, as a list (NaN as null: a gap)."""
    v = np.asarray(v, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        mag = np.floor(np.log10(np.abs(v)))
    scale = 10.0 ** (DIGITS - 1 - np.where(np.isfinite(mag), mag, 0))
    out = np.round(v * scale) / scale
    return [a if a == a else None for a in out.tolist()]


def _plot_data(p, decimated):
    traces = []
    for ride, x, y in p.traces:
        if decimated:
            x, y = decimate(x, y)
        traces.append({"ride": ride, "x": _round(x), "y": _round(y)})
    return {"name": p.name, "xlabel": p.xlabel, "ylabel": p.ylabel, "traces": traces}


def data(review):
    """The page's data (what the page's script draws)."""
    return {"title": review.title, "rides": review.rides, "selected": list(review.selected),
            "series": [_plot_data(p, True) for p in review.series],
            "histograms": [_plot_data(p, False) for p in review.histograms],
            "spectra": [_plot_data(p, False) for p in review.spectra],
            "events": [{"ride": r, "t": float(f"{t:.6g}"), "kind": k, "text": text} for r, t, k, text in review.events],
            "diff": review.diff or {}, "notes": review.notes, "advice": review.advice}


def plotly_js():
    """plotly.js's basic bundle (scatter and bar traces, every axis type), inlined so that
    the page opens offline."""
    return (Path(__file__).parent / "plotly" / PLOTLY_JS).read_text(encoding="utf-8")


def render(review):
    """The whole page as text."""
    payload = json.dumps(data(review), separators=(",", ":"), allow_nan=False)
    return PAGE.format(title=html.escape(review.title), plotly=plotly_js(),
                       data=payload.replace("</", "<\\/"), script=SCRIPT, style=STYLE)


def check_out(path, inputs=(), option="--out"):
    """One line when ``path`` is one of ``inputs``, a file that is not a review page, or
    in a folder that is not there: before any work is done for it."""
    path = Path(path)
    if any(path.resolve() == Path(i).resolve() for i in inputs):
        raise UserError(f"{option} {path}: that is one of the rides read; choose another file")
    if path.is_file() and not _is_page(path):
        raise UserError(f"{option} {path}: that file is there and is not a review page; choose another file")
    if not path.resolve().parent.is_dir():
        raise UserError(f"{option} {path}: cannot write (no folder {path.parent})")
    return path


def write(review, path, inputs=(), option="--out"):
    """Write the page to ``path`` whole or not at all (a temporary file renamed over
    it); one line when it would overwrite one of ``inputs`` or cannot be written."""
    path = check_out(path, inputs, option)
    text = render(review)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", suffix=".html.part")
    except OSError as e:
        raise UserError(f"{option} {path}: cannot write ({e.strerror})") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)             # as a file opened for writing would be
        os.replace(tmp, path)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise UserError(f"{option} {path}: cannot write ({e.strerror})") from None
    return path.stat().st_size


def _is_page(path):
    """Whether ``path`` holds a page this module wrote (which a new review may replace)."""
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError:
        return False
    return head.startswith(b"<!DOCTYPE html>") and b'<meta name="generator" content="mrs review">' in head


STYLE = """
body { font-family: system-ui, sans-serif; margin: 1em 2em; color: #222; }
h1 { font-size: 1.4em; } h2 { font-size: 1.1em; margin-top: 1.5em; }
table { border-collapse: collapse; font-size: 0.9em; }
td, th { border-bottom: 1px solid #ddd; padding: 0.2em 0.7em; text-align: left; }
.plot { width: 100%; height: 260px; }
.half { display: inline-block; width: 49%; height: 320px; }
.swatch { display: inline-block; width: 1em; height: 0.8em; margin-right: 0.3em; }
.note { color: #a40; }
"""

PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><meta name="generator" content="mrs review"><title>{title}</title>
<style>{style}</style>
<script>{plotly}</script>
</head><body>
<h1>{title}</h1>
<div id="notes"></div>
<h2>Rides</h2><table id="ride-list"></table>
<h2>Over time</h2><div id="series"></div>
<h2>Events</h2><table id="events"></table>
<h2>Histograms</h2><div id="histograms"></div>
<h2>Spectra</h2><div id="spectra"></div>
<h2>Parameter diff</h2><table id="param-diff"></table>
<div id="advice-section"><h2>Advice: the ride ridden again</h2><p id="advice-lines"></p><table id="advice"></table></div>
<script id="review-data" type="application/json">{data}</script>
<script>{script}</script>
</body></html>
"""

SCRIPT = r"""
"use strict";
const T0 = performance.now();
const D = JSON.parse(document.getElementById("review-data").textContent);
const PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
                 "#7f7f7f", "#bcbd22", "#17becf"];
const colour = i => PALETTE[i % PALETTE.length];
const DASH = {"bottom-out": "solid", "fail-safe": "dash", "parameter": "dot"};   // the line's kind
const selected = new Set(D.selected);
const timePlots = [], allPlots = [];
const following = new Set();                 // plots being moved to another's zoom
let cursorX = null;
window.review = {cursor: () => cursorX, selected: () => [...selected].sort((a, b) => a - b),
                 timePlots, allPlots, ready: false};

function cell(row, text, tag = "td") {
  const c = document.createElement(tag); c.textContent = text; row.appendChild(c); return c;
}

function rideList() {
  const t = document.getElementById("ride-list");
  const cols = [...new Set(D.rides.flatMap(r => Object.keys(r.info)))];
  const head = t.insertRow(); cell(head, "", "th"); cell(head, "ride", "th");
  cols.forEach(c => cell(head, c, "th"));
  D.rides.forEach((r, i) => {
    const row = t.insertRow();
    const box = document.createElement("input");
    box.type = "checkbox"; box.id = "ride-" + i; box.checked = selected.has(i);
    box.addEventListener("change", () => { box.checked ? selected.add(i) : selected.delete(i); redraw(); });
    row.insertCell().appendChild(box);
    const name = row.insertCell();
    const sw = document.createElement("span"); sw.className = "swatch"; sw.style.background = colour(i);
    name.appendChild(sw); name.appendChild(document.createTextNode(r.label));
    cols.forEach(c => cell(row, r.info[c] === undefined ? "" : String(r.info[c])));
  });
}

function eventShapes() {
  return D.events.filter(e => selected.has(e.ride)).map(e => ({
    type: "line", xref: "x", yref: "paper", x0: e.t, x1: e.t, y0: 0, y1: 1, name: e.kind,
    line: {color: colour(e.ride), width: 1.5, dash: DASH[e.kind] || "dot"}}));
}

function shapes() {
  const s = eventShapes();
  if (cursorX !== null)
    s.push({type: "line", name: "cursor", xref: "x", yref: "paper", x0: cursorX, x1: cursorX,
            y0: 0, y1: 1, line: {color: "#000", width: 1}});
  return s;
}

function traces(p, mode) {
  return p.traces.map(t => ({
    x: t.x, y: t.y, name: D.rides[t.ride].label, type: mode === "bar" ? "bar" : "scatter",
    mode: "lines", opacity: mode === "bar" ? 0.55 : 1, visible: selected.has(t.ride),
    line: {color: colour(t.ride), width: 1}, marker: {color: colour(t.ride)}, meta: t.ride}));
}

function layout(p, kind) {
  const l = {margin: {l: 60, r: 20, t: 30, b: 40}, title: {text: p.name, font: {size: 13}},
             xaxis: {title: {text: p.xlabel}}, yaxis: {title: {text: p.ylabel}}, showlegend: false,
             hovermode: "x"};
  if (kind === "time") l.shapes = shapes();
  if (kind === "bar") l.barmode = "overlay";
  if (kind === "log") { l.xaxis.type = "log"; l.yaxis.type = "log"; }
  return l;
}

function draw(container, plots, kind, cls) {
  const box = document.getElementById(container);
  return Promise.all(plots.map((p, k) => {
    const div = document.createElement("div");
    div.className = cls; div.id = container + "-" + k; div.dataset.name = p.name; box.appendChild(div);
    allPlots.push(div);
    if (kind === "time") timePlots.push(div);
    return Plotly.newPlot(div, traces(p, kind), layout(p, kind), {responsive: true, displaylogo: false})
      .then(() => { if (kind === "time") link(div); });
  }));
}

function link(div) {
  div.on("plotly_hover", ev => { if (ev.points.length) moveCursor(ev.points[0].x); });
  div.on("plotly_relayout", ev => {
    if (following.has(div)) return;            // its own relayout by another plot's zoom
    const range = ev["xaxis.range"] || (ev["xaxis.range[0]"] !== undefined
      ? [ev["xaxis.range[0]"], ev["xaxis.range[1]"]] : null);
    const upd = ev["xaxis.autorange"] ? {"xaxis.autorange": true} : (range ? {"xaxis.range": range} : null);
    if (!upd) return;
    timePlots.filter(d => d !== div).forEach(d => {
      following.add(d);
      Plotly.relayout(d, upd).finally(() => following.delete(d));
    });
  });
}

function moveCursor(x) {
  cursorX = x;
  return Promise.all(timePlots.map(d => Plotly.relayout(d, {shapes: shapes()})));
}
window.review.moveCursor = moveCursor;

function redraw() {
  allPlots.forEach(d => Plotly.restyle(d, {visible: d.data.map(t => selected.has(t.meta))}));
  timePlots.forEach(d => Plotly.relayout(d, {shapes: shapes()}));
  eventTable();
}

function eventTable() {
  const t = document.getElementById("events");
  t.innerHTML = "";
  const head = t.insertRow(); ["ride", "t (s)", "event", ""].forEach(h => cell(head, h, "th"));
  D.events.filter(e => selected.has(e.ride)).forEach(e => {
    const row = t.insertRow(); row.className = "event " + e.kind;
    cell(row, D.rides[e.ride].label); cell(row, e.t.toFixed(3)); cell(row, e.kind); cell(row, e.text);
    row.addEventListener("click", () => moveCursor(e.t));
  });
}

function diffTable() {
  const t = document.getElementById("param-diff");
  const names = Object.keys(D.diff);
  if (!names.length) { cell(t.insertRow(), "no parameter differs between the rides"); return; }
  const head = t.insertRow(); cell(head, "parameter", "th");
  D.rides.forEach(r => cell(head, r.label, "th"));
  names.forEach(n => {
    const row = t.insertRow(); row.className = "param"; row.dataset.param = n; cell(row, n);
    D.diff[n].forEach(v => cell(row, v));
  });
}

function adviceTable() {
  const section = document.getElementById("advice-section");
  if (!D.advice) { section.style.display = "none"; return; }
  D.advice.lines.forEach(l => { const p = document.createElement("p"); p.textContent = l;
                                document.getElementById("advice-lines").appendChild(p); });
  const t = document.getElementById("advice");
  const head = t.insertRow(); D.advice.header.forEach(h => cell(head, h, "th"));
  D.advice.rows.forEach(r => { const row = t.insertRow(); row.className = "advice"; r.forEach(v => cell(row, v)); });
}

document.getElementById("notes").innerHTML = "";
D.notes.forEach(n => { const p = document.createElement("p"); p.className = "note"; p.textContent = n;
                       document.getElementById("notes").appendChild(p); });
rideList(); eventTable(); diffTable(); adviceTable();
Promise.all([draw("series", D.series, "time", "plot"), draw("histograms", D.histograms, "bar", "half"),
             draw("spectra", D.spectra, "log", "half")]).then(() => {
  window.review.drawnMs = performance.now(); window.review.scriptMs = T0; window.review.ready = true; });
"""
