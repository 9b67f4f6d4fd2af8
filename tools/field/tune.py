"""``mrs tune --port URL``: the board's panel on a laptop — a terminal UI (Textual) that
mirrors the board's LCD live, sends the arrow keys, Enter and Esc to it as UP, DOWN, OK
and BACK (BUTTON: the same debounced path as the board's own keys), charts the coil
current and the saddle's g from TELEMETRY, and edits the parameters in a side panel
within their bounds (PARAM_SET; ``s`` saves them on the board).

Textual rather than prompt_toolkit: its widgets (a table, sparklines, a modal input)
are what this screen is made of, and its headless pilot drives it in the tests as a
user would. The link runs in a thread of its own (pyserial blocks): it polls LCD_READ
every LCD_POLL_S, takes the telemetry events that come with the answers, and carries
out what the screen asks, one request at a time; what it learns goes back to the screen
through ``call_from_thread``.
"""
import queue
import threading
import time
from collections import deque

import hal
from protocol import commands as C
from protocol.commands import Cmd
from protocol.transport import LinkError, StatusError
from tools import port
from tools.field import parameters
from tools.errors import UserError

LCD_POLL_S = 0.1
TELEMETRY_HZ = 50
CHART_POINTS = 250                   # 5 s at 50 Hz
HOLD_MS = 80
QUIT_KEYS = ("ctrl+c", "ctrl+q")
G = 9.80665


def register(sub):
    p = sub.add_parser("tune", help="a terminal panel for the board: its LCD, keys, telemetry, parameters",
                       description="Tune a board in app mode from a terminal: its LCD mirrored, the arrow "
                                   "keys, Enter and Esc as its buttons, telemetry charts, parameters.")
    port.add_link(p, "app mode", short=True)
    p.set_defaults(run=run)


class Link(threading.Thread):
    """The board's side of the screen: a thread with the Client, a queue of requests in,
    callbacks out (``post(name, value)``)."""

    def __init__(self, source, post=None):
        super().__init__(daemon=True)
        self.source, self.client, self.post = source, source.client, post
        self.asks = queue.Queue()
        self.stop = threading.Event()

    def ask(self, *request):
        self.asks.put(request)

    def run(self):
        try:
            self.client.call(Cmd.TELEMETRY, C.TELEMETRY.pack(rate_hz=TELEMETRY_HZ))
            self.post("rows", self.source.rows())
            while not self.stop.is_set():
                self._lcd()
                self._telemetry()
                deadline = time.monotonic() + LCD_POLL_S
                while time.monotonic() < deadline and not self.stop.is_set():
                    try:
                        request = self.asks.get(timeout=0.01)
                    except queue.Empty:
                        continue
                    self._do(*request)
            self.client.call(Cmd.TELEMETRY, C.TELEMETRY.pack(rate_hz=0))
        except (LinkError, StatusError, UserError) as e:
            if not self.stop.is_set():          # quitting: the screen may be gone already
                self.post("lost", str(e))

    def _lcd(self):
        lcd = C.LCD_STATE.unpack(self.client.call(Cmd.LCD_READ))
        text = lcd["text"].decode("ascii", "replace")
        cols = lcd["cols"] or hal.LCD_COLS
        self.post("lcd", [text[r * cols:(r + 1) * cols] for r in range(lcd["rows"])])

    def _telemetry(self):
        events = self.client.link.events
        samples = []
        while events:
            frame = events.popleft()
            if frame.cmd == Cmd.TELEMETRY:
                samples.append(C.TELEMETRY_EVENT.unpack(frame.payload))
        if samples:
            self.post("telemetry", samples)

    def _do(self, what, *args):
        if what == "button":
            self.client.call(Cmd.BUTTON, C.BUTTON.pack(mask=args[0], hold_ms=HOLD_MS))
            self._lcd()
        elif what == "set":
            row, raw = args
            self.source.set(row, raw)
            self.post("rows", self.source.rows())
        elif what == "save":
            self.source.save()
            self.post("note", "parameters saved on the board")
        elif what == "rows":
            self.post("rows", self.source.rows())


class Entry:
    """A value being typed for one parameter, key by key in the order typed (sans-IO:
    the screen only shows ``text``). It starts as the row's value; Backspace, Ctrl-U
    and printable characters edit it; ``key`` says "submit" on Enter, "cancel" on Esc."""

    def __init__(self, row):
        self.row, self.text = row, row.show()

    def key(self, key, character=None):
        if key == "enter":
            return "submit"
        if key == "escape":
            return "cancel"
        if key == "backspace":
            self.text = self.text[:-1]
        elif key == "ctrl+u":
            self.text = ""
        elif character is not None and len(character) == 1 and character.isprintable():
            self.text += character
        return None


def app_class():
    """The Textual app (imported here: Textual loads only for ``mrs tune``)."""
    from textual.app import App, ComposeResult
    from textual.binding import Binding
    from textual.containers import Horizontal, Vertical
    from textual.screen import ModalScreen
    from textual import events
    from textual.widgets import DataTable, Footer, Label, Sparkline, Static

    class Lcd(Static, can_focus=True):
        BINDINGS = [Binding("up", "key('up')", "UP"), Binding("down", "key('down')", "DOWN"),
                    Binding("enter", "key('ok')", "OK"), Binding("escape", "key('back')", "BACK")]
        KEYS = {"up": hal.BTN_UP, "down": hal.BTN_DOWN, "ok": hal.BTN_OK, "back": hal.BTN_BACK}

        def action_key(self, name):
            self.app.link.ask("button", self.KEYS[name])

    class Edit(ModalScreen):
        """A value for one parameter, checked against its bounds before it is sent. Its
        keys come from the app (``Tune.on_event``), in the order they were typed."""

        def __init__(self, entry):
            super().__init__()
            self.entry = entry

        def compose(self):
            r = self.entry.row
            with Vertical(id="edit"):
                unit = f" {r.unit}" if r.unit else ""
                yield Label(f"{r.name} ({r.show(r.min)} .. {r.show(r.max)}{unit})")
                yield Static(self._shown(), id="value")
                yield Label("Enter: send to the board   Esc: cancel", id="why")

        def _shown(self):
            return f"{self.entry.text}▏"

        def typed(self, why=None):
            if self.is_mounted:
                self.query_one("#value", Static).update(self._shown())
                if why is not None:
                    self.query_one("#why", Label).update(why)

    class Tune(App):
        CSS = """
        #lcd { border: heavy $accent; width: 20; height: 4; padding: 0 1; background: #203020; color: #b0ffb0; }
        #left { width: 44; }
        Sparkline { height: 3; margin: 1 0 0 0; }
        #params { width: 1fr; }
        #edit { border: round $accent; width: 60; height: auto; padding: 1; background: $panel; }
        #note { height: 1; color: $warning; }
        """
        # Tab at once (a priority binding), so that the keys typed after it go where it points
        BINDINGS = [Binding("tab", "focus_next", "switch panel", priority=True),
                    Binding("s", "save", "save params"), Binding("q", "quit", "quit")]

        def __init__(self, link):
            super().__init__()
            self.link = link
            self.rows = []
            self.entry = None                           # the value being typed, if any
            self.edit = None                            # and its dialog
            self.ma = deque([0] * CHART_POINTS, maxlen=CHART_POINTS)
            self.g = deque([0.0] * CHART_POINTS, maxlen=CHART_POINTS)

        def compose(self) -> ComposeResult:
            with Horizontal():
                with Vertical(id="left"):
                    yield Lcd(" " * 16 + "\n" + " " * 16, id="lcd")
                    yield Label("coil current (mA)", id="ma_label")
                    yield Sparkline(list(self.ma), id="ma")
                    yield Label("saddle (g)", id="g_label")
                    yield Sparkline(list(self.g), id="g")
                    yield Label("", id="note")
                table = DataTable(id="params", cursor_type="row")
                table.add_columns("parameter", "value", "unit", "range")
                yield table
            yield Footer()

        def on_mount(self):
            self.query_one("#lcd").focus()
            self.link.post = lambda name, value: self.call_from_thread(self.learn, name, value)
            self.link.start()

        def _main(self, selector, kind=None):
            """A widget of the main screen (an edit dialog may be on top of it)."""
            return self.screen_stack[0].query_one(selector, kind)

        def learn(self, name, value):
            if not self.is_running:
                return                                  # a last answer after q
            if name == "lcd":
                self._main("#lcd", Static).update("\n".join(value))
            elif name == "telemetry":
                for e in value:
                    self.ma.append(e["coil_ma"])
                    self.g.append((e["accel"][hal.CH_SADDLE_Z]) / hal.ACCEL_CODES_PER_G)
                self._main("#ma", Sparkline).data = list(self.ma)
                self._main("#g", Sparkline).data = list(self.g)
                self._main("#ma_label", Label).update(f"coil current {self.ma[-1]:4d} mA")
                self._main("#g_label", Label).update(f"saddle {self.g[-1]:+.2f} g "
                                                         f"(last {CHART_POINTS // TELEMETRY_HZ} s)")
            elif name == "rows":
                self._rows(value)
            elif name == "note":
                self._main("#note", Label).update(value)
            elif name == "lost":
                self.exit(return_code=2, message=f"mrs tune: error: {value}")

        def _rows(self, rows):
            self.rows = rows
            table = self._main("#params", DataTable)
            at = table.cursor_row
            table.clear()
            for r in rows:
                table.add_row(r.name, r.show(), r.unit, f"{r.show(r.min)} .. {r.show(r.max)}")
            if rows:
                table.move_cursor(row=min(at, len(rows) - 1))

        async def on_event(self, event):
            # Textual hands a key to the widget focused when it is dispatched, and moves
            # the focus and the table's cursor later: keys typed fast (a paste, tmux)
            # would go to the old focus and be lost, or edit the wrong row. The
            # parameter panel's keys and an edit's are taken here, as they arrive.
            if isinstance(event, events.Key) and not event.is_forwarded and self._panel_key(event):
                return
            if isinstance(event, events.Paste) and self.entry is not None:
                for character in event.text:            # a terminal's bracketed paste: its characters
                    self.entry.key(character, character)
                self.edit.typed()
                return
            await super().on_event(event)

        def _panel_key(self, event):
            if self.entry is not None:
                if event.key in QUIT_KEYS:
                    return False                        # quitting still quits
                self._type(event)
                return True
            table = self._main("#params", DataTable)
            if self.focused is not table or not self.rows:
                return False
            if event.key in ("up", "down"):
                step = 1 if event.key == "down" else -1
                table.move_cursor(row=min(max(table.cursor_row + step, 0), len(self.rows) - 1))
                return True
            if event.key == "enter":
                self._edit(table.cursor_row)
                return True
            return False

        def _edit(self, index):
            self.entry = Entry(self.rows[index])
            self.edit = Edit(self.entry)
            self.push_screen(self.edit)

        def _type(self, event):
            entry, edit = self.entry, self.edit
            done = entry.key(event.key, event.character)
            if done == "cancel":
                self.entry = None
                edit.dismiss()
            elif done == "submit":
                try:
                    raw = entry.row.parse(entry.text)
                except UserError as e:
                    edit.typed(str(e))
                    return
                self.entry = None
                edit.dismiss()
                self.link.ask("set", entry.row, raw)
            else:
                edit.typed()

        def on_data_table_row_selected(self, event):
            if self.entry is None:                      # a click: the keyboard's Enter is taken above
                self._edit(event.cursor_row)

        def action_save(self):
            self.link.ask("save")

        def on_unmount(self):
            self.link.stop.set()
            self.link.join(timeout=2)

    return Tune


def run(args):
    with port.client(args) as client:
        app = app_class()(Link(parameters.BoardParams(client)))
        app.run()
    return app.return_code or 0
