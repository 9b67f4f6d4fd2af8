"""``mrs tune`` against ``mrs emulator --mode app`` on a pty: driven headless by Textual's
pilot, and as a person would in tmux (send-keys, capture-pane). The mirrored LCD follows
the board's menu, a parameter edited in the side panel is refused outside its bounds,
taken inside them, saved with ``s`` and still there after the board's power cycle."""
import asyncio
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emulator.backends.emulated import UserBlock
from firmware.params import TABLE, Params
from protocol.transport import Client
from tests.emulators import Emulator
from tools.field import parameters, tune

ROOT = Path(__file__).resolve().parents[2]
ROW = parameters.Row(id=10, name="hybrid_alpha", type=0, scale_exp=-3, min=0, max=1000, default=700,
                     unit="", value=700)


def lcd_of(app):
    return str(app.query_one("#lcd").content).splitlines()


def test_headless_the_lcd_follows_the_keys_and_a_bad_value_is_refused(tmp_path):
    e = Emulator(tmp_path, "--mode", "app")

    async def session():
        client = Client(e.url)
        app = tune.app_class()(tune.Link(parameters.BoardParams(client)))
        async with app.run_test(size=(120, 32)) as pilot:
            async def until(check, what, seconds=10):
                for _ in range(int(seconds * 20)):
                    if check():
                        return
                    await pilot.pause(0.05)
                raise AssertionError(f"{what}: the LCD shows {lcd_of(app)}")
            await until(lambda: lcd_of(app)[0].startswith("skyhook"), "home")
            await pilot.press("enter")
            await until(lambda: lcd_of(app) == [">Strategy       ", " Parameters     "], "menu")
            await pilot.press("down", "enter")
            await until(lambda: lcd_of(app)[0].startswith("strategy"), "parameters")
            await until(lambda: len(app.rows) == len(TABLE), "the parameter rows")
            await until(lambda: re.fullmatch(r"coil current +\d+ mA", str(app.query_one("#ma_label").content)),
                        "telemetry")
            await pilot.press("tab")                    # the parameter panel
            row = next(i for i, r in enumerate(app.rows) if r.name == "soft_ma")
            await pilot.press(*["down"] * row, "enter")
            edit = app.screen
            await pilot.press("ctrl+u", *"2500", "enter")
            assert "soft_ma 2500: out of range 0 .. 2000 mA" in str(edit.query_one("#why").content)
            await pilot.press(*["backspace"] * 4, *"150", "enter")
            await until(lambda: any(r.name == "soft_ma" and r.value == 150 for r in app.rows), "the edit")
            await pilot.press("q")
        client.close()
    try:
        asyncio.run(session())
    finally:
        e.stop()


KEYS = st.one_of(
    st.tuples(st.just("backspace"), st.none()), st.tuples(st.just("ctrl+u"), st.none()),
    st.tuples(st.sampled_from(["tab", "up", "down", "left", "home"]), st.sampled_from([None, "\t"])),
    st.text(st.characters(codec="ascii", exclude_categories=("Cc",)), min_size=1, max_size=1).map(
        lambda ch: (ch if ch.isalnum() else "x", ch)))


@settings(max_examples=300, deadline=None)
@given(st.lists(KEYS, max_size=30))
def test_an_entry_is_what_was_typed_key_by_key(keys):
    """Each key edits the text as a line editor's model says: a printable character
    appends, Backspace drops the last, Ctrl-U clears, any other key changes nothing."""
    entry, model = tune.Entry(ROW), list(ROW.show())
    assert entry.text == "0.700"
    for key, character in keys:
        assert entry.key(key, character) is None
        if key == "backspace":
            model = model[:-1]
        elif key == "ctrl+u":
            model = []
        elif character is not None and character.isprintable():
            model.append(character)
        assert entry.text == "".join(model), (key, character)
    assert entry.key("enter") == "submit" and entry.key("escape") == "cancel"


def test_a_link_lost_while_quitting_is_nobodys_news(tmp_path):
    # q stops the link thread and waits 2 s for it; on a loaded machine its last call (the
    # stream off) could meet the port closed after the screen's loop was: it posted there
    e = Emulator(tmp_path, "--mode", "app")
    try:
        client = Client(e.url)
        posted = []
        link = tune.Link(parameters.BoardParams(client), post=lambda *what: posted.append(what))
        client.close()
        link.run()
        assert posted and posted[0][0] == "lost"        # the port was closed: said
        posted.clear()
        link.stop.set()
        link.run()
        assert posted == []                             # quitting: not said, nothing raised
    finally:
        e.stop()


def tmux(*args):
    return subprocess.run(["tmux", *args], capture_output=True, text=True, timeout=10)


@pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux to drive a terminal")
def test_in_tmux_a_rider_session_and_a_saved_gain_survive_a_power_cycle(tmp_path):
    session = f"mrs-tune-{time.monotonic_ns()}"
    e = Emulator(tmp_path, "--mode", "app", "--scenario", "iso-c-5", "--loop")    # a bike that moves
    try:
        cmd = f"cd {ROOT} && {sys.executable} -m tools.cli tune --port {e.url}"
        assert tmux("new-session", "-d", "-s", session, "-x", "120", "-y", "32", cmd).returncode == 0

        def screen():
            return tmux("capture-pane", "-p", "-t", session).stdout

        def until(pattern, seconds=15):
            for _ in range(int(seconds * 10)):
                if re.search(pattern, screen()):
                    return
                time.sleep(0.1)
            raise AssertionError(f"{pattern!r} not on the screen:\n{screen()}")

        def keys(*names):
            for name in names:
                tmux("send-keys", "-t", session, name)
                time.sleep(0.4)                         # a BUTTON press takes ~130 ms
        until(r"┃ skyhook")
        keys("Enter")
        until(r"┃ >Strategy")
        keys("Down", "Enter")
        until(r"┃ strategy")
        keys("Tab")                                     # the side panel: sky_gain +300
        rows = [p.name for p in parameters.table.TABLE]
        keys(*["Down"] * rows.index("sky_gain"), "Enter")
        until(r"sky_gain \(0 \.\. 20000 uA/mm/s\)")
        keys("C-u")
        tmux("send-keys", "-t", session, "800", "Enter")
        until(r"sky_gain +800 +uA/mm/s")
        keys("s")
        until(r"parameters saved on the board")
        keys("q")
    finally:
        tmux("kill-session", "-t", session)
        e.stop()
    stored = Params()
    assert stored.load(UserBlock(tmp_path / "userblock.bin")) and stored["sky_gain"] == 800
    again = Emulator(tmp_path, "--mode", "app")         # the board powered again
    try:
        with Client(again.url) as client:
            rows = parameters.BoardParams(client).rows()
        assert parameters.find(rows, "sky_gain").value == 800
    finally:
        again.stop()


@pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux to drive a terminal")
def test_in_tmux_keys_typed_in_one_burst_reach_the_board_as_typed(tmp_path):
    """Tab, the cursor down to a row, Enter, Backspaces, a value and Enter sent as one
    burst (as a fast typist or a paste): the board gets exactly the value typed."""
    session = f"mrs-tune-burst-{time.monotonic_ns()}"
    e = Emulator(tmp_path, "--mode", "app")
    rows = [p.name for p in TABLE]
    try:
        cmd = f"cd {ROOT} && {sys.executable} -m tools.cli tune --port {e.url}"
        assert tmux("new-session", "-d", "-s", session, "-x", "120", "-y", "32", cmd).returncode == 0
        for _ in range(150):
            if "hybrid_alpha" in tmux("capture-pane", "-p", "-t", session).stdout:
                break
            time.sleep(0.1)
        burst = ["Tab", *["Down"] * rows.index("hybrid_alpha"), "Enter", *["BSpace"] * 6, "0", ".", "6",
                 "Enter", *["Up"] * 3, "Enter", "C-u", "4", "2", "Enter"]
        assert tmux("send-keys", "-t", session, *burst).returncode == 0
        for _ in range(150):
            shown = tmux("capture-pane", "-p", "-t", session).stdout
            if re.search(r"hybrid_alpha +0\.600", shown) and re.search(r"onoff_off_mg +42 ", shown):
                break
            time.sleep(0.1)
        tmux("send-keys", "-t", session, "q")
        for _ in range(50):                             # mrs tune gone: the port is free
            if tmux("has-session", "-t", session).returncode != 0:
                break
            time.sleep(0.1)
        with Client(e.url) as client:
            got = {r.name: r.show() for r in parameters.BoardParams(client).rows()}
        assert got["hybrid_alpha"] == "0.600" and got["onoff_off_mg"] == "42", shown
    finally:
        tmux("kill-session", "-t", session)
        e.stop()
