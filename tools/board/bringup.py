"""``mrs bringup``: the checks a board's agent is brought up with, in the order a port is
tested (docs/porting.md), each on one line, stopping at the first that fails:

    mrs bringup --port URL [--seconds S] [--json]

1. PING: ten 16-byte echoes, their median round trip;
2. INFO: a board in agent mode, its revision, name and version;
3. LINK_STATS: the link's counters (nothing dropped on a clean cable);
4. AG_STEP lockstep at 100 Hz for ``--seconds``, then at 1 kHz: the period Timer B made,
   steps that came late, ticks missed, the rate reached. The DAC is held at code 0 (0 V
   into the Wonder Box: the coil off) and the firmware's watchdog is never started.

A stage that cannot run stops the checks (one line, exit 2). One that runs but finds
the board short — frames dropped on the cable, steps late or ticks missed at a rate —
says ``warn`` with its figures, and the command exits 1 when any did. On an emulated
board time moves only with AG_STEP, so the rate is the host's and nothing is late; on
real hardware the board's Timer B paces the steps.
"""
import json
import os
import statistics
import time

from protocol import commands as C
from protocol.commands import Cmd, Mode
from protocol.transport import StatusError
from tools import port
from tools.board import modes
from tools.errors import UserError

RATES_HZ = (100, 1000)
PINGS = 10


def register(sub):
    p = sub.add_parser("bringup", help="check a board's agent stage by stage: PING, INFO, LINK_STATS, AG_STEP",
                       description="The bring-up checks of a board in agent mode, in order "
                                   "(docs/porting.md): PING, INFO, LINK_STATS, then AG_STEP "
                                   "lockstep at 100 Hz and 1 kHz with the coil off.")
    port.add_port(p, "agent mode")
    p.add_argument("--seconds", type=float, default=2.0, metavar="S",
                   help="of each AG_STEP stage (default 2)")
    port.add_patience(p, **port.SHORT)
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(run=run)


def ping(client):
    """Median round trip of PINGS echoes, ms."""
    times = []
    for _ in range(PINGS):
        data = os.urandom(16)
        t0 = time.perf_counter()
        if client.call(Cmd.PING, data) != data:
            raise UserError(f"{client.url}: PING came back changed")
        times.append(time.perf_counter() - t0)
    return {"round_trip_ms": statistics.median(times) * 1e3}


def info(client):
    fields = modes.require(client, Mode.AGENT, "bring-up talks to the agent")
    return {"hw_rev": fields["hw_rev"], "name": fields["name"].rstrip(b"\0").decode("ascii", "replace"),
            "version": f"{fields['fw_major']}.{fields['fw_minor']}.{fields['fw_patch']}",
            "df_pages": fields["df_pages"], "df_page_size": fields["df_page_size"]}


def link_stats(client):
    return C.LINK_STATS.unpack(client.call(Cmd.LINK_STATS))


def lockstep(client, rate_hz, seconds):
    """AG_START at rate_hz, then steps back to back for ``seconds`` of ticks."""
    period = C.AG_STARTED.unpack(client.call(Cmd.AG_START, C.AG_START.pack(tick_hz=rate_hz)))["period_ns"]
    steps = max(2, round(seconds * 1e9 / period))
    late = missed = 0
    t0 = time.perf_counter()
    for k in range(steps):
        r = C.AG_STEPPED.unpack(client.call(Cmd.AG_STEP, C.AG_STEP.pack(tick=k, dac=0, dac_pd=0,
                                                                          wdt_kick=C.WDT_NONE)))
        if r["tick"] != k + 1:
            raise UserError(f"{client.url}: AG_STEP {k} answered tick {r['tick']}, not {k + 1}")
        if r["flags"] & C.STEP_WATCHDOG_RESET:
            raise UserError(f"{client.url}: the board reset the firmware's watchdog at step {k}")
        late += bool(r["flags"] & C.STEP_LATE)
        missed += r["missed"]
    wall = time.perf_counter() - t0
    client.call(Cmd.RESET, C.RESET.pack(target=C.RESET_AGENT))     # the timer stops
    return {"period_ns": period, "steps": steps, "late": late, "missed": missed, "rate_hz": steps / wall}


def run(args):
    if args.seconds <= 0 or args.seconds > 600:
        raise UserError("--seconds must be more than 0 and at most 600")
    out = {}
    with port.client(args) as client:
        stages = [("PING", ping), ("INFO", info), ("LINK_STATS", link_stats)]
        stages += [(f"AG_STEP {hz} Hz", lambda c, hz=hz: lockstep(c, hz, args.seconds)) for hz in RATES_HZ]
        warned = False
        for name, stage in stages:
            try:
                out[name] = stage(client)
            except StatusError as e:
                raise UserError(f"{name}: {e}") from None
            short = _short(out[name])
            warned |= short
            if not args.json:
                print(f"{name:16} {'warn' if short else 'ok  '} {_said(out[name])}", flush=True)
    if args.json:
        print(json.dumps(out))
    return 1 if warned else 0


def _short(figures):
    """A stage whose figures show the board short: frames dropped, steps late, ticks missed."""
    return any(figures.get(k) for k in ("rx_dropped", "late", "missed"))


def _said(figures):
    return "  ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in figures.items())
