"""Logs carry their setup: the setup page's bytes at the offsets docs/logs.md gives, the
firmware writing the table at a ride's start and each change at the tick it took effect
(in process, and over the wire with ``mrs param set`` during a ride), old logs still
read, a later format named, and the exports keeping the setup."""
import csv
import json
import struct

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import hal
from firmware.params import BY_NAME, STRATEGIES, TABLE
from protocol import ridelog as R
from tests.emulators import Emulator
from tools.logs import ride_export, ridefile

pytestmark = pytest.mark.timeout(300)


@given(entries=st.lists(st.tuples(st.integers(0, 2 ** 32 - 1), st.integers(0, 255),
                                  st.integers(-2 ** 31, 2 ** 31 - 1)), max_size=R.SETUP_MAX),
       form=st.sampled_from([R.SETUP_START, R.SETUP_CHANGE]), image=st.binary(min_size=32, max_size=32),
       slot=st.sampled_from([0, 1, R.NO_SLOT]))
def test_a_setup_page_is_the_documented_bytes_and_decodes_back(entries, form, image, slot):
    info = R.Info(1234, 1_000_434, 1000, 5, revision=2)
    raw = R.setup_page(77, 9, 3, info, R.Setup(form, image, slot, entries))
    assert len(raw) == R.PAGE_SIZE and R.intact(raw)
    # docs/logs.md: kind at byte 4, ride at 6, index at 12, entries at 20; the payload at 64
    assert raw[:4] == b"MRL1" and raw[4] == 3 and struct.unpack_from("<H", raw, 6)[0] == 9
    assert struct.unpack_from("<I", raw, 12)[0] == 3 and struct.unpack_from("<H", raw, 20)[0] == len(entries)
    assert raw[64] == form and raw[65:97] == image and raw[97] == slot
    for j, (t, pid, v) in enumerate(entries):
        assert struct.unpack_from("<IBi", raw, 98 + 9 * j) == (t, pid, v)
    page = R.decode_page(raw)
    assert page.head.kind == R.KIND_SETUP and page.records == []
    assert (page.setup.form, page.setup.image_hash, page.setup.slot, page.setup.entries) == \
        (form, image, slot, tuple(entries))


def test_a_page_holds_at_most_setup_max_entries():
    with pytest.raises(ValueError, match="a page holds"):
        R.setup_page(0, 1, 0, R.Info(0, 1, 1000, 1), R.Setup(R.SETUP_CHANGE, entries=[(0, 1, 0)] * (R.SETUP_MAX + 1)))
    assert R.SETUP_MAX * R.SETUP_ENTRY.size + R.SETUP_HEAD.size <= R.CRC_AT - R.HEADER
    assert len(TABLE) <= R.SETUP_MAX                      # the whole table fits the start page


def test_a_ride_starts_with_the_whole_table_and_notes_each_change_at_its_tick(two_rides):
    _, files, changed = two_rides
    first, second = (ridefile.load(f) for f in files)
    assert first.setup["strategy"] == STRATEGIES.index("skyhook-cont") and first.strategy_name == "skyhook-cont"
    assert set(first.setup) == {p.name for p in TABLE}
    assert first.setup["sky_gain"] == 500 and first.changes == []
    assert second.setup["sky_gain"] == 900
    assert len(second.changes) == 1
    tick, name, value = second.changes[0]
    assert (name, value) == ("sky_gain", 1200)
    assert changed <= tick <= changed + 2                  # the pass that saw it: within a tick or two
    assert second.setup_at(tick - 1)["sky_gain"] == 900 and second.setup_at(tick)["sky_gain"] == 1200
    # the bench's boards run the firmware without a bootloader: no image, no slot
    assert first.image_hash is None and first.slot is None
    assert first.revision == 2 and first.version == (0, 7, 0)
    # the setup pages are pages of the ride: the first one is the start's
    assert R.parse_scan(files[0].read_bytes()[:R.SCAN.size]).kind == R.KIND_SETUP


def without_setup(data):
    """A ride's bytes with its setup pages left out: what a firmware before them wrote."""
    pages = [data[i:i + R.PAGE_SIZE] for i in range(0, len(data), R.PAGE_SIZE)]
    return b"".join(p for p in pages if R.parse_scan(p).kind != R.KIND_SETUP)


def test_a_log_without_setup_pages_still_reads(two_rides, tmp_path, mrs_here):
    _, files, _ = two_rides
    new = ridefile.load(files[1])
    old = ridefile.decode(without_setup(files[1].read_bytes()))
    assert old.setup is None and old.changes == [] and old.warnings == []
    assert (old.ticks == new.ticks).all() and (old.codes == new.codes).all() and (old.ma == new.ma).all()
    assert old.strategy_name == "skyhook-cont"                # from its records
    path = tmp_path / "old.bin"
    path.write_bytes(without_setup(files[1].read_bytes()))
    code, out, err = mrs_here("logs", "export", path, "--format", "csv")
    assert code == 0 and "holds no setup" in out


def test_a_later_format_is_named_and_the_rest_still_read(two_rides, tmp_path, mrs_here):
    _, files, _ = two_rides
    data = bytearray(files[0].read_bytes())
    later = bytearray(data[R.PAGE_SIZE:2 * R.PAGE_SIZE])
    later[:4] = b"MRL2"
    mixed = tmp_path / "mixed.bin"
    mixed.write_bytes(bytes(data[:R.PAGE_SIZE]) + bytes(later) + bytes(data[2 * R.PAGE_SIZE:]))
    rf = ridefile.load(mixed)
    assert any("page 1: log format 2, newer than this mrs reads (1): update mrs" in w for w in rf.warnings)
    all_later = tmp_path / "later.bin"
    all_later.write_bytes(bytes(later) * 3)
    code, out, err = mrs_here("logs", "export", all_later, "--format", "csv")
    assert code == 2 and "log format 2, newer than this mrs reads (1): update mrs" in err
    assert err.count("\n") == 1


def test_exports_keep_the_setup(two_rides, tmp_path, mrs_here):
    _, files, _ = two_rides
    rf = ridefile.load(files[1])
    out = tmp_path / "r2.csv"
    code, text, err = mrs_here("logs", "export", files[1], "--format", "csv", "--out", out)
    assert code == 0 and "r2.setup.csv" in text
    rows = list(csv.DictReader(open(tmp_path / "r2.setup.csv")))
    start = {r["parameter"]: int(r["value"]) for r in rows if r["when"] == "start"}
    assert start == rf.setup
    change = [r for r in rows if r["when"] == "change"]
    assert [(int(r["tick"]), r["parameter"], int(r["value"])) for r in change] == rf.changes
    assert {r["parameter"]: r["value"] for r in rows if r["when"] == "ride"}["board_revision"] == "2"
    npz = tmp_path / "r2.npz"
    assert mrs_here("logs", "export", files[1], "--format", "npz", "--out", npz)[0] == 0
    kept = json.loads(str(np.load(npz)["setup_json"]))
    assert kept["parameters"] == rf.setup and kept["changes"][0]["parameter"] == "sky_gain"
    pq = pytest.importorskip("pyarrow.parquet")
    parquet = tmp_path / "r2.parquet"
    assert mrs_here("logs", "export", files[1], "--format", "parquet", "--out", parquet)[0] == 0
    meta = json.loads(pq.read_schema(parquet).metadata[b"mrs.setup"])
    assert meta["parameters"]["sky_gain"] == 900 and meta["changes"][0]["value"] == 1200
    assert meta["strategy"] == "skyhook-cont" and meta["firmware"] == "0.7.0"


def test_list_shows_the_strategy_and_what_changed(two_rides, mrs_here):
    folder, _, _ = two_rides
    code, out, err = mrs_here("logs", "list", "--board-dir", folder / "board")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].split()[5] == "strategy"
    assert lines[1].split()[5] == "skyhook-cont"
    # ride 1 against the firmware's defaults, ride 2 against ride 1
    assert lines[2].strip() == "changed: strategy skyhook-cont"
    assert lines[4].strip() == "changed: sky_gain 900 uA/mm/s"
    listed = json.loads(mrs_here("logs", "list", "--board-dir", folder / "board", "--json")[1])["rides"]
    assert listed[1]["changed"] == {"sky_gain": 900} and listed[1]["strategy"] == "skyhook-cont"
    defaults = {p.name: p.default for p in TABLE}
    assert listed[0]["changed"] == {n: v for n, v in listed[0]["setup"].items() if defaults[n] != v}


def test_a_change_over_the_wire_during_a_ride_is_in_its_log(tmp_path, mrs_here):
    """``mrs param set`` on a board in app mode while log_auto's ride records; the ride
    downloaded over the link says when."""
    e = Emulator(tmp_path / "board", "--mode", "app", "--board", "rev2")
    try:
        for _ in range(100):                   # the boot scan done and log_auto's ride started
            code, out, _ = mrs_here("logs", "list", "--port", e.url, "--json")
            if code == 0 and any(r["state"] == "recording" for r in json.loads(out)["rides"]):
                break
        else:
            raise AssertionError("log_auto's ride never started")
        assert mrs_here("param", "set", "--port", e.url, "sky_gain", "777")[0] == 0
        assert mrs_here("logs", "stop", "--port", e.url)[0] == 0
        code, out, err = mrs_here("logs", "list", "--port", e.url, "--json")
        assert code == 0, err
        ride = json.loads(out)["rides"][-1]
        assert ride["setup"]["sky_gain"] == BY_NAME["sky_gain"].default
        assert mrs_here("logs", "download", "--port", e.url, str(ride["ride"]), "--out", tmp_path / "dl")[0] == 0
        code, status, err = mrs_here("deploy", "--port", e.url, "--status")
        assert code == 0, err
    finally:
        e.stop()
    # the emulator boots its firmware through the bootloader: the image running is logged
    active = next(line.split() for line in status.splitlines() if "active" in line)
    rf = ridefile.load(tmp_path / "dl" / f"ride-{ride['ride']:04d}.bin")
    assert [(n, v) for _, n, v in rf.changes] == [("sky_gain", 777)]
    assert 0 < rf.changes[0][0] <= len(rf.ticks) * (rf.ticks[1] - rf.ticks[0]) + 5
    assert rf.revision == 2
    assert (rf.image_hash.hex(), rf.slot) == (active[-1], "AB".index(active[0]))


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_ride_export_setup_is_json_for_any_changes(data):
    """The setup exported is plain JSON for whatever the log holds (unknown ids of a newer
    firmware by number)."""
    changes = data.draw(st.lists(st.tuples(st.integers(0, 10 ** 6), st.sampled_from(
        [p.name for p in TABLE] + ["param 200"]), st.integers(-2 ** 31, 2 ** 31 - 1)), max_size=5))
    rf = ridefile.RideFile(ride=1, start_tick=0, period_ns=1_000_000, rate_hz=200, version=(0, 7, 0),
                           ticks=np.zeros(0), codes=np.zeros((0, 8)), zero=np.zeros((0, 8)), ma=np.zeros(0),
                           dac=np.zeros(0), strategy=np.zeros(0), faults=np.zeros(0), pages=1, last=True,
                           setup={"strategy": 4}, changes=changes)
    back = json.loads(json.dumps(ride_export.setup(rf)))
    assert [(c["tick"], c["parameter"], c["value"]) for c in back["changes"]] == changes
    assert back["strategy"] == "skyhook"


def test_a_change_on_the_menu_during_a_ride_is_in_its_log(tmp_path):
    """A rider edits sky_gain on the board's keys while log_auto's ride records: the ride
    says to what and when (between the press of OK and the end of its debounce)."""
    from emulator.board import EmulatedBoard
    from firmware.app import main as firmware
    from firmware.ui.keys import DEBOUNCE_MS

    board = EmulatedBoard(tmp_path, seed=3)
    board.boot(firmware)
    app = board.main_loop.__self__
    board.run(0.3)

    def press(mask):
        board.press(mask, hold_s=0.06)
        board.run(0.15)
    for key in ["OK", "DOWN", "OK"] + ["DOWN"] * TABLE.index(BY_NAME["sky_gain"]) + ["OK", "UP"]:
        press(getattr(hal, f"BTN_{key}"))
    assert board.lcd_text()[0] == "sky_gain?       "
    ride = app.logger.recording
    before = app.ticks - ride.start_tick
    press(hal.BTN_OK)
    after = app.ticks - ride.start_tick
    changed = app.params["sky_gain"]
    assert changed != BY_NAME["sky_gain"].default
    app.logger.stop()
    board.run(0.1)
    rf = ridefile.decode(b"".join(board.dataflash_chip.page(p) for p in ride.pages))
    assert [(n, v) for _, n, v in rf.changes] == [("sky_gain", changed)]
    assert before + DEBOUNCE_MS <= rf.changes[0][0] <= after
    board.close()


def test_changes_fill_pages_and_none_waits_longer_than_the_hold(tmp_path):
    """At 10 Hz no record page is due for seconds: 150 changes, one a pass, go out as a
    page when SETUP_MAX are waiting and the rest SETUP_HOLD_S after the first of them,
    before the ride stops; each at its own tick, in order."""
    from firmware import logger as logger_module
    from tests.firmware.test_logger import board_on, until_ready
    from firmware.app import main as firmware

    board = board_on(tmp_path, log_hz=10)
    board.boot(firmware)
    app = until_ready(board)
    board.run(0.05)
    ride = app.logger.recording
    ticks = []
    for i in range(150):
        app.params.set("sky_gain", 600 + i)
        board.frame()
        ticks.append(app.ticks - ride.start_tick)

    def setup_pages():
        return [p for p in ride.pages if R.parse_scan(bytes(board.dataflash_chip.page(p))).kind == R.KIND_SETUP]
    board.run(0.2)
    assert len(setup_pages()) == 2                           # the start's, and SETUP_MAX changes
    board.run(logger_module.SETUP_HOLD_S)
    assert len(setup_pages()) == 3                           # the rest, held no longer
    app.logger.stop()
    board.run(0.1)
    rf = ridefile.decode(b"".join(board.dataflash_chip.page(p) for p in ride.pages))
    assert [v for _, _, v in rf.changes] == [600 + i for i in range(150)]
    got = [t for t, _, _ in rf.changes]
    assert got == sorted(got) and all(t - 2 <= g <= t for g, t in zip(got, ticks))
    board.close()
