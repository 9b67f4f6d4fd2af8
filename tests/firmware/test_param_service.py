"""PARAM_COUNT … PARAM_DEFAULTS on the emulated board's UART: every row of the table
described, bounds kept, a change taken between two ticks, saved power-fail safe."""
import random

import pytest

from emulator.backends.emulated import UserBlock
from emulator.board import EmulatedBoard
from firmware.app import main as firmware
from firmware.params import BY_NAME, STRATEGIES, TABLE, Params
from protocol import commands as C
from protocol.commands import Cmd, Status
from tests.firmware.test_log_service import Host


@pytest.fixture
def board(tmp_path):
    b = EmulatedBoard(tmp_path)
    b.boot(firmware)
    return b


def test_every_row_is_described_as_the_table_has_it(board):
    host = Host(board)
    (st, payload), = host.calls([(Cmd.PARAM_COUNT, b"")])
    assert st == Status.OK and C.PARAM_COUNT.unpack(payload)["count"] == len(TABLE)
    replies = host.calls([(Cmd.PARAM_DESC, C.PARAM_DESC.pack(index=i)) for i in range(len(TABLE) + 1)])
    for p, (st, payload) in zip(TABLE, replies):
        d = C.PARAM_DESCRIBED.unpack(payload)
        assert (d["id"], d["type"], d["scale_exp"], d["min"], d["max"], d["default"]) == \
            (p.id, p.type, p.scale_exp, p.min, p.max, p.default)
        assert d["name"].rstrip(b"\0").decode() == p.name and d["unit"].rstrip(b"\0").decode() == p.unit
    assert replies[-1][0] == Status.OUT_OF_RANGE


def test_set_keeps_the_bounds_and_takes_effect_between_two_ticks(board):
    host = Host(board)
    app = board.main_loop.__self__
    soft = BY_NAME["soft_ma"]
    strat = BY_NAME["strategy"]
    calls = [(Cmd.PARAM_SET, C.PARAM_VALUE.pack(id=strat.id, value=STRATEGIES.index("passive-soft"))),
             (Cmd.PARAM_SET, C.PARAM_VALUE.pack(id=soft.id, value=600)),
             (Cmd.PARAM_SET, C.PARAM_VALUE.pack(id=soft.id, value=soft.max + 1)),
             (Cmd.PARAM_SET, C.PARAM_VALUE.pack(id=999, value=0)),
             (Cmd.PARAM_GET, C.PARAM_ID.pack(id=soft.id)),
             (Cmd.PARAM_SET, b"\x01")]
    r = host.calls(calls)
    assert [s for s, _ in r] == [Status.OK, Status.OK, Status.OUT_OF_RANGE, Status.NOT_FOUND,
                                 Status.OK, Status.BAD_LENGTH]
    assert C.PARAM_VALUE.unpack(r[4][1]) == {"id": soft.id, "value": 600}    # the bad one left it
    board.frame()                                       # the very next tick
    assert app.strategy_name == "passive-soft" and app.ma == 600
    assert board.dac_chip.code == (600 * 4096 + 1000) // 2000
    (st, _), = host.calls([(Cmd.PARAM_DEFAULTS, b"")])
    board.run(0.01)
    assert st == Status.OK and app.params["soft_ma"] == soft.default and app.strategy_name == "skyhook"


def test_save_persists_and_defaults_do_not(board, tmp_path):
    host = Host(board)
    gain = BY_NAME["sky_gain"]
    host.calls([(Cmd.PARAM_SET, C.PARAM_VALUE.pack(id=gain.id, value=800)), (Cmd.PARAM_SAVE, b""),
                (Cmd.PARAM_DEFAULTS, b"")])
    stored = Params()
    assert stored.load(UserBlock(tmp_path / "userblock.bin")) and stored["sky_gain"] == 800
    board.close()
    again = EmulatedBoard(tmp_path)
    again.boot(firmware)
    assert again.main_loop.__self__.params["sky_gain"] == 800


class Cut(Exception):
    """The power went: the user block write stopped where it was."""


def test_a_power_cut_during_save_leaves_the_old_or_the_new_parameters_whole(tmp_path):
    rng = random.Random(4)
    old, new = Params(), Params()
    new.set("sky_gain", 777)
    new.set("strategy", STRATEGIES.index("hybrid"))
    seen = set()
    for trial in range(60):
        block = UserBlock(tmp_path / f"ub{trial}.bin")
        old.save(block)
        budget = rng.randrange(0, 2 * len(new._record()) + 1)     # bytes written before the cut

        def cut_write(offset, data, real=block.write):
            nonlocal budget
            if budget >= len(data):
                budget -= len(data)
                return real(offset, data)
            real(offset, bytes(data[:budget]) + block.read(offset + budget, len(data) - budget))
            raise Cut()
        block.write = cut_write
        try:
            new.save(block)
        except Cut:
            pass
        after = Params()
        assert after.load(UserBlock(tmp_path / f"ub{trial}.bin"))
        assert after.values in (old.values, new.values)
        seen.add(after.values == new.values)
    assert seen == {True, False}
