"""The board's panel: keys debounced from bouncing contacts, the menu a rider walks with
them, the LCD kept within the HD44780's timing and re-initialised after a reset, and the
LCD_READ, BUTTON and TELEMETRY services."""
import pytest
from hypothesis import given, settings, strategies as st

import hal
from emulator.board import EmulatedBoard
from firmware import calibration
from firmware.app import main as firmware
from firmware.params import BY_NAME, STRATEGIES, TABLE
from firmware.ui import keys as K
from firmware.ui.display import CHARS_PER_PASS
from firmware.ui.menu import ITEMS, number
from protocol import commands as C
from protocol.commands import Cmd, Status
from tests.firmware.test_log_service import Host

UP, DOWN, OK, BACK = hal.BTN_UP, hal.BTN_DOWN, hal.BTN_OK, hal.BTN_BACK


@pytest.mark.parametrize("bounce_ms", [2, 7, 15])
def test_a_bouncing_contact_is_one_press_taken_when_it_has_held(bounce_ms):
    keys = K.Keys()
    chatter = [(t // 2) % 2 for t in range(bounce_ms)] + [1]          # ms by ms, then held
    levels = chatter + [1] * 60 + [(t // 2 + 1) % 2 for t in range(bounce_ms)] + [0] * 60
    timed = [(t, e) for t, level in enumerate(levels) for e in keys.sample(level, t)]
    settled = max(t for t in range(1, len(chatter)) if chatter[t] != chatter[t - 1])   # last change
    assert timed == [(settled + K.DEBOUNCE_MS, (UP, 0))]


def test_a_held_key_repeats_faster_steps_after_a_while():
    keys = K.Keys()
    timed = [(t, e) for t in range(0, 6000, 5) for e in keys.sample(DOWN, t)]
    press_at = K.DEBOUNCE_MS                            # steady since 0: a press at 20 ms
    repeats_at = range(press_at + K.REPEAT_AFTER_MS, 6000, K.REPEAT_MS)
    assert timed == [(press_at, (DOWN, 0))] + [(t, (DOWN, n + 1)) for n, t in enumerate(repeats_at)]
    assert [K.step(n) for n in (0, 10, 11, 30, 31)] == [1, 1, 10, 10, 100]
    assert keys.sample(0, 6000) == [] and keys.sample(0, 6000 + K.DEBOUNCE_MS) == [] and keys.held == {}


def test_numbers_in_their_units_with_integers_only():
    assert [number(700, -3), number(265, -1), number(-38, -1), number(-5, -3), number(12, 0)] == \
        ["0.700", "26.5", "-3.8", "-0.005", "12"]


@pytest.fixture
def board(tmp_path):
    b = EmulatedBoard(tmp_path, seed=3)
    b.boot(firmware)
    b.run(0.3)
    return b


def press(board, mask, hold=0.06, gap=0.09):
    """A finger on the emulated keypad: its contacts bounce."""
    board.press(mask, hold_s=hold)
    board.run(hold + gap)


def test_the_lcd_shows_home_and_is_written_a_few_characters_a_pass(board):
    app = board.main_loop.__self__
    assert board.lcd_text() == [f"{app.strategy_name:<16}", f"{app.ma:4d}mA R1".ljust(16)]
    chip = board.lcd_chip
    writes = []
    write = board.lcd.write
    board.lcd.write = lambda row, col, text: writes.append(len(text)) or write(row, col, text)
    press(board, OK)
    assert board.lcd_text() == [">Strategy       ", " Parameters     "]
    assert writes and max(writes) <= 2 == CHARS_PER_PASS


def test_a_rider_sets_a_gain_with_a_held_key_saves_it_and_it_survives_a_power_cycle(tmp_path):
    board = EmulatedBoard(tmp_path, seed=3)
    board.boot(firmware)
    app = board.main_loop.__self__
    app.params.set("strategy", STRATEGIES.index("skyhook-cont"))
    board.run(0.3)
    press(board, OK)                                    # menu
    press(board, DOWN)                                  # Parameters
    press(board, OK)
    for _ in range(TABLE.index(BY_NAME["sky_gain"])):
        press(board, DOWN)
    assert board.lcd_text() == ["sky_gain        ", "500 uA/mm/s     "]
    press(board, OK)                                    # edit
    board.press(UP, hold_s=20.0)                        # held: released when it shows 800
    for _ in range(20000):
        board.frame()
        if board.lcd_text()[1].startswith("800 "):
            break
    board.release(UP)
    board.run(0.3)
    assert board.lcd_text() == ["sky_gain?       ", "800 uA/mm/s     "]
    assert app.params["sky_gain"] == 500                # not taken until OK
    press(board, OK)
    assert app.params["sky_gain"] == 800 and app.strategy.gain == 800   # the tick uses it
    press(board, BACK)                                  # parameters → menu
    for _ in range(ITEMS.index("Save") - ITEMS.index("Parameters")):
        press(board, DOWN)
    press(board, OK)
    press(board, OK)                                    # save
    assert "saved" in board.lcd_text()[1]
    board.close()
    again = EmulatedBoard(tmp_path, seed=3)
    again.boot(firmware)
    again.run(0.05)
    app2 = again.main_loop.__self__
    assert app2.params["sky_gain"] == 800 and app2.strategy.gain == 800


def test_leaving_with_unsaved_edits_asks(board):
    app = board.main_loop.__self__
    menu = app.panel.menu
    menu.key(OK, 0, 0)
    menu.key(OK, 0, 0)                                  # Strategy
    menu.key(DOWN, 0, 0)
    menu.key(OK, 0, 0)
    assert app.params["strategy"] == STRATEGIES.index("skyhook") + 1
    menu.key(BACK, 0, 0)
    menu.key(BACK, 0, 0)
    assert menu.screen == "ask" and menu.render(0) == ("Save changes?", "OK=yes BACK=no")
    menu.key(BACK, 0, 0)                                # no: the edit is dropped
    assert menu.screen == "home" and app.params["strategy"] == STRATEGIES.index("skyhook")


def test_calibrate_from_the_menu_refuses_a_railed_sensor(board):
    app = board.main_loop.__self__
    menu = app.panel.menu
    board.inject_fault(hal.CH_REAR_Z, "railed")
    menu.key(OK, 0, 0)
    for _ in range(ITEMS.index("Calibrate")):
        menu.key(DOWN, 0, 0)
    menu.key(OK, 0, 0)
    menu.key(OK, 0, 0)
    assert menu.render(0) == ("Calibrating", "hold still...")
    board.run(0.7)
    assert menu.render(0) == ("Bike at rest?", "rear_z railed") and calibration.load(board.nvm) is None


keys = st.sampled_from([UP, DOWN, OK, BACK])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(keys, st.integers(0, 40)), max_size=300))
def test_no_sequence_of_keys_breaks_the_bounds_or_the_screen(tmp_path_factory, events):
    board = EmulatedBoard(tmp_path_factory.mktemp("ui"), seed=1)
    board.boot(firmware)
    app = board.main_loop.__self__
    menu = app.panel.menu
    for t, (key, repeats) in enumerate(events):
        menu.key(key, repeats, t)
        for p in TABLE:
            assert p.allows(app.params[p.name])
        if menu.screen == "edit":
            assert TABLE[menu.row].allows(menu.value)
        lines = menu.render(t)
        screen = [(line + " " * 16)[:16] for line in lines]
        assert len(lines) == 2 and all(len(line) <= 16 and line.isprintable() and line.isascii()
                                       for line in lines), (menu.screen, lines)
        assert len("".join(screen)) == 32
    board.run(0.05)                                     # and the firmware runs on


def test_after_a_watchdog_reset_the_firmware_initialises_the_display_itself(board):
    chip = board.lcd_chip
    chip.display_on, chip.two_lines = False, False      # as a glitch could leave it
    chip.ddram[:] = b"#" * len(chip.ddram)
    app = board.main_loop.__self__
    app.link.resetting = True                           # stops the kicks: the watchdog resets
    board.run(1.0)
    assert board.watchdog_resets == 1 and chip.display_on and chip.two_lines
    new = board.main_loop.__self__
    assert board.lcd_text()[0] == f"{new.strategy_name:<16}"


def test_lcd_read_button_and_telemetry(board):
    host = Host(board)
    app = board.main_loop.__self__
    (st_, payload), = host.calls([(Cmd.LCD_READ, b"")])
    lcd = C.LCD_STATE.unpack(payload)
    assert (lcd["rows"], lcd["cols"]) == (2, 16) and lcd["text"].decode() == "".join(board.lcd_text())
    seen = []                                           # the debouncer's steady levels
    keys = app.panel.keys
    sample = keys.sample
    keys.sample = lambda level, now: sample(level, now) + [seen.append(keys.stable)][:0]
    (st_, _), = host.calls([(Cmd.BUTTON, C.BUTTON.pack(mask=OK, hold_ms=50))])
    assert st_ == Status.OK and OK in seen and seen[-1] == 0          # pressed, then released
    board.run(0.05)
    assert board.lcd_text()[0] == ">Strategy       "
    bad = host.calls([(Cmd.BUTTON, C.BUTTON.pack(mask=0x30, hold_ms=50)),
                      (Cmd.BUTTON, C.BUTTON.pack(mask=0, hold_ms=50)),
                      (Cmd.BUTTON, C.BUTTON.pack(mask=OK, hold_ms=10_001)),
                      (Cmd.TELEMETRY, C.TELEMETRY.pack(rate_hz=101))])
    assert [s for s, _ in bad] == [Status.BAD_ARGUMENT] * 3 + [Status.OUT_OF_RANGE]
    (st_, _), = host.calls([(Cmd.TELEMETRY, C.TELEMETRY.pack(rate_hz=100))])
    assert st_ == Status.OK
    ticked = {}                                         # what each tick commanded
    tick = board.tick_handler

    def recording():
        tick()
        ticked[app.ticks] = (app.ma, app.code, app.faults, tuple(app.last_codes))
    board.tick_handler = recording
    host.link.events.clear()
    frames = board.frames
    for _ in range(1000):
        board.uart.host_send(host.link.send(board.now()))
        board.frame()
        host.link.receive(board.uart.host_receive())
    events = [C.TELEMETRY_EVENT.unpack(e.payload) for e in host.link.events if e.cmd == Cmd.TELEMETRY]
    assert 98 <= len(events) <= 101 and board.timer_ticks == board.frames and app.overruns == 0
    ticks = [e["tick"] for e in events]
    assert all(b - a == 10 for a, b in zip(ticks, ticks[1:])) and ticks[-1] > frames
    checked = [e for e in events if e["tick"] in ticked]     # some left before the hook
    assert len(checked) >= len(events) - 2
    for e in checked:
        assert (e["coil_ma"], e["dac"], e["faults"], e["accel"]) == ticked[e["tick"]]
        assert e["strategy"] == app.strategy_index
    assert len({e["accel"] for e in events}) == len(events)          # live codes
    host.calls([(Cmd.TELEMETRY, C.TELEMETRY.pack(rate_hz=0))])
    host.link.events.clear()
    board.run(0.2)
    host.link.receive(board.uart.host_receive())
    assert not [e for e in host.link.events if e.cmd == Cmd.TELEMETRY]


def test_an_edit_stops_at_the_bounds(board):
    app = board.main_loop.__self__
    menu = app.panel.menu
    menu.key(OK, 0, 0)
    menu.key(DOWN, 0, 0)
    menu.key(OK, 0, 0)                                  # Parameters
    menu.row = TABLE.index(BY_NAME["soft_ma"])
    menu.key(OK, 0, 0)
    menu.key(DOWN, 0, 0)                                # 0 mA is its minimum
    assert menu.render(0)[1] == "0 mA"
    menu.key(BACK, 0, 0)
    menu.row = TABLE.index(BY_NAME["sky_gain"])
    menu.key(OK, 0, 0)
    for _ in range(300):
        menu.key(UP, 40, 0)                             # held long: steps of 100
    assert menu.value == BY_NAME["sky_gain"].max == 20000 and menu.render(0)[1] == "20000 uA/mm/s"


def test_an_edit_steps_over_the_gap_below_a_least_value(board):
    """speed: 0 (estimate) or 1500 mm/s and more; one step from either side crosses the gap."""
    menu = board.main_loop.__self__.panel.menu
    menu.key(OK, 0, 0)
    menu.key(DOWN, 0, 0)
    menu.key(OK, 0, 0)
    menu.row = TABLE.index(BY_NAME["speed"])
    menu.key(OK, 0, 0)
    assert menu.value == 0
    menu.key(UP, 0, 0)
    assert menu.value == 1500 and menu.render(0)[1] == "1500 mm/s"
    menu.key(UP, 0, 0)
    menu.key(DOWN, 0, 0)
    menu.key(DOWN, 0, 0)
    assert menu.value == 0


def test_telemetry_waits_for_no_one(board):
    """An event that finds the link's queue full is dropped, not queued or waited for."""
    app = board.main_loop.__self__
    app.telemetry.handlers()[C.Cmd.TELEMETRY](C.TELEMETRY.pack(rate_hz=100))
    app.link.out += b"x" * 5000                        # a host that does not read
    board.uart.tx_size = 0                              # … and a line that does not move
    board.run(0.1)
    assert app.telemetry.dropped >= 9 and board.timer_ticks == board.frames


def test_a_redrawing_pass_stays_short_on_the_bus(board):
    app = board.main_loop.__self__
    loop = board.main_loop
    worst = []

    def timed():
        b0 = board._bus_s
        loop()
        worst.append(board._bus_s - b0)
    board.main_loop = timed
    for k in range(400):                                # a key every 40 ms: redraws all along
        if k % 40 == 0:
            app.panel.menu.key((OK, DOWN, DOWN, OK, BACK)[(k // 40) % 5], 0, app.now_ms())
            app.panel._redraw_at = 0
        board.frame()
    assert 0 < max(worst) < 0.2e-3                     # the LCD's share of a pass: < 0.2 ms


def test_on_a_rev2_board_the_sensors_page_shows_each_part_in_its_units(tmp_path):
    """The ±16 g axles in g at their own 1494 codes, the potentiometer as the shock's
    stroke in mm (the plant's own), and a calibration refused names it "stroke"."""
    from emulator.plant import layout as L
    b = EmulatedBoard(tmp_path, seed=3, revision=2)
    b.boot(firmware)
    app = b.main_loop.__self__
    app.request_calibration()
    b.run(0.7)
    assert app.calibrated
    menu = app.panel.menu
    menu.key(OK, 0, 0)
    for _ in range(ITEMS.index("Sensors")):
        menu.key(DOWN, 0, 0)
    menu.key(OK, 0, 0)
    b.run(0.05)
    front_z, stroke = menu.render(0)
    assert front_z.startswith("front_z") and abs(float(front_z.split()[1].rstrip("g")) - 1.0) < 0.05
    assert stroke.startswith("stroke") and stroke.endswith("mm") and len(stroke) == 16
    assert abs(float(stroke.split()[1].rstrip("m")) - b.plant.obs[0, L.O_STROKE] * 1000) < 0.3
    b.inject_fault(hal.CH_STROKE, "railed")
    app.request_calibration()
    b.run(0.7)
    assert app.calibration_message == "stroke railed"
