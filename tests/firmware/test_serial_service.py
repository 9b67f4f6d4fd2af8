"""The application's end of the link, on the emulated board's UART model (bytes move at
the baud rate through a 255-byte FIFO): the common commands, SET_BAUD and its fallback,
RESET through the watchdog."""
from emulator.board import EmulatedBoard
from firmware.app import main as firmware
from protocol import commands as C
from protocol.commands import Cmd, Kind, Mode, Status
from protocol.frame import Decoder, Frame, encode


def exchange(board, frames, seconds=0.2):
    board.uart.host_send(b"".join(encode(Frame(i, cmd, Kind.REQUEST, 0, p))
                                  for i, (cmd, p) in enumerate(frames)))
    got, d = [], Decoder()
    for _ in range(int(seconds * 1000)):
        board.frame()
        got += d.feed(board.uart.host_receive())
        if len(got) == len(frames):
            break
    return got


def test_info_ping_and_unknown(tmp_path):
    board = EmulatedBoard(tmp_path)
    board.boot(firmware)
    big = bytes(range(256)) * 4                      # 1036 bytes on the wire: 4 FIFO loads
    info, ping, unknown = exchange(board, [(Cmd.INFO, b""), (Cmd.PING, big), (0x7F, b"")])
    assert C.INFO.unpack(info.payload)["mode"] == Mode.APP
    assert ping.payload == big and ping.status == Status.OK
    assert unknown.status == Status.UNKNOWN_COMMAND and unknown.seq == 2
    assert board.uart.overruns == 0


def test_set_baud_switches_after_its_response_then_falls_back(tmp_path):
    board = EmulatedBoard(tmp_path)
    board.boot(firmware)
    (reply,) = exchange(board, [(Cmd.SET_BAUD, C.SET_BAUD.pack(baud=921600))])
    assert reply.status == Status.OK
    board.run(0.01)
    assert board.uart.baud == 921600
    board.run(1.9)
    assert board.uart.baud == 921600
    board.run(0.2)                                   # 2 s without a valid frame
    assert board.uart.baud == 115200


def test_reset_reboots_through_the_watchdog(tmp_path):
    board = EmulatedBoard(tmp_path)
    board.boot(firmware)
    (reply,) = exchange(board, [(Cmd.RESET, C.RESET.pack(target=0))])
    assert reply.status == Status.OK and board.boots == 1
    board.run(2.1)
    assert board.boots == 2 and board.last_reset == "watchdog"
    (other,) = exchange(board, [(Cmd.RESET, C.RESET.pack(target=C.RESET_AGENT))])
    assert other.status == Status.NOT_ALLOWED
