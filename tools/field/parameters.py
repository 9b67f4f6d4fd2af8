"""The board's parameters as the host tools see them (``mrs param``, ``mrs tune``): over
the link (PARAM_COUNT, PARAM_DESC, PARAM_GET, PARAM_SET, PARAM_SAVE, PARAM_DEFAULTS to
a board in app mode), or offline in a board folder's ``userblock.bin`` with the
firmware's own table and record.

A row's value is shown and taken in physical units: raw · 10^scale_exp of its unit
(``hybrid_alpha 0.700``, ``co_a_saddle 26.5 mA/m/s2``); the strategy by its name.
"""
import tomllib
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

from emulator.backends.emulated import UserBlock
from firmware import params as table
from protocol import commands as C
from protocol.commands import Cmd, Mode, Status
from protocol.transport import StatusError
from tools.board import modes
from tools.errors import UserError

ENUMS = {"strategy": table.STRATEGIES}


@dataclass
class Row:
    id: int
    name: str
    type: int
    scale_exp: int
    min: int
    max: int
    default: int
    unit: str
    value: int = 0

    def show(self, raw=None):
        """A raw value in physical units (the row's own value by default)."""
        raw = self.value if raw is None else raw
        names = ENUMS.get(self.name)
        if names is not None and 0 <= raw < len(names):
            return names[raw]
        if self.scale_exp >= 0:
            return str(raw * 10 ** self.scale_exp)
        return f"{Decimal(raw).scaleb(self.scale_exp):.{-self.scale_exp}f}"

    def parse(self, text):
        """The raw value of ``text`` (physical units, or a name); UserError when it is not
        one or is outside the row's bounds."""
        text = str(text).strip()
        names = ENUMS.get(self.name)
        if names is not None and text in names:
            raw = names.index(text)
        else:
            try:
                exact = Decimal(text).scaleb(-self.scale_exp)
            except InvalidOperation:
                valid = f" (or one of: {', '.join(names)})" if names else ""
                raise UserError(f"{self.name} {text!r}: not a number{valid}") from None
            if exact != exact.to_integral_value():
                step = self.show(1) if self.scale_exp < 0 else 10 ** self.scale_exp
                raise UserError(f"{self.name} {text}: finer than its step of {step}")
            raw = int(exact)
        if not self.min <= raw <= self.max:
            raise UserError(f"{self.name} {text}: out of range {self.show(self.min)} .. "
                            f"{self.show(self.max)}{' ' + self.unit if self.unit else ''}")
        return raw


def shown(name, raw):
    """A parameter's raw value as the tools show it: in physical units with its unit, an
    enum by name; a parameter this firmware's table lacks, raw."""
    p = table.BY_NAME.get(name)
    if p is None:
        return str(raw)
    text = Row(p.id, p.name, p.type, p.scale_exp, p.min, p.max, p.default, p.unit, raw).show()
    return f"{text} {p.unit}" if p.unit else text


def table_rows(values):
    return [Row(p.id, p.name, p.type, p.scale_exp, p.min, p.max, p.default, p.unit, values[p.name])
            for p in table.TABLE]


class FolderParams:
    """The parameters saved in a board folder's user block: ``set`` changes them here,
    ``save`` writes the block (both copies), as PARAM_SET and PARAM_SAVE on a board."""

    def __init__(self, folder):
        path = Path(folder) / "userblock.bin"
        if not path.exists():
            raise UserError(f"{folder}: no userblock.bin (not a board folder?)")
        self.where = str(path)
        self.block = UserBlock(path)
        self.params = table.Params()
        self.saved = self.params.load(self.block)

    def rows(self):
        return table_rows(self.params.values)

    def set(self, row, raw):
        self.params.set(row.name, raw)

    def save(self):
        self.params.save(self.block)

    def defaults(self):
        self.params.defaults()


class BoardParams:
    """The parameters of a board in app mode behind a ``protocol.transport.Client``."""

    def __init__(self, client):
        self.client = client
        self.where = client.url
        modes.require(client, Mode.APP, "parameters are served in app mode: mrs emulator --mode app")
        self.saved = True

    def rows(self):
        count = C.PARAM_COUNT.unpack(self._call(Cmd.PARAM_COUNT))["count"]
        descs = [C.PARAM_DESCRIBED.unpack(p) for p in self.client.pipeline(
            (Cmd.PARAM_DESC, C.PARAM_DESC.pack(index=i)) for i in range(count))]
        values = [C.PARAM_VALUE.unpack(p)["value"] for p in self.client.pipeline(
            (Cmd.PARAM_GET, C.PARAM_ID.pack(id=d["id"])) for d in descs)]
        return [Row(d["id"], d["name"].rstrip(b"\0").decode("ascii", "replace"), d["type"], d["scale_exp"],
                    d["min"], d["max"], d["default"], d["unit"].rstrip(b"\0").decode("ascii", "replace"), v)
                for d, v in zip(descs, values)]

    def set(self, row, raw):
        try:
            self._call(Cmd.PARAM_SET, C.PARAM_VALUE.pack(id=row.id, value=raw))
        except StatusError as e:
            if e.status == Status.OUT_OF_RANGE:
                raise UserError(f"{row.name} {row.show(raw)}: the board refused it as out of range") from None
            raise

    def save(self):
        self._call(Cmd.PARAM_SAVE)

    def defaults(self):
        self._call(Cmd.PARAM_DEFAULTS)

    def _call(self, cmd, payload=b""):
        return modes.call(self.client, cmd, payload, "parameter service")


def find(rows, name):
    """The row named ``name``; one line listing the names for an unknown one."""
    for row in rows:
        if row.name == name:
            return row
    raise UserError(f"unknown parameter '{name}'; valid: {', '.join(r.name for r in rows)}")


def read_file(path):
    """A parameter file (``mrs param export``'s, ``mrs design``'s: ``name = value`` in
    physical units) as {name: value}; one line for a file that is missing or not TOML."""
    try:
        doc = tomllib.loads(Path(path).read_text())
    except OSError as e:
        raise UserError(f"{path}: cannot read ({e.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise UserError(f"{path}: not TOML ({e})") from None
    return doc


def file_values(path, rows):
    """{name: raw} of a parameter file, each value checked against its row's bounds."""
    return {(row := find(rows, name)).name: row.parse(value) for name, value in read_file(path).items()}
