"""LOG_LIST, LOG_READ, LOG_CHECK, LOG_ERASE and LOG_CONTROL on the emulated board's
UART model, with the host's sans-IO link: what they return is the chip's pages, the
check is the CRC-32 of exactly what LOG_READ gives, and reading while logging never
makes a tick late."""
import binascii

import pytest

from firmware import ride_ring
from firmware.app import main as firmware
from protocol import commands as C
from protocol.commands import Cmd, Status
from protocol.link import Link
from tests.firmware.test_logger import board_on, drain, ride_bytes, until_ready
from tools.logs import ridefile


class Host:
    """The host's link driven frame by frame against the board (time = simulated)."""

    def __init__(self, board):
        self.board, self.link = board, Link(timeout_s=0.5)
        self.worst_bus_s = 0.0
        end_frame = board.end_frame

        def measured():
            self.worst_bus_s = max(self.worst_bus_s, board._bus_s)
            return end_frame()
        board.end_frame = measured

    def step(self):
        """One frame of the board, with the host's bytes each way."""
        b = self.board
        b.uart.host_send(self.link.send(b.now()))
        b.frame()
        self.link.receive(b.uart.host_receive())

    def calls(self, requests, limit_s=30.0):
        """Responses (status, payload) to a list of (cmd, payload), 8 in flight."""
        reqs = [self.link.request(cmd, payload) for cmd, payload in requests]
        for _ in range(int(limit_s * 1000)):
            self.step()
            if all(r.done for r in reqs):
                return [(r.response.status, r.response.payload) for r in reqs]
        raise AssertionError("no answer")

    def call(self, cmd, payload=b""):
        return self.calls([(cmd, payload)])[0]


def listing(host):
    status, payload = host.call(Cmd.LOG_LIST, C.LOG_LIST.pack(first=0))
    assert status == Status.OK
    head = C.LOG_LISTED.unpack(payload)
    raw, size = head["entries"], C.LOG_ENTRY.size
    return head["total"], [C.LOG_ENTRY.unpack(raw[i:i + size]) for i in range(0, len(raw), size)]


def read_all(host, ride, length):
    step = C.LOG_READ_MAX                               # a 1024-byte payload less the offset
    chunks = host.calls([(Cmd.LOG_READ, C.LOG_READ.pack(ride=ride, offset=o, length=min(step, length - o)))
                         for o in range(0, length, step)])
    out = b""
    for status, payload in chunks:
        assert status == Status.OK
        reply = C.LOG_DATA.unpack(payload)
        assert reply["offset"] == len(out)
        out += reply["data"]
    assert len(out) == length
    return out


@pytest.fixture
def logging_board(tmp_path):
    board = board_on(tmp_path, "iso-d-5", log_hz=1000)
    board.boot(firmware)
    until_ready(board)
    return board


def test_read_while_logging_and_check_what_was_read(logging_board):
    board = logging_board
    app = board.main_loop.__self__
    host = Host(board)
    board.run(1.0)
    total, (entry,) = listing(host)
    assert total == 1 and entry["ride"] == 1 and entry["flags"] == 0 and entry["rate_hz"] == 1000
    assert entry["length"] == app.logger.ring.rides[1].length > 8 * 1056
    data = read_all(host, 1, entry["length"])           # the ride goes on meanwhile
    assert data == ride_bytes(board, app.logger.ring.rides[1])[:len(data)]
    assert app.overruns == 0 and board.timer_ticks == board.frames
    assert host.worst_bus_s < 0.6 * board.period.seconds
    status, _ = host.call(Cmd.LOG_CHECK, C.LOG_RIDE.pack(ride=1))
    assert status == Status.BUSY                        # the check runs in the background
    (status, payload), = host.calls([(Cmd.LOG_CONTROL, C.LOG_CONTROL.pack(action=C.LOG_STOP))])
    assert status == Status.OK and C.LOG_RIDE.unpack(payload)["ride"] == 1
    for _ in range(200):
        status, payload = host.call(Cmd.LOG_CHECK, C.LOG_RIDE.pack(ride=1))
        if status == Status.OK:
            break
    assert status == Status.OK
    checked = C.LOG_CHECKED.unpack(payload)
    _, (entry,) = listing(host)
    assert entry["flags"] == C.LOG_COMPLETE and checked["length"] == entry["length"]
    whole = read_all(host, 1, entry["length"])
    assert whole[:len(data)] == data and whole == ride_bytes(board, app.logger.ring.rides[1])
    assert checked["crc32"] == binascii.crc32(whole)
    rf = ridefile.decode(whole)
    assert rf.last and not rf.warnings
    end = C.LOG_READ.pack(ride=1, offset=len(whole), length=16)
    past = C.LOG_READ.pack(ride=1, offset=len(whole) + 1, length=16)
    (s_end, p_end), (s_past, _) = host.calls([(Cmd.LOG_READ, end), (Cmd.LOG_READ, past)])
    assert s_end == Status.OK and C.LOG_DATA.unpack(p_end) == {"offset": len(whole), "data": b""}
    assert s_past == Status.OUT_OF_RANGE
    assert host.worst_bus_s < 0.6 * board.period.seconds and app.overruns == 0


def test_control_erase_and_bad_requests(logging_board):
    host = Host(logging_board)
    logging_board.run(0.3)

    def status(cmd, payload):
        return host.call(cmd, payload)[0]
    ctl = lambda a: host.call(Cmd.LOG_CONTROL, C.LOG_CONTROL.pack(action=a))  # noqa: E731
    assert C.LOG_RIDE.unpack(ctl(C.LOG_START)[1])["ride"] == 1      # already recording: that one
    assert status(Cmd.LOG_ERASE, C.LOG_RIDE.pack(ride=1)) == Status.NOT_ALLOWED
    assert C.LOG_RIDE.unpack(ctl(C.LOG_STOP)[1])["ride"] == 1
    assert C.LOG_RIDE.unpack(ctl(C.LOG_STOP)[1])["ride"] == 1      # stopping twice: the same
    assert C.LOG_RIDE.unpack(ctl(C.LOG_START)[1])["ride"] == 2
    logging_board.run(0.2)
    ctl(C.LOG_STOP)
    assert status(Cmd.LOG_CONTROL, C.LOG_CONTROL.pack(action=7)) == Status.BAD_ARGUMENT
    st, payload = host.call(Cmd.LOG_READ, C.LOG_READ.pack(ride=1, offset=0, length=1024))
    assert st == Status.OK and len(C.LOG_DATA.unpack(payload)["data"]) == C.LOG_READ_MAX == 1020
    assert status(Cmd.LOG_READ, C.LOG_READ.pack(ride=9, offset=0, length=16)) == Status.NOT_FOUND
    assert status(Cmd.LOG_READ, C.LOG_READ.pack(ride=1, offset=10 ** 8, length=16)) == Status.OUT_OF_RANGE
    assert status(Cmd.LOG_CHECK, C.LOG_RIDE.pack(ride=9)) == Status.NOT_FOUND
    assert status(Cmd.LOG_LIST, b"\x00") == Status.BAD_LENGTH
    assert status(Cmd.LOG_ERASE, C.LOG_RIDE.pack(ride=9)) == Status.NOT_FOUND
    assert status(Cmd.LOG_ERASE, C.LOG_RIDE.pack(ride=1)) == Status.OK
    assert [e["ride"] for e in listing(host)[1]] == [2]
    assert status(Cmd.LOG_ERASE, C.LOG_RIDE.pack(ride=C.LOG_ALL)) == Status.OK
    assert listing(host) == (0, [])
    status_, payload = host.call(Cmd.LOG_READ, C.LOG_READ.pack(ride=2, offset=0, length=16))
    assert status_ == Status.NOT_FOUND


def test_a_downloads_check_is_done_when_its_last_read_is(logging_board):
    """LOG_CHECK first, then LOG_READ in order (as `mrs logs download` does): the reads'
    slices feed the check, so the CRC is known when the last read is answered even if no
    pass was left free for the check (here the reads run alone, without the main loop)."""
    board = logging_board
    app = board.main_loop.__self__
    board.run(1.0)
    ride = app.logger.stop()
    board.run(0.05)
    assert app.log_service.check(ride.number) is None        # started, not done
    whole = b""
    while len(whole) < ride.length:
        status, payload = drain(app.log_service.read(ride.number, len(whole), C.LOG_READ_MAX))
        assert status == Status.OK
        whole += C.LOG_DATA.unpack(payload)["data"]
    assert app.log_service.check(ride.number) == (len(whole), binascii.crc32(whole))
    assert whole == ride_bytes(board, ride)



def test_a_read_ahead_of_the_check_is_not_folded_into_it(logging_board):
    """Only bytes at the check's own position count for it: a read further on (a resumed
    download, another tool) leaves the CRC to the bytes in order."""
    board = logging_board
    app = board.main_loop.__self__
    board.run(1.0)
    ride = app.logger.stop()
    board.run(0.05)
    assert app.log_service.check(ride.number) is None
    drain(app.log_service.read(ride.number, 100, 200))       # ahead of the check in its page: not its bytes
    whole = b""
    while len(whole) < ride.length:
        status, payload = drain(app.log_service.read(ride.number, len(whole), C.LOG_READ_MAX))
        whole += C.LOG_DATA.unpack(payload)["data"]
    assert app.log_service.check(ride.number) == (len(whole), binascii.crc32(whole))


def test_a_read_the_ring_overtakes_answers_io_error_not_another_rides_bytes(tmp_path, monkeypatch):
    """LOG_READ runs over several passes; a page of the ride that the ring erases for a
    newer ride meanwhile would hand the host that ride's bytes under the old ride's
    number: IO_ERROR instead, and the host reads again what is still there."""
    monkeypatch.setattr(ride_ring, "RING", 16)
    board = board_on(tmp_path, "iso-d-5", log_hz=1000)
    board.boot(firmware)
    app = until_ready(board)
    log = app.logger
    board.run(0.5)
    log.stop()                                          # ride 1: the ring's oldest pages
    board.run(0.05)
    log.start(app.ticks)
    first = log.ring.rides[1].pages[0]
    read = app.log_service.read(1, 0, C.LOG_READ_MAX)
    next(read)                                          # a slice is read, the rest waits
    for _ in range(20_000):                             # ride 2 comes round the ring to it
        if log.ring.owner[first] != 1:
            break
        board.frame()
    else:
        raise AssertionError("the ring never came round to ride 1's first page")
    assert drain(read) == (Status.IO_ERROR, b"")
    assert 1 not in log.ring.rides or first not in log.ring.rides[1].pages
