"""The agent, sans-IO: one AG_STEP is one frame boundary of the in-process board, and no
request — however malformed — makes it fail (an INTERNAL answer would mean a handler
raised)."""
import itertools

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emulator.agent import Agent
from emulator.board import EmulatedBoard
from protocol import commands as C
from protocol.commands import Cmd, Kind, Status
from protocol.frame import Decoder, Frame, encode
from tools.board import emulator as serve
from tools.board.emulator import agent_info

SEQ = itertools.count(1)


def ask(agent, cmd, payload=b""):
    seq = next(SEQ) & 0xFF
    (reply,) = Decoder().feed(agent.receive(encode(Frame(seq, cmd, Kind.REQUEST, 0, payload))))
    return reply


def test_steps_follow_the_in_process_frame(tmp_path):
    agent = Agent(EmulatedBoard(tmp_path / "a", seed=4), agent_info(4))
    ref = EmulatedBoard(tmp_path / "b", seed=4)
    ref.boot(None)
    period = C.AG_STARTED.unpack(ask(agent, Cmd.AG_START, C.AG_START.pack(tick_hz=1000)).payload)
    assert period["period_ns"] == 1_000_434                  # Timer B quantization
    ref.timer.start(1000, lambda: None)
    for k in range(50):
        code = (k * 97) % 4096
        r = ask(agent, Cmd.AG_STEP, C.AG_STEP.pack(tick=k, dac=code, dac_pd=0, wdt_kick=0))
        step = C.AG_STEPPED.unpack(r.payload)
        if k > 0:
            ref.dac.write((k - 1) * 97 % 4096)
            ref.end_frame()
        ref.begin_frame()
        assert step["tick"] == k + 1 and step["adc"] == tuple(ref.adc.scan())
    bad = ask(agent, Cmd.AG_STEP, C.AG_STEP.pack(tick=7, dac=0, dac_pd=0, wdt_kick=0))
    assert bad.status == Status.BAD_ARGUMENT


def test_watchdog_reset_is_flagged_and_stops_the_timer(tmp_path):
    agent = Agent(EmulatedBoard(tmp_path, seed=1), agent_info(1))
    ask(agent, Cmd.AG_START, C.AG_START.pack(tick_hz=1000))
    ask(agent, Cmd.AG_STEP, C.AG_STEP.pack(tick=0, dac=0, dac_pd=0, wdt_kick=0))
    flags = []
    for k in range(1, 400):
        kick = C.WDT_START if k == 1 else C.WDT_NONE     # 0.25 s, never kicked again
        r = ask(agent, Cmd.AG_STEP, C.AG_STEP.pack(tick=k, dac=0, dac_pd=0, wdt_kick=kick))
        flags.append(C.AG_STEPPED.unpack(r.payload)["flags"])
        if flags[-1] & C.STEP_WATCHDOG_RESET:
            break
    assert 249 <= len(flags) <= 252
    after = ask(agent, Cmd.AG_STEP, C.AG_STEP.pack(tick=k + 1, dac=0, dac_pd=0, wdt_kick=0))
    assert after.status == Status.NOT_ALLOWED                 # until AG_START again


REQUEST_LAYOUTS = {Cmd.AG_START: C.AG_START, Cmd.AG_STEP: C.AG_STEP, Cmd.AG_LCD: C.AG_LCD,
                   Cmd.AG_FLASH: C.AG_FLASH, Cmd.AG_NVM: C.AG_NVM, Cmd.RESET: C.RESET,
                   Cmd.SET_BAUD: C.SET_BAUD, Cmd.SIM_RIDE: C.SIM_RIDE, Cmd.SIM_RESULT: C.SIM_RESULT}
# payloads of the right size (random fields) as well as random bytes
well_sized = st.sampled_from(list(REQUEST_LAYOUTS)).flatmap(
    lambda cmd: st.tuples(st.just(cmd), st.binary(min_size=REQUEST_LAYOUTS[cmd].size,
                                                   max_size=REQUEST_LAYOUTS[cmd].size + 8)))
anything = st.tuples(st.sampled_from(list(Cmd) + [0x7F]), st.binary(max_size=40))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.one_of(well_sized, anything), max_size=12))
def test_no_request_makes_a_handler_fail(tmp_path, requests):
    agent = Agent(EmulatedBoard(tmp_path, seed=0), agent_info(0))
    wire = b"".join(encode(Frame(i, cmd, Kind.REQUEST, 0, p)) for i, (cmd, p) in enumerate(requests))
    replies = Decoder().feed(agent.receive(wire))
    assert len(replies) == len(requests)
    assert all(r.status != Status.INTERNAL for r in replies), agent.responder.internal_errors


SIM_LAYOUTS = {Cmd.SIM_RIDE: C.SIM_RIDE, Cmd.SIM_RESULT: C.SIM_RESULT, Cmd.SIM_PRESS: C.SIM_PRESS,
               Cmd.SIM_LCD: C.SIM_LCD}
sim_ride = st.builds(lambda name, seed, ms: (Cmd.SIM_RIDE, C.SIM_RIDE.pack(seed=seed, duration_ms=ms,
                                                                          scenario=name)),
                     st.one_of(st.sampled_from([b"bump-50", b"iso-c-5", b"nope", b""]), st.binary(max_size=12)),
                     st.integers(0, 2 ** 32 - 1), st.integers(0, 30))
sim_any = st.sampled_from(list(SIM_LAYOUTS)).flatmap(
    lambda cmd: st.tuples(st.just(cmd), st.binary(max_size=SIM_LAYOUTS[cmd].size + 6)))
steps = st.builds(lambda k: (Cmd.AG_STEP, C.AG_STEP.pack(tick=k, dac=0, dac_pd=0, wdt_kick=0)),
                  st.integers(0, 40))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.one_of(sim_ride, sim_any, steps), max_size=10))
def test_sim_ride_and_result_never_make_the_agent_fail(tmp_path, requests):
    """The emulated board's SIM_* extension, with the bench's make_board and score (as
    `mrs emulator` serves it): any payload, any order, with steps between — one answer
    each, never INTERNAL."""
    agent = serve.agent(tmp_path, 0)
    wire = b"".join(encode(Frame(i, cmd, Kind.REQUEST, 0, p)) for i, (cmd, p) in enumerate(requests))
    replies = Decoder().feed(agent.receive(wire))
    assert len(replies) == len(requests)
    assert all(r.status != Status.INTERNAL for r in replies), agent.responder.internal_errors
    agent.board.close()
