"""SMP uploads to the running application in process, over the board's UART model: the
control law keeps its ticks while the flash is written (late only in the sector erases,
which hold the CPU), at the line's full 921600 baud; and power cuts at random instants
of uploads (the fault campaign's way: the board object dropped, a new one powered up on
the same folder) always leave the running image booting, and the upload of the same
image, started again, goes on from what the slot's flash kept and finishes."""
import hashlib
import random

from emulator.chips.sst39sf040 import SECTOR
from protocol import mcuboot, smp
from tests.firmware.test_logger import drain
from tests.test_bootloader import DEV_PUBLIC, images, new_board, running  # noqa: F401 — the images fixture

LINE = 128
CHUNK = 700


class SmpHost:
    """An SMP client a frame at a time against an in-process board."""

    def __init__(self, board):
        self.board, self.packets, self.seq, self.buffer = board, smp.Packets(1 << 16), 0, b""

    def call(self, op, group, command, body):
        """A generator, a board frame a step: the response's body."""
        self.seq = (self.seq + 1) & 0xFF
        self.board.uart.host_send(b"".join(smp.lines(smp.packet(op, group, command, body, self.seq), LINE)))
        for _ in range(30_000):
            self.board.frame()
            self.buffer += self.board.uart.host_receive()
            while b"\n" in self.buffer:
                line, self.buffer = self.buffer.split(b"\n", 1)
                data = self.packets.feed(line + b"\n")
                if data is not None:
                    return smp.parse(data).body
            yield
        raise AssertionError("no SMP answer")


def upload(host, data):
    """A generator: the whole upload; returns the offsets the board answered."""
    offsets, off = [], 0
    sha = hashlib.sha256(data).digest()
    while True:
        body = {"off": off, "data": data[off:off + CHUNK]}
        if off == 0:
            body.update(image=0, len=len(data), sha=sha)
        reply = yield from host.call(smp.WRITE, 1, 1, body)
        assert "off" in reply, reply
        offsets.append(reply["off"])
        off = reply["off"]
        if off == len(data):
            return offsets


def settle(board, frames=400):
    for _ in range(frames):
        board.frame()


def test_an_upload_at_full_speed_leaves_the_ticks_on_time_but_for_the_erases(tmp_path, images):
    from emulator import bootloader
    from emulator.board import EmulatedBoard
    from emulator.chips.sst39sf040 import SECTOR_ERASE_S
    board = EmulatedBoard(tmp_path)
    board.uart_baud = 921600
    bootloader.factory_program(board, images["factory"])
    board.boot(bootloader.rom([DEV_PUBLIC]))
    settle(board)
    app, started = board.main_loop.__self__, board.now()
    offsets = drain(upload(SmpHost(board), images["new"]))
    sectors = -(-len(images["new"]) // SECTOR) + 1                 # the image's and the trailer's
    assert offsets[-1] == len(images["new"]) and board.watchdog_resets == 0
    assert app.overruns <= sectors * round(SECTOR_ERASE_S * 1000), app.overruns
    from emulator.updates import APP_SLICE                     # a slice a 1 ms pass, the erases, the wire
    assert board.now() - started < len(images["new"]) / APP_SLICE * 1e-3 + sectors * SECTOR_ERASE_S + 1.0


def test_power_cuts_in_smp_uploads_always_boot_and_resume(tmp_path, images):
    rng = random.Random(30)
    measured = new_board(tmp_path / "measured", images["factory"])
    settle(measured)
    new = images["new"]
    whole = sum(1 for _ in upload(SmpHost(measured), new))     # frames of a whole upload
    folder = tmp_path / "board"
    board = new_board(folder, images["factory"])
    factory = mcuboot.parse(images["factory"]).sha256
    resumed = []
    for trial in range(12):
        settle(board)
        flow = upload(SmpHost(board), new)
        for _ in range(rng.randrange(whole)):
            next(flow)
        del board, flow                                         # power lost mid-upload
        board = new_board(folder)
        settle(board)
        version, sha, _ = running(board)
        assert sha == factory, trial                            # the running image, slot A
        offsets = drain(upload(SmpHost(board), new))
        resumed.append(offsets[0])
        state = drain(SmpHost(board).call(smp.READ, 1, 0, {}))
        slot_b = [i for i in state["images"] if i["slot"] == 1]
        assert slot_b and slot_b[0]["hash"] == mcuboot.parse(new).sha256 and slot_b[0].get("bootable")
        erase = drain(SmpHost(board).call(smp.WRITE, 1, 5, {"slot": 1}))
        assert erase == {}
    # went on from a sector the slot kept (a fresh start answers its first chunk's 700)
    assert sum(1 for r in resumed if 0 < r < len(new) and r % SECTOR == 0) >= 6, resumed


def test_a_board_with_no_image_takes_one_over_smp_in_its_bootloader(tmp_path, images):
    """MCUboot's serial recovery: an empty board stays in its bootloader, which answers
    SMP too — upload, confirm by hash, reset — and then boots the image."""
    board = new_board(tmp_path)                                 # nothing in either slot
    settle(board)
    host = SmpHost(board)
    info = drain(host.call(smp.READ, 0, 7, {"format": "v"}))
    assert info == {"output": "boot"}
    assert drain(host.call(smp.READ, 1, 0, {})) == {"images": [], "splitStatus": 0}
    assert drain(host.call(smp.WRITE, 1, 0, {"confirm": True}))["err"] == {"group": 1, "rc": 8}
    offsets = drain(upload(host, images["new"]))
    assert offsets[-1] == len(images["new"])
    sha = mcuboot.parse(images["new"]).sha256
    (slot,) = drain(host.call(smp.WRITE, 1, 0, {"hash": sha, "confirm": True}))["images"]
    assert slot["slot"] == 0 and slot["bootable"] and slot["confirmed"]
    assert drain(host.call(smp.WRITE, 0, 5, {})) == {}
    settle(board, 600)
    version, running_sha, _ = running(board)
    assert running_sha == sha and version == (0, 9, 0)
