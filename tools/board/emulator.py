"""``mrs emulator``: an emulated MTB MRS board on a serial line, for the host tools.

    mrs emulator [--pty | --tcp PORT] [--mode app|agent [--agent python|c]] [--board-dir DIR] [--baud B]
                 [--scenario NAME [--loop]] [--bike FILE.toml] [--board rev1|rev2] [--trust PUB.pem ...]
                 [--latency-ms L] [--drop P] [--corrupt P] [--seed N]

It prints where it listens (a pty path, or ``socket://127.0.0.1:PORT``) and serves until
Ctrl-C. A pty's name changes at every start; ``DIR/tty`` in the board folder links to
it while the emulator runs, so a host can be given the same path every time. ``app``: the firmware runs on the board in real time and answers the protocol
itself. ``agent``: the board runs only its peripherals and the bike; the firmware runs on
the host (``mrs run --hal serial``); ``--agent c`` serves it with the board's own C agent
(``board/``, the code a real board runs) on the emulator's chips instead of the Python
one, with the same options and the same rides bit for bit. The board's DataFlash and user block are files in
``--board-dir`` and survive restarts. ``--baud`` caps the line's throughput (in app mode:
the UART's starting rate), ``--latency-ms`` delays every byte one way, ``--drop`` and
``--corrupt`` lose or bit-flip bytes with that probability, each way, seeded by ``--seed``.
``--no-sim`` makes an agent that answers like real hardware (no scenario rides).
``--scenario NAME`` (app mode) has the bike ride a bench scenario in real time, over and
over with ``--loop`` (else once, then at rest where it ended), so that logs and tuning
show a bike that moves; a user block without a calibration gets one made at rest first,
as the bench makes it. Without ``--scenario`` the bike stands still. ``--bike`` is the
bike it rides (an agent's SIM_RIDE too), ``g-zero`` by default; ``--board`` the board's
revision (INFO's hw_rev; rev2 has the shock's potentiometer and ±16 g axle sensors).

In app mode the board boots through its bootloader (``emulator.bootloader``) from the
active slot of its program flash (``flash.bin`` in the board folder), so a firmware
deployed with ``mrs deploy`` is what runs. A new board folder is factory programmed:
slot A holds this source tree's firmware signed with the development key
(``tools/keys``, for development only), confirmed. The bootloader trusts the
development key and every ``--trust`` key.
"""
import os
import sys
import tempfile

from emulator import bootloader
from emulator.agent import Agent
from emulator.board import EmulatedBoard
from emulator.c_agent import CAgent, NotBuilt
from emulator.plant.ride import Replay
from emulator.serve import Line, Server
from emulator.wire import Wire
from firmware import calibration, link
from protocol import commands as C
from protocol.commands import DEFAULT_BAUD, Mode
from protocol.device import SUPPORTED_BAUDS
from tools import bikes, boards, errors
from tools.bench import recording, scenarios
from tools.deploy import image
from tools.errors import UserError


def register(sub):
    p = sub.add_parser("emulator", help="an emulated board on a pty or TCP port",
                       description="Serve an emulated MTB MRS board on a pseudo-terminal or a "
                                   "TCP port until Ctrl-C; it prints where it listens.")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--pty", action="store_true", help="serve on a pseudo-terminal (default)")
    where.add_argument("--tcp", type=int, metavar="PORT", help="serve on 127.0.0.1:PORT (0: any free)")
    p.add_argument("--mode", choices=("app", "agent"), default="app",
                   help="app: the firmware runs on the board (default); agent: only its "
                        "peripherals and the bike, the firmware runs on the host")
    p.add_argument("--agent", choices=("python", "c"), default="python",
                   help="agent mode: the emulator's Python agent (default) or the board's C "
                        "agent (board/) on the emulated chips")
    p.add_argument("--board-dir", default="mrs-board", metavar="DIR",
                   help="DataFlash and user block files (default ./mrs-board)")
    p.add_argument("--baud", type=int, metavar="B", help="cap the line at B baud")
    p.add_argument("--latency-ms", type=float, default=0.0, metavar="L", help="one-way latency")
    p.add_argument("--drop", type=float, default=0.0, metavar="P", help="byte drop probability")
    p.add_argument("--corrupt", type=float, default=0.0, metavar="P", help="byte corruption probability")
    p.add_argument("--seed", type=int, default=1, help="board and impairment seed (default 1)")
    p.add_argument("--no-sim", action="store_true",
                   help="agent mode without SIM_RIDE/SIM_RESULT: answer as real hardware does")
    p.add_argument("--scenario", metavar="NAME",
                   help="app mode: the bike rides this bench scenario in real time")
    p.add_argument("--loop", action="store_true", help="ride --scenario over and over")
    bikes.add_argument(p)
    boards.add_argument(p)
    p.add_argument("--trust", action="append", default=[], metavar="PUB.pem",
                   help="app mode: the bootloader also accepts images signed with this key "
                        "(repeatable; the development key is always trusted)")
    p.set_defaults(run=run)


def agent_info(seed, revision=1):
    return link.info(Mode.AGENT, "MTB MRS emulator", seed & 0xFFFFFFFF, revision)


def agent(folder, seed, sim=True, bike=bikes.DEFAULT, revision=1, language="python",
          baud=DEFAULT_BAUD):
    """An agent (a board of ``revision``) on ``bike`` whose SIM_RIDE rides the bench's
    scenarios and whose SIM_RESULT gives the bench's indices (without ``sim``: neither,
    as on real hardware); ``language`` "c" is the board's C agent, at home at ``baud``."""
    def make_board(name, ride_seed, duration_ms):
        scenario = scenarios.SCENARIOS[name]
        board = recording.board_for(folder, scenario, ride_seed, bike=bike, revision=revision)
        duration = duration_ms / 1000 if duration_ms else scenario.duration_s
        return board, recording.Recording(board, scenario, duration)

    def score(board, recording):
        return {"scenario": recording.scenario.name, "metrics": recording.indices()}

    board = EmulatedBoard(folder, seed=seed, bike=bike, revision=revision)
    sims = (make_board, score) if sim else (None, None)
    if language == "c":
        try:
            return CAgent(board, revision, seed, baud, *sims)
        except NotBuilt as e:
            board.close()
            raise UserError(f"--agent c: {e}") from None
    a = Agent(board, agent_info(seed, revision), *sims)
    a.responder.baud = baud
    return a


def app_board(folder, name, loop, seed, bike=bikes.DEFAULT, revision=1):
    """The board of app mode (of ``revision``) on ``bike``: at rest, or riding scenario
    ``name`` (calibrated first when its user block has no calibration)."""
    if name is None:
        return EmulatedBoard(folder, seed=seed, bike=bike, revision=revision)
    scenario = scenarios.SCENARIOS[name]
    board = EmulatedBoard(folder, ride=Replay(scenario.ride(), scenario.duration_s, loop),
                          seed=seed, bike=bike, revision=revision)
    if calibration.load(board.nvm, revision) is None:
        block = recording.user_block(seed, "skyhook", bike=bike, revision=revision)
        for at in calibration.NVM_OFFSETS:
            board.nvm.write(at, block[at:at + calibration.RECORD.size])
        print(f"mrs emulator: no calibration in {folder}: calibrated at rest", file=sys.stderr)
    return board


def warm_up():
    """Run one frame on a scratch board: on a fresh cache the compiled kernels take
    seconds to build, which a host must not mistake for a board that does not answer."""
    with tempfile.TemporaryDirectory() as folder:
        board = EmulatedBoard(folder)
        board.boot(None)
        board.frame()
        board.close()


def check(args):
    if args.baud is not None and args.baud not in SUPPORTED_BAUDS:
        raise UserError(f"--baud {args.baud}: valid rates are {', '.join(map(str, SUPPORTED_BAUDS))}")
    for name in ("drop", "corrupt"):
        p = getattr(args, name)
        if not 0.0 <= p < 1.0:
            raise UserError(f"--{name} {p}: a probability from 0 up to (not including) 1")
    if args.latency_ms < 0:
        raise UserError(f"--latency-ms {args.latency_ms}: must not be negative")
    if args.scenario is not None and args.mode != "app":
        raise UserError("--scenario is for app mode (an agent rides what SIM_RIDE asks)")
    if args.loop and args.scenario is None:
        raise UserError("--loop goes with --scenario NAME")
    if args.scenario is not None:
        scenarios.pick([args.scenario])
    if args.agent != "python" and args.mode != "agent":
        raise UserError("--agent is for agent mode (in app mode the firmware answers)")
    if args.trust and args.mode != "app":
        raise UserError("--trust is for app mode (an agent boots no image)")
    return errors.folder(args.board_dir, "--board-dir"), bikes.of(args)


def trusted_keys(paths):
    """The development key and the ``--trust`` keys (Ed25519PublicKey)."""
    return [image.public_key(image.public_path(image.DEV_KEY))] + [image.public_key(p) for p in paths]


def boot_from_flash(board, keys):
    """Boot ``board`` through its bootloader; a new board is factory programmed first."""
    fresh = not (board.folder / "flash.bin").exists()
    if fresh:
        bootloader.factory_program(board, image.dev_image())
    if fresh:
        print(f"mrs emulator: {board.folder} is a new board: factory programmed with this "
              f"source's firmware {image.version_text()} (development key)", file=sys.stderr)
    # the keys a board trusts are its bootloader's, given at each start (not kept in the folder)
    for index, key_hash, reason in bootloader.untrusted(board, keys):
        if reason == C.REFUSED_SIGNATURE:
            why = "its signature does not verify (the image changed after signing)"
        elif key_hash:
            why = (f"it is signed by key hash {key_hash.hex()[:16]}, which this board does not trust "
                   "(give that key's --trust PUB.pem)")
        else:
            why = "it carries no signature"
        print(f"mrs emulator: warning: slot {'AB'[index]}'s image cannot boot: {why}", file=sys.stderr)
    board.boot(bootloader.rom(keys))


def run(args):
    folder, bike = check(args)
    warm_up()
    line_baud = args.baud if args.mode == "agent" else None
    wires = [Wire(line_baud, args.latency_ms / 1000, args.drop, args.corrupt, seed=args.seed * 2 + i)
             for i in range(2)]
    try:
        line = Line(tcp_port=args.tcp)
    except OSError as e:
        raise UserError(f"--tcp {args.tcp}: cannot listen ({e.strerror})") from None
    keys = trusted_keys(args.trust)
    if args.mode == "agent":
        a = agent(folder, args.seed, sim=not args.no_sim, bike=bike, revision=boards.of(args),
                  language=args.agent, baud=args.baud or DEFAULT_BAUD)
        server = Server(line, *wires, agent=a)
    else:
        board = app_board(folder, args.scenario, args.loop, args.seed, bike, boards.of(args))
        if args.baud:
            board.uart_baud = args.baud         # the firmware finds its port at this rate
        boot_from_flash(board, keys)
        server = Server(line, *wires, board=board)
    link = stable_link(folder, line.name) if args.tcp is None else None
    print(f"mrs emulator: {args.mode} mode on {line.name}", flush=True)
    try:
        server.serve()
    finally:
        if link is not None and os.path.islink(link) and os.readlink(link) == line.name:
            link.unlink()               # another emulator on the folder since keeps its own
    return 0


def stable_link(folder, pty):
    """``folder/tty`` → the pty, made anew (atomically) at each start; said on stderr."""
    link, new = folder / "tty", folder / ".tty.new"
    new.unlink(missing_ok=True)
    new.symlink_to(pty)
    os.replace(new, link)
    print(f"mrs emulator: {link} links to it while it runs", file=sys.stderr, flush=True)
    return link
