"""The board's C agent (board/agent.c, link.c) on the emulated board, sans-IO, against
the emulator's Python agent: the same answers to the same requests, however malformed;
the link's rules (memory, duplicates, requests in flight, baud fallback); Timer B's
quantization at every rate."""
import itertools
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emulator.agent import Agent
from emulator.board import EmulatedBoard
from emulator.c_agent import CAgent, ffi, lib
from emulator.chips.rabbit import TimerB
from protocol import commands as C
from protocol.commands import Cmd, Kind, Status
from protocol.frame import MAX_ENCODED, Decoder, Frame, encode
from tools.board.emulator import agent_info

SEQ = itertools.count(1)


def pair(folder, seed=4, revision=1):
    """The Python agent and the C agent, each on its own board of the same seed."""
    py = Agent(EmulatedBoard(folder / "py", seed=seed, revision=revision), agent_info(seed, revision))
    c = CAgent(EmulatedBoard(folder / "c", seed=seed, revision=revision), revision, seed)
    return py, c


def request(cmd, payload=b"", seq=None):
    return encode(Frame(next(SEQ) & 0xFF if seq is None else seq, cmd, Kind.REQUEST, 0, payload))


def ask(agent, cmd, payload=b"", seq=None):
    (reply,) = Decoder().feed(agent.receive(request(cmd, payload, seq)))
    return reply


def step(tick, dac=0, kick=C.WDT_NONE):
    return C.AG_STEP.pack(tick=tick, dac=dac, dac_pd=0, wdt_kick=kick)


def test_info_says_agent_mode_and_the_boards_revision(tmp_path):
    _, c = pair(tmp_path, revision=2)
    info = C.INFO.unpack(ask(c, Cmd.INFO).payload)
    assert (info["mode"], info["board_id"], info["hw_rev"], info["serial"]) == (2, 0x4D52, 2, 4)
    assert (info["df_pages"], info["df_page_size"], info["max_payload"]) == (8192, 1056, 1024)
    assert info["name"].rstrip(b"\0") == b"MTB MRS agent"


def test_a_ride_of_steps_flash_lcd_and_nvm_answers_as_the_python_agent(tmp_path):
    py, c = pair(tmp_path)
    script = [(Cmd.AG_START, C.AG_START.pack(tick_hz=1000)),
              (Cmd.AG_LCD, C.AG_LCD.pack(op=2, row=0, col=0)),
              (Cmd.AG_LCD, C.AG_LCD.pack(op=1, row=1, col=3, text=b"hello\xff world, cut here"))]
    for k in range(300):
        script.append((Cmd.AG_STEP, step(k, (k * 97) % 4096, C.WDT_START + 1 if k == 1 else k % 2)))
        if k % 37 == 5:
            script += [(Cmd.AG_FLASH, C.AG_FLASH.pack(op=C.FLASH_WRITE_BUFFER, buffer=k % 2, page=0,
                                                      offset=10, data=bytes(range(k % 200)))),
                       (Cmd.AG_FLASH, C.AG_FLASH.pack(op=C.FLASH_PROGRAM, buffer=k % 2, page=k, offset=0)),
                       (Cmd.AG_FLASH, C.AG_FLASH.pack(op=C.FLASH_STATUS, buffer=0, page=0, offset=0)),
                       (Cmd.AG_FLASH, C.AG_FLASH.pack(op=C.FLASH_READ, buffer=0, page=max(0, k - 37),
                                                      offset=5, data=(300).to_bytes(2, "little")))]
    script += [(Cmd.AG_FLASH, C.AG_FLASH.pack(op=C.FLASH_ID, buffer=0, page=0, offset=0)),
               (Cmd.AG_NVM, C.AG_NVM.pack(op=C.NVM_WRITE, offset=100, length=5, data=b"abcde")),
               (Cmd.AG_NVM, C.AG_NVM.pack(op=C.NVM_READ, offset=98, length=10))]
    for cmd, payload in script:
        seq = next(SEQ) & 0xFF
        assert ask(c, cmd, payload, seq) == ask(py, cmd, payload, seq), Cmd(cmd).name
    assert c.board.lcd_text() == py.board.lcd_text() == ["                ", "   hello? world,"]
    assert c.board.dac_chip.code == py.board.dac_chip.code
    assert (c.board.frames, c.board.plant.S.tolist()) == (py.board.frames, py.board.plant.S.tolist())
    c.board.close()
    py.board.close()
    for file in ("dataflash.bin", "dataflash.wear", "userblock.bin"):
        assert (tmp_path / "c" / file).read_bytes() == (tmp_path / "py" / file).read_bytes(), file


def test_the_watchdog_resets_the_firmware_at_the_same_step(tmp_path):
    py, c = pair(tmp_path, seed=1)
    flagged = {}
    for name, agent in (("py", py), ("c", c)):
        ask(agent, Cmd.AG_START, C.AG_START.pack(tick_hz=1000))
        ask(agent, Cmd.AG_STEP, step(0))
        for k in range(1, 400):
            r = C.AG_STEPPED.unpack(ask(agent, Cmd.AG_STEP, step(k, kick=C.WDT_START if k == 1 else 0)).payload)
            if r["flags"] & C.STEP_WATCHDOG_RESET:
                flagged[name] = k
                break
        assert ask(agent, Cmd.AG_STEP, step(k + 1)).status == Status.NOT_ALLOWED    # until AG_START
    assert flagged["c"] == flagged["py"] and 249 <= flagged["c"] <= 252


def test_bad_input_gets_the_status_the_protocol_names(tmp_path):
    _, c = pair(tmp_path)
    assert ask(c, Cmd.AG_STEP, step(0)).status == Status.NOT_ALLOWED           # before AG_START
    assert ask(c, Cmd.AG_START, b"\x01").status == Status.BAD_LENGTH
    assert ask(c, Cmd.AG_START, C.AG_START.pack(tick_hz=0)).status == Status.OUT_OF_RANGE
    assert ask(c, Cmd.AG_START, C.AG_START.pack(tick_hz=1000)).status == Status.OK
    assert ask(c, Cmd.AG_STEP, step(5)).status == Status.BAD_ARGUMENT           # not the tick expected
    assert ask(c, Cmd.AG_STEP, C.AG_STEP.pack(tick=0, dac=4096, dac_pd=0, wdt_kick=0)).status == Status.BAD_ARGUMENT
    flash = C.AG_FLASH.pack
    assert ask(c, Cmd.AG_FLASH, flash(op=1, buffer=0, page=8192, offset=0)).status == Status.OUT_OF_RANGE
    assert ask(c, Cmd.AG_FLASH, flash(op=1, buffer=2, page=0, offset=0)).status == Status.OUT_OF_RANGE
    assert ask(c, Cmd.AG_FLASH, flash(op=1, buffer=0, page=0, offset=1056)).status == Status.OUT_OF_RANGE
    assert ask(c, Cmd.AG_FLASH, flash(op=2, buffer=0, page=0, offset=1000, data=bytes(57))).status == Status.OUT_OF_RANGE
    assert ask(c, Cmd.AG_FLASH, flash(op=9, buffer=0, page=0, offset=0)).status == Status.BAD_ARGUMENT
    assert ask(c, Cmd.AG_NVM, C.AG_NVM.pack(op=0, offset=4000, length=100)).status == Status.OUT_OF_RANGE
    assert ask(c, Cmd.AG_NVM, C.AG_NVM.pack(op=1, offset=0, length=3, data=b"ab")).status == Status.BAD_LENGTH
    assert ask(c, Cmd.AG_LCD, C.AG_LCD.pack(op=1, row=2, col=0)).status == Status.OUT_OF_RANGE
    assert ask(c, Cmd.RESET, C.RESET.pack(target=0)).status == Status.NOT_ALLOWED
    for cmd in (0x7F, Cmd.SIM_RIDE, Cmd.PARAM_COUNT, Cmd.BL_STATUS):             # a board with no SIM_*
        assert ask(c, cmd).status == Status.UNKNOWN_COMMAND
    before = C.LINK_STATS.unpack(ask(c, Cmd.LINK_STATS).payload)
    junk = b"\x11" * (MAX_ENCODED + 50) + b"\0" + b"\x03\x01\x02\0" + request(Cmd.PING, b"x")[:-3] + b"\0"
    assert c.receive(junk) == b""
    after = C.LINK_STATS.unpack(ask(c, Cmd.LINK_STATS).payload)
    assert after["rx_dropped"] - before["rx_dropped"] == 3                      # oversized, length, crc
    assert ask(c, Cmd.PING, b"still here").payload == b"still here"


def test_a_repeat_is_answered_from_memory_and_not_executed(tmp_path):
    _, c = pair(tmp_path)
    ask(c, Cmd.AG_START, C.AG_START.pack(tick_hz=1000))
    ask(c, Cmd.AG_STEP, step(0))
    first = c.receive(request(Cmd.AG_STEP, step(1, 2000), seq=77))
    frames = c.board.frames
    again = c.receive(request(Cmd.AG_STEP, step(1, 2000), seq=77))
    assert again == first and c.board.frames == frames                    # the bike did not move
    assert C.LINK_STATS.unpack(ask(c, Cmd.LINK_STATS).payload)["duplicates"] == 1


def test_eight_in_flight_come_back_in_order_and_retries_of_them_from_memory(tmp_path):
    _, c = pair(tmp_path)
    ask(c, Cmd.AG_START, C.AG_START.pack(tick_hz=1000))
    window = [(Cmd.AG_STEP, step(k)) for k in range(4)] + [(Cmd.PING, bytes([k]) * 300) for k in range(4)]
    wire = b"".join(request(cmd, p, seq=200 + i) for i, (cmd, p) in enumerate(window))
    replies = Decoder().feed(c.receive(wire))
    assert [(r.seq, r.cmd, r.status) for r in replies] == [(200 + i, cmd, 0) for i, (cmd, _) in enumerate(window)]
    assert [C.AG_STEPPED.unpack(r.payload)["tick"] for r in replies[:4]] == [1, 2, 3, 4]
    again = Decoder().feed(c.receive(wire))                              # every answer lost: all retried
    assert again == replies
    assert C.LINK_STATS.unpack(ask(c, Cmd.LINK_STATS).payload)["duplicates"] == 8


def test_set_baud_moves_after_its_answer_and_falls_back(tmp_path):
    _, c = pair(tmp_path)
    assert ask(c, Cmd.SET_BAUD, C.SET_BAUD.pack(baud=12345)).status == Status.OUT_OF_RANGE
    (reply,) = Decoder().feed(c.receive(request(Cmd.SET_BAUD, C.SET_BAUD.pack(baud=921600)), now_ms=1000))
    assert reply.status == Status.OK and c.baud == 921600
    c.poll(2999)
    assert c.baud == 921600
    c.poll(3000)                                # no valid frame within 2 s of the switch
    assert c.baud == 115200
    c.receive(request(Cmd.SET_BAUD, C.SET_BAUD.pack(baud=460800)), now_ms=5000)
    c.receive(request(Cmd.PING, b"hi"), now_ms=6000)
    c.poll(15999)
    assert c.baud == 460800                     # heard at 6 s: it waits for 10 s of silence
    c.poll(16000)
    assert c.baud == 115200


def test_timer_b_quantizes_every_rate_as_the_chip_model():
    period = ffi.new("struct timerb_period *")
    for rate in range(1, 10_001):
        lib.timerb_configure(rate, period)
        ref = TimerB.configure(rate)
        assert (period.divider, period.step, period.matches, period.cycles) == \
               (ref.divider, ref.match_step, ref.matches, ref.cycles), rate
        assert lib.timerb_ns(period.cycles) == ref.ns, rate


# requests of the right size with random fields, and random bytes, for every command
LAYOUTS = {Cmd.AG_START: C.AG_START, Cmd.AG_STEP: C.AG_STEP, Cmd.AG_LCD: C.AG_LCD,
           Cmd.AG_FLASH: C.AG_FLASH, Cmd.AG_NVM: C.AG_NVM, Cmd.RESET: C.RESET,
           Cmd.SET_BAUD: C.SET_BAUD, Cmd.PING: C.PING, Cmd.LINK_STATS: C.EMPTY}
well_sized = st.sampled_from(list(LAYOUTS)).flatmap(
    lambda cmd: st.tuples(st.just(cmd), st.binary(min_size=LAYOUTS[cmd].size, max_size=LAYOUTS[cmd].size + 8)))
anything = st.tuples(st.sampled_from(list(Cmd) + [0x7F, 0xFF]).filter(lambda c: c != Cmd.INFO),
                     st.binary(max_size=40))
starts = st.just((Cmd.AG_START, C.AG_START.pack(tick_hz=1000)))
steps = st.builds(lambda k, dac, kick: (Cmd.AG_STEP, step(k, dac, kick)),
                  st.integers(0, 6), st.integers(0, 4095), st.integers(0, 6))
flash = st.builds(lambda op, buf, page, offset, data: (Cmd.AG_FLASH, C.AG_FLASH.pack(
    op=op, buffer=buf, page=page, offset=offset, data=data)),
    st.integers(0, 7), st.integers(0, 2), st.sampled_from([0, 1, 8191, 8192]),
    st.sampled_from([0, 3, 1000, 1055, 1056]), st.binary(max_size=80))


def counted(frame):
    """A frame with LINK_STATS's counters left out."""
    return frame._replace(payload=b"") if frame.cmd == Cmd.LINK_STATS else frame


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.one_of(well_sized, anything, starts, steps, flash), max_size=14))
def test_any_requests_get_the_python_agents_answers(requests):
    with tempfile.TemporaryDirectory() as folder:
        py, c = pair(Path(folder))
        wire = b"".join(request(cmd, p, seq=i) for i, (cmd, p) in enumerate(requests))
        expected = Decoder().feed(py.receive(wire))
        got = Decoder().feed(c.receive(wire))
        assert [counted(f) for f in got] == [counted(f) for f in expected] and len(got) == len(requests)
        for mine, theirs in zip(got, expected):
            if mine.cmd == Cmd.LINK_STATS and mine.status == Status.OK:
                # the C link counts what it has read when it answers, the Python one the
                # whole of what arrived with the request
                assert all(m <= t for m, t in zip(*(C.LINK_STATS.struct.unpack(f.payload)
                                                    for f in (mine, theirs))))
        assert c.internal_errors == [] and c.baud == py.baud
        c.board.close()
        py.board.close()


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(0, 1024), min_size=1, max_size=40), st.randoms(use_true_random=False))
def test_the_memory_keeps_what_fits_and_a_step_is_never_run_twice(sizes, rng):
    """AG_STEPs among PINGs of any size up to a kilobyte: every step is retried after the
    pings that follow it. While the answers since it (its own included) fit half the
    arena and number at most 16, the retry must come from memory — the same bytes, the
    bike not moved; once evicted it is executed again and refused (BAD_ARGUMENT: not the
    tick the board expects), never run twice."""
    with tempfile.TemporaryDirectory() as folder:
        _, c = pair(Path(folder))
        ask(c, Cmd.AG_START, C.AG_START.pack(tick_hz=1000))
        seq = itertools.count(100)
        tick = 0
        for n in sizes:
            s = next(seq) & 0xFF
            first = c.receive(request(Cmd.AG_STEP, step(tick), seq=s))
            tick += 1
            pings = [rng.randbytes(rng.randrange(n + 1)) for _ in range(rng.randrange(4))]
            for p in pings:
                assert Decoder().feed(c.receive(request(Cmd.PING, p, seq=next(seq) & 0xFF)))[0].payload == p
            frames = c.board.frames
            again = c.receive(request(Cmd.AG_STEP, step(tick - 1), seq=s))
            kept = 24 + sum(map(len, pings)) <= 1024 and len(pings) < 16
            if again == first:
                assert c.board.frames == frames                      # from memory: not run again
            else:
                (r,) = Decoder().feed(again)
                assert not kept and r.status == Status.BAD_ARGUMENT and c.board.frames == frames
        c.board.close()


def test_without_steps_the_coil_goes_to_the_fail_safe(tmp_path):
    """A host that stops stepping leaves the coil at its last command only for the
    fail-safe's 50 ticks: then the DAC gets code 0 (coil off), until steps come again."""
    _, c = pair(tmp_path)
    ask(c, Cmd.AG_START, C.AG_START.pack(tick_hz=1000))
    ask(c, Cmd.AG_STEP, step(0))
    ask(c, Cmd.AG_STEP, step(1, 3000))
    assert c.board.dac_chip.code == 3000
    for _ in range(50):                                 # Timer B runs on, no step comes
        lib.agent_tick()
        c.poll(0)
    assert c.board.dac_chip.code == 3000
    lib.agent_tick()
    c.poll(0)
    assert c.board.dac_chip.code == 0
    r = C.AG_STEPPED.unpack(ask(c, Cmd.AG_STEP, step(2, 1234)).payload)
    assert r["flags"] & C.STEP_LATE and r["missed"] == 51 and c.board.dac_chip.code == 1234   # 51 + its own tick


def test_a_chip_model_that_fails_makes_that_answer_internal(tmp_path, monkeypatch):
    _, c = pair(tmp_path)
    ask(c, Cmd.AG_START, C.AG_START.pack(tick_hz=1000))

    def broken(tx):
        raise RuntimeError("the ADC model broke")
    monkeypatch.setattr(c.board.ads, "transaction", broken)
    assert ask(c, Cmd.AG_STEP, step(0)).status == Status.INTERNAL
    assert c.internal_errors == ["RuntimeError: the ADC model broke"]
    assert ask(c, Cmd.PING, b"on").payload == b"on"                 # the next answer is its own


def test_kilobyte_answers_are_whole(tmp_path):
    """The longest answers: a 1024-byte read of an erased user block (0xFF: COBS's
    longest encoding) and a kilobyte PING, as the Python agent gives them."""
    py, c = pair(tmp_path)
    for cmd, payload in ((Cmd.AG_NVM, C.AG_NVM.pack(op=C.NVM_READ, offset=0, length=1024)),
                         (Cmd.PING, b"\xff" * 1024), (Cmd.PING, bytes(range(1, 256)) * 4 + b"\x01" * 4)):
        seq = next(SEQ) & 0xFF
        assert ask(c, cmd, payload, seq) == ask(py, cmd, payload, seq)
