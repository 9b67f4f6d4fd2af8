"""``mrs run``: the firmware on a board — in process, or on the host with the board behind
a serial link in agent mode (docs/protocol.md §6).

    mrs run [--hal emulated|serial] [--port URL] [--scenario NAME ...] [--strategy NAME ...]
            [--duration S] [--seed N] [--bike FILE.toml] [--board rev1|rev2] [--board-dir DIR] [--json]

``--hal serial`` runs ``firmware.app.main`` unchanged on a ``SerialBoard``: the user block
(calibration and strategy, made as the bench makes it) goes to the board over AG_NVM, the
board rides the scenario (SIM_RIDE, emulated boards), one AG_STEP per tick, and the
indices come back with SIM_RESULT. For the same scenario, strategy and seed the DAC codes
and the indices equal the in-process run (``--hal emulated``) bit for bit.

``--board-dir DIR`` (emulated) rides in DIR and keeps it: its DataFlash then holds each
ride's log (when ``log_hz`` and ``log_auto`` are set), for ``mrs logs download
--board-dir DIR``. A DIR that already holds a user block keeps its calibration and
parameters (``mrs param set --board-dir DIR log_hz 1000``); only ``--strategy`` is set
in it. A fresh DIR gets the bench's user block.

A board that does not know SIM_RESULT is real hardware: the firmware then runs for
``--duration`` on the board's own calibration and parameters (``--strategy`` is set in
RAM, not saved), and the run reports ticks, missed ticks, late steps, watchdog resets and
the fault word instead of indices.
"""
import json
import sys

from tqdm import tqdm

from emulator.backends.emulated import UserBlock
from emulator.backends.serial_link import CHUNK, SerialBoard, require_agent
from firmware import calibration
from firmware.app import main as firmware
from firmware.params import STRATEGIES, Params
from protocol import commands as C
from protocol.commands import Cmd, Status
from protocol.transport import StatusError
from tools import bikes, boards, port
from tools.bench import recording, scenarios, suite
from tools.errors import UserError, folder as make_folder


def register(sub):
    p = sub.add_parser("run", help="run the firmware in process or over a serial link",
                       description="Run the firmware on a board: in process, or on the host "
                                   "with a board in agent mode behind a serial link.")
    p.add_argument("--hal", choices=("emulated", "serial"), default="emulated",
                   help="emulated: in process (default); serial: through --port")
    port.add_port(p, "agent mode (with --hal serial)", required=False)
    p.add_argument("--scenario", nargs="+", metavar="NAME", default=["iso-c-5"],
                   help="bench scenarios to ride (default iso-c-5)")
    p.add_argument("--strategy", nargs="+", metavar="NAME",
                   help="default: skyhook-cont (on real hardware: the board's saved one)")
    p.add_argument("--duration", type=float, metavar="S", help="override the scenario's duration")
    p.add_argument("--seed", type=int, default=1, help="board seed (default 1)")
    bikes.add_argument(p)
    boards.add_argument(p)
    p.add_argument("--board-dir", metavar="DIR",
                   help="emulated: ride in this board folder and keep it (its ride logs)")
    port.add_patience(p, **port.SHORT)
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(run=run)


def rides_scenarios(client):
    """Whether the board is emulated (it answers SIM_RESULT, if only NOT_ALLOWED)."""
    try:
        client.call(Cmd.SIM_RESULT, C.SIM_RESULT.pack(offset=0, length=0))
    except StatusError as e:
        return e.status != Status.UNKNOWN_COMMAND
    return True


def serial_ride(client, scenario, strategy, seed, duration, progress=False):
    """One ride of an emulated board over the link; returns (indices, DAC writes)."""
    board = SerialBoard(client)
    block = recording.user_block(seed, strategy, revision=board.revision)
    duration = duration or scenario.duration_s
    try:
        client.call(Cmd.SIM_RIDE, C.SIM_RIDE.pack(seed=seed, duration_ms=round(duration * 1000),
                                                 scenario=scenario.name.encode()))
    except StatusError:
        raise UserError(f"{client.url}: the board does not know scenario '{scenario.name}'") from None
    board.nvm.write(0, block)
    board.boot(firmware)
    ticks(board, duration, f"{scenario.name} {strategy}", progress)
    board.finish()
    return fetch_result(client)["metrics"], board.dac_log


def hardware_run(client, strategy, duration, progress=False):
    """The firmware against a real board (no scenario: the bike is real) for ``duration``:
    its own calibration and parameters, ``strategy`` set in RAM. Returns the link's figures."""
    board = SerialBoard(client)
    board.boot(firmware)
    app = board.main_loop.__self__
    if strategy is not None:
        app.params.set("strategy", STRATEGIES.index(strategy))
    ticks(board, duration, strategy or app.strategy_name, progress)
    board.finish()
    return {"strategy": app.strategy_name, "ticks": app.ticks, "late_steps": board.late_steps,
            "missed_ticks": app.overruns, "watchdog_resets": board.watchdog_resets,
            "faults": app.faults, "calibrated": app.calibrated}


def ticks(board, duration, label, progress):
    n = round(duration * 1e9 / board.period_ns)
    for _ in tqdm(range(n), desc=label, unit="tick", disable=not progress, file=sys.stderr,
                  mininterval=0.5):
        board.frame()


def kept_block(where, strategy, fresh, revision=1):
    """The user block to ride with: ``fresh()`` (the bench's, made only when needed) without
    a board folder ``where`` or when it has none; else None, its own kept, ``strategy``
    saved in its parameters and the bench's calibration only where it has none."""
    path = where / "userblock.bin" if where else None
    if path is None or not path.exists():
        return fresh()
    nvm = UserBlock(path)
    if calibration.load(nvm, revision) is None:
        block = fresh()
        for at in calibration.NVM_OFFSETS:
            nvm.write(at, block[at:at + calibration.RECORD.size])
    params = Params()
    params.load(nvm)
    params.set("strategy", STRATEGIES.index(strategy))
    params.save(nvm)
    return None


def fetch_result(client):
    data = b""
    total = None
    while total is None or len(data) < total:
        reply = C.SIM_RESULTED.unpack(client.call(Cmd.SIM_RESULT, C.SIM_RESULT.pack(
            offset=len(data), length=CHUNK)))
        total = reply["total"]
        if not reply["data"] and len(data) < total:
            raise UserError(f"{client.url}: SIM_RESULT stopped short")
        data += reply["data"]
    return json.loads(data)


def hardware(client, args):
    if args.duration is None:
        raise UserError(f"{client.url} is real hardware: give --duration S (it rides no scenario)")
    runs = [hardware_run(client, st, args.duration, progress=not args.json)
            for st in (args.strategy or [None])]
    if args.json:
        print(json.dumps({"hal": "serial", "board": "hardware", "results": runs}))
    else:
        for r in runs:
            print(f"{r['strategy']}: {r['ticks']} ticks, {r['missed_ticks']} missed, "
                  f"{r['late_steps']} late steps, {r['watchdog_resets']} watchdog resets, "
                  f"faults 0x{r['faults']:04X}{'' if r['calibrated'] else ', NOT CALIBRATED'}")
    return 0


def run(args):
    chosen = scenarios.pick(args.scenario)
    strategies = suite.pick_strategies(args.strategy or ["skyhook-cont"])
    suite.check_duration(args.duration)
    timeout_s, retries = port.of(args)
    results = []
    if args.hal == "serial":
        if args.board_dir:
            raise UserError("--board-dir is for --hal emulated (an agent's folder is mrs emulator's --board-dir)")
        if args.bike != bikes.DEFAULT:
            raise UserError("--bike with --hal serial: the board's bike is mrs emulator's --bike")
        if boards.of(args) != boards.DEFAULT:
            raise UserError("--board with --hal serial: the board says its own revision (mrs emulator's --board)")
        if not args.port:
            raise UserError("--hal serial needs --port URL (e.g. the path mrs emulator printed)")
        with port.connected(args.port, timeout_s, retries) as client:
            require_agent(client)
            if not rides_scenarios(client):
                return hardware(client, args)
            for sc in chosen:
                for st in strategies:
                    m, _ = serial_ride(client, sc, st, args.seed, args.duration,
                                       progress=not args.json)
                    results.append((sc.name, st, m))
    else:
        bike, revision = bikes.of(args), boards.of(args)
        where = make_folder(args.board_dir, "--board-dir") if args.board_dir else None
        for sc in chosen:
            for st in strategies:
                block = kept_block(where, st, lambda: recording.user_block(args.seed, st, bike=bike,
                                                                           revision=revision), revision)
                rec = recording.ride(sc, st, args.seed, args.duration or sc.duration_s,
                                     block, bike=bike, folder=where, revision=revision)
                results.append((sc.name, st, rec.indices()))
    if args.json:
        print(json.dumps({"hal": args.hal, "results": [
            {"scenario": n, "strategy": s, "metrics": {k: m[k] for k in suite.JSON_KEYS}}
            for n, s, m in results]}))
    else:
        print(suite.table([recording.Result(n, s, m, None, None, None, None, None) for n, s, m in results]))
    return 0
