"""The board's SMP server without a board (sans-IO): SMP v1 and v2 answers to the same
refusal, "not supported" for what nobody serves, a failing handler answered and kept,
a handler that takes several passes, the two buffers, and what is not a request."""
import cbor2

import hal
from protocol import smp, smp_os
from protocol.smp_image import ImageGroup
from protocol.smp_server import BUFFER, BUFFERS, EINVAL, ENOTSUP, EUNKNOWN, SmpServer


def answers(server, *packets):
    """The server's answers (parsed) to these request packets, sent one after the other's
    answer as mcumgr's clients do."""
    out = b""
    for packet in packets:
        out += server.receive(smp.lines(packet))
        while server.busy:
            out += server.work()
    rx, found = smp.Packets(1 << 16), []
    for line in out.split(b"\n")[:-1]:
        data = rx.feed(line + b"\n")
        if data is not None:
            found.append(smp.parse(data))
    return found


def server_for(image):
    return SmpServer({**smp_os.handlers({"s": "MTB MRS"}, lambda mode: mode == 0),
                      **ImageGroup(image).handlers()})


def first_chunk(data=b"\x00" * 64, version=smp.V2):
    return smp.packet(smp.WRITE, 1, 1, {"off": 0, "len": 4096, "data": data, "image": 0}, 7, version)


def test_a_refusal_is_a_group_error_in_v2_and_its_translation_with_a_reason_in_v1():
    server = server_for(hal.Direct())
    (v2,) = answers(server, first_chunk())                      # no MCUboot magic
    (v1,) = answers(server, first_chunk(version=smp.V1))
    assert v2.header.version == smp.V2 and v2.body == {"err": {"group": 1, "rc": 23}}
    assert v1.header.version == smp.V1 and v1.body["rc"] == EUNKNOWN and "MCUboot" in v1.body["rsn"]
    assert (v2.header.op, v2.header.seq, v2.header.group, v2.header.command) == (smp.WRITE_RSP, 7, 1, 1)


def test_a_board_without_a_bootloader_says_so_and_reads_no_images():
    server = server_for(hal.Direct())
    magic = (0x96F3B83D).to_bytes(4, "little") + bytes(60)
    (upload,) = answers(server, first_chunk(magic))
    (state,) = answers(server, smp.packet(smp.READ, 1, 0, {}, 8))
    assert upload.body["rc"] == ENOTSUP and "no bootloader" in upload.body["rsn"]
    assert state.body == {"images": [], "splitStatus": 0}


def test_what_nobody_serves_is_not_supported():
    server = server_for(hal.Direct())
    replies = answers(server, smp.packet(smp.READ, 0, 2, {}, 1),        # task statistics
                      smp.packet(smp.READ, 63, 0, {}, 2),               # Zephyr's group
                      smp.packet(smp.WRITE, 0, 6, {}, 3))               # parameters are read, not written
    assert [r.body for r in replies] == [{"rc": ENOTSUP}] * 3


def test_os_group_answers_and_checks_its_arguments():
    server = server_for(hal.Direct())
    echo, bad_echo, params, info, bad_info, reset, no_reset = answers(
        server, smp.packet(smp.WRITE, 0, 0, {"d": "x"}, 1), smp.packet(smp.WRITE, 0, 0, {"d": 5}, 2),
        smp.packet(smp.READ, 0, 6, {}, 3), smp.packet(smp.READ, 0, 7, {"format": "s"}, 4),
        smp.packet(smp.READ, 0, 7, {"format": "z"}, 5), smp.packet(smp.WRITE, 0, 5, {}, 6),
        smp.packet(smp.WRITE, 0, 5, {"boot_mode": 1}, 7))
    assert echo.body == {"r": "x"} and bad_echo.body["rc"] == EINVAL
    assert params.body == {"buf_size": BUFFER, "buf_count": BUFFERS}
    assert info.body == {"output": "MTB MRS"} and bad_info.body["rc"] == EINVAL
    assert reset.body == {} and no_reset.body["rc"] == ENOTSUP


def test_a_failing_handler_is_answered_and_kept():
    def broken(body):
        raise KeyError("a bug")
    server = SmpServer({(0, 0, smp.WRITE): broken})
    (reply,) = answers(server, smp.packet(smp.WRITE, 0, 0, {"d": "x"}, 1))
    assert reply.body == {"rc": EUNKNOWN} and server.internal_errors == ["KeyError: 'a bug'"]


def test_a_slow_handler_runs_a_slice_a_pass_and_holds_one_more_request():
    def slow(body):
        for _ in range(5):
            yield
        return {"r": body["d"]}
    server = SmpServer({(0, 0, smp.WRITE): slow})
    lines = [line for i in range(4) for line in smp.lines(smp.packet(smp.WRITE, 0, 0, {"d": str(i)}, i))]
    assert server.receive(lines) == b"" and server.busy
    assert server.overflow == 4 - BUFFERS                     # one running, one waiting
    out = b""
    for _ in range(5):
        out += server.work()
    assert out == b""                                         # five slices: not yet
    out += server.work()
    for _ in range(6):
        out += server.work() if server.busy else b""
    bodies = [smp.parse(smp.Packets(4096).feed(line + b"\n")).body for line in out.split(b"\n")[:-1]]
    assert bodies == [{"r": "0"}, {"r": "1"}]


def test_responses_bad_cbor_and_header_lengths_are_not_requests():
    server = SmpServer({(0, 0, smp.WRITE): lambda body: {"r": "x"}})
    response = smp.packet(smp.WRITE_RSP, 0, 0, {"r": "x"}, 1)
    not_a_map = smp.Header(smp.WRITE, smp.V2, 0, 3, 0, 2, 0).pack() + cbor2.dumps([1, 2])
    cut = smp.packet(smp.WRITE, 0, 0, {"d": "x"}, 3)[:-1]
    assert answers(server, response, not_a_map, cut) == []
    assert server.bad_packets == 2
