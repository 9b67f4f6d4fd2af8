"""The emulated bootloader, driven in process over the board's UART model (simulated
time): a deploy boots the new image from its slot (its own modules: another version and
another default strategy), a test image that is not confirmed — or hangs — is reverted,
every refusal leaves the old image running, and 1000 power cuts and resets at random
instants of deploys never leave a board that does not boot a signed image."""
import functools
import hashlib
import inspect
import itertools
import linecache
import random
import zlib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from imgtool import keys as imgtool_keys

from emulator import bootloader, slots
from emulator.board import EmulatedBoard
from emulator.board_files import BoardFileError
from emulator.chips import sst39sf040
from firmware.params import STRATEGIES
from protocol import commands as C
from protocol import mcuboot
from protocol.commands import Cmd, Mode, Status
from protocol.link import LinkTimeout
from tests.firmware.test_log_service import Host
from tests.firmware.test_logger import drain
from tests.tools.test_image import dev_key, variant
from tools.deploy import image

DEV_PUBLIC = mcuboot.load_public_key(image.public_path(image.DEV_KEY).read_bytes())


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sources")
    groundhook = variant(tmp, [("firmware/params.py", 'STRATEGIES.index("skyhook")',
                                'STRATEGIES.index("groundhook")')], "groundhook")
    hung = variant(tmp, [("firmware/app.py", "self.board.watchdog.kick()", "pass")], "hung")
    broken = variant(tmp, [("firmware/app.py", "from firmware.health import Health\n",
                            "from firmware.health import Health\nfrom firmware import not_in_the_image\n")],
                     "broken")
    crashing = variant(tmp, [("firmware/app.py", "        self.board = board\n",
                              "        raise RuntimeError('a bug at boot')\n")], "crashing")
    other = imgtool_keys.Ed25519.generate()
    return {
        "factory": image.build(dev_key()),
        "new": image.build(dev_key(), "0.9.0", security_counter=2, root=groundhook),
        "hung": image.build(dev_key(), "0.9.1", security_counter=2, root=hung),
        "next": image.build(dev_key(), "0.9.5", security_counter=2),
        "broken": image.build(dev_key(), "0.9.6", security_counter=2, root=broken),
        "crashing": image.build(dev_key(), "0.9.7", security_counter=2, root=crashing),
        "old": image.build(dev_key(), "0.6.0", security_counter=1),
        "unsigned": image.build(None, "0.9.2"),
        "foreign": image.build(other, "0.9.3"),
    }


def new_board(folder, factory=None):
    board = EmulatedBoard(folder)
    if factory is not None:
        bootloader.factory_program(board, factory)
    board.boot(bootloader.rom([DEV_PUBLIC]))
    return board


def exchange(host, requests):
    """A generator: one board frame a step; returns the (status, payload) answers."""
    reqs = [host.link.request(cmd, payload) for cmd, payload in requests]
    while not all(r.done for r in reqs):
        host.step()
        yield
    return [(r.response.status, r.response.payload) for r in reqs]


def ask(host, cmd, payload=b""):
    return (yield from exchange(host, [(cmd, payload)]))[0]


def transfer(slot, data, compressed=True, flags=b""):
    """BL_BEGIN, BL_DATA over the whole stream (zlib when ``compressed``) and BL_END, as
    (cmd, payload) requests."""
    stream = zlib.compress(data, 9) if compressed else data
    begin = C.BL_BEGIN.pack(slot=slot, size=len(data), flags=flags,
                            compression=C.COMPRESSION_ZLIB if compressed else C.COMPRESSION_NONE)
    return [(Cmd.BL_BEGIN, begin)] + [
        (Cmd.BL_DATA, C.BL_DATA.pack(offset=o, data=stream[o:o + C.BL_DATA_MAX]))
        for o in range(0, len(stream), C.BL_DATA_MAX)] + [(Cmd.BL_END, b"")]


def until_mode(host, mode=None):
    """INFO until the board answers in ``mode`` (None: any; requests lost in a reset are
    given up and asked again)."""
    while True:
        try:
            status, payload = yield from ask(host, Cmd.INFO)
        except LinkTimeout:
            host.link.abandon()
            continue
        if status == Status.OK and mode in (None, C.INFO.unpack(payload)["mode"]):
            return C.INFO.unpack(payload)
        for _ in range(20):
            host.step()
            yield


def deploy(host, data, mode=C.ACTIVATE_TEST, confirm=True, flags=b""):
    """The whole flow, as ``mrs deploy`` runs it; returns the first refusal's status or
    the INFO of the application that boots at its end."""
    info = yield from until_mode(host, Mode.APP)
    assert (yield from ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_BOOTLOADER)))[0] == Status.OK
    yield from until_mode(host, Mode.BOOT)
    _, payload = yield from ask(host, Cmd.BL_STATUS)
    active = C.BL_STATUS.unpack(payload)["active"]
    slot = 0 if active == 0xFF else 1 - active
    assert (yield from ask(host, Cmd.SET_BAUD, C.SET_BAUD.pack(baud=921600)))[0] == Status.OK
    answers = yield from exchange(host, transfer(slot, data, flags=flags))
    refused = [s for s, _ in answers if s != Status.OK]
    if refused:
        yield from ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_BOOT))
        yield from until_mode(host, Mode.APP)
        return refused[0]
    status, _ = yield from ask(host, Cmd.BL_ACTIVATE, C.BL_ACTIVATE.pack(slot=slot, mode=mode))
    if status != Status.OK:
        return status
    yield from ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_BOOT))
    info = yield from until_mode(host, Mode.APP)
    if confirm:
        assert (yield from ask(host, Cmd.CONFIRM))[0] == Status.OK
    return info


def running(board):
    """(version, SHA-256) of the image the board runs, which the bootloader checked."""
    app = board.main_loop.__self__
    slot = board.image._slot
    img = mcuboot.parse(slot.image_bytes())
    assert mcuboot.signed_by(img, [DEV_PUBLIC]) is not None
    return img.version[:3], img.sha256, app


def status_of(host):
    drain(until_mode(host, Mode.APP))
    drain(ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_BOOTLOADER)))
    drain(until_mode(host, Mode.BOOT))
    _, payload = drain(ask(host, Cmd.BL_STATUS))
    reply = C.BL_STATUS.unpack(payload)
    raw = reply["slots"]
    states = [C.BL_SLOT.unpack(raw[i:i + C.BL_SLOT.size])["state"] for i in (0, C.BL_SLOT.size)]
    drain(ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_BOOT)))
    drain(until_mode(host, Mode.APP))
    return reply["active"], states


def test_a_deployed_image_runs_its_own_code_and_a_test_boot_reverts(tmp_path, images):
    board = new_board(tmp_path, images["factory"])
    host = Host(board)
    version, _, app = running(board)
    assert app.strategy_name == "skyhook" and type(app).__module__ == "firmware.app"
    info = drain(deploy(host, images["new"]))
    assert (info["fw_major"], info["fw_minor"], info["fw_patch"]) == (0, 9, 0)
    version, sha, app = running(board)
    assert version == (0, 9, 0) and sha == mcuboot.parse(images["new"]).sha256
    assert app.strategy_name == "groundhook" and app.params["strategy"] == STRATEGIES.index("groundhook")
    assert drain(ask(host, Cmd.TELEMETRY, C.TELEMETRY.pack(rate_hz=100)))[0] == Status.OK
    for _ in range(1000):                               # a second of the ride, as telemetry shows it
        host.step()
    events = [C.TELEMETRY_EVENT.unpack(e.payload) for e in host.link.events if e.cmd == Cmd.TELEMETRY]
    assert len(events) > 90 and {e["strategy"] for e in events} == {STRATEGIES.index("groundhook")}
    assert app.ticks > 900 and app.code == board.dac_chip.code
    assert status_of(host) == (1, [C.SLOT_CONFIRMED, C.SLOT_CONFIRMED])
    # on test, not confirmed: the next reset brings the confirmed one back
    info = drain(deploy(host, images["next"], confirm=False))
    assert running(board)[0] == (0, 9, 5) and board.image.testing()
    board.reset()
    assert drain(until_mode(Host(board), Mode.APP))["fw_minor"] == 9
    assert running(board)[0] == (0, 9, 0)
    assert status_of(Host(board)) == (1, [C.SLOT_BAD, C.SLOT_CONFIRMED])


def test_a_test_image_confirms_itself_after_its_health_check(tmp_path, images):
    board = new_board(tmp_path, images["factory"])
    drain(deploy(Host(board), images["new"], confirm=False))
    assert board.image.testing() and not board.main_loop.__self__.health.confirmed
    board.run(4.0)
    assert board.image.testing()
    board.run(1.5)
    assert not board.image.testing()
    board.reset()
    board.run(0.1)
    assert running(board)[0] == (0, 9, 0)


def test_a_hung_test_image_is_reverted_by_the_watchdog(tmp_path, images):
    board = new_board(tmp_path, images["factory"])
    host = Host(board)
    drain(deploy(host, images["hung"], confirm=False))
    assert running(board)[0] == (0, 9, 1)
    resets = board.watchdog_resets
    board.run(3.0)
    assert board.watchdog_resets == resets + 1
    assert running(board)[0] == (0, 7, 0) and not board.image.testing()
    board.run(3.0)
    assert board.watchdog_resets == resets + 1             # the old one kicks its watchdog
    assert status_of(Host(board))[1] == [C.SLOT_CONFIRMED, C.SLOT_BAD]


@pytest.mark.parametrize("name, flip, expected", [
    ("unsigned", None, Status.AUTH_FAILED),
    ("foreign", None, Status.AUTH_FAILED),
    ("old", None, Status.AUTH_FAILED),                  # security counter 1 < 2
    ("new", 3, Status.VERIFY_FAILED),                   # the header's magic
    ("new", 2000, Status.VERIFY_FAILED),                # the payload: the hash
    ("new", -40, Status.AUTH_FAILED),                   # the signature
    ("new", "cut", Status.VERIFY_FAILED),
])
def test_refusals_leave_the_old_image_running(tmp_path, images, name, flip, expected):
    board = new_board(tmp_path, images["factory"])
    host = Host(board)
    assert drain(deploy(host, images["new"], mode=C.ACTIVATE_PERMANENT, confirm=False))["fw_minor"] == 9
    data = bytearray(images[name])
    if flip == "cut":
        data = data[:len(data) // 2] + bytes(len(data) - len(data) // 2)
    elif flip is not None:
        data[flip] ^= 0x01
    assert drain(deploy(host, bytes(data))) == expected
    assert running(board)[0] == (0, 9, 0)
    board.reset()
    drain(until_mode(Host(board), Mode.APP))
    assert running(board)[0] == (0, 9, 0)


def test_a_downgrade_is_refused_unless_allowed(tmp_path, images):
    board = new_board(tmp_path, images["factory"])
    host = Host(board)
    drain(deploy(host, images["new"]))
    assert drain(deploy(host, images["old"])) == Status.AUTH_FAILED
    info = drain(deploy(host, images["old"], flags=bytes((C.BEGIN_ALLOW_DOWNGRADE,))))
    assert (info["fw_minor"], running(board)[0]) == (6, (0, 6, 0))


def test_the_only_good_image_is_never_written(tmp_path, images):
    board = new_board(tmp_path, images["factory"])
    host = Host(board)
    drain(until_mode(host, Mode.APP))
    drain(ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_BOOTLOADER)))
    drain(until_mode(host, Mode.BOOT))
    begin = C.BL_BEGIN.pack(slot=0, size=1000, compression=0, flags=b"")
    assert drain(ask(host, Cmd.BL_BEGIN, begin))[0] == Status.NOT_ALLOWED
    for bad in (C.BL_BEGIN.pack(slot=2, size=1000, compression=0, flags=b""),
                C.BL_BEGIN.pack(slot=1, size=1000, compression=7, flags=b"")):
        assert drain(ask(host, Cmd.BL_BEGIN, bad))[0] == Status.BAD_ARGUMENT
    too_big = C.BL_BEGIN.pack(slot=1, size=slots.IMAGE_MAX + 1, compression=0, flags=b"")
    assert drain(ask(host, Cmd.BL_BEGIN, too_big))[0] == Status.OUT_OF_RANGE
    assert drain(ask(host, Cmd.BL_DATA, C.BL_DATA.pack(offset=0, data=b"x")))[0] == Status.NOT_ALLOWED
    assert drain(ask(host, Cmd.BL_ACTIVATE, C.BL_ACTIVATE.pack(slot=1, mode=0)))[0] == Status.VERIFY_FAILED
    assert drain(ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_AGENT)))[0] == Status.NOT_ALLOWED


def test_a_board_without_a_bootable_image_stays_in_its_bootloader(tmp_path, images):
    board = new_board(tmp_path)                         # an empty flash
    host = Host(board)
    host.link.timeout_s = 2.0                           # 8 KB in flight at 115200 baud
    assert drain(until_mode(host, Mode.BOOT))["name"].rstrip(b"\0") == bootloader.NAME.encode()
    info = drain(deploy_from_bootloader(host, images["new"]))
    assert info["fw_minor"] == 9


def deploy_from_bootloader(host, data):
    _, payload = yield from ask(host, Cmd.BL_STATUS)
    assert C.BL_STATUS.unpack(payload)["active"] == 0xFF
    answers = yield from exchange(host, transfer(0, data, compressed=False) + [
        (Cmd.BL_ACTIVATE, C.BL_ACTIVATE.pack(slot=0, mode=1)),
        (Cmd.RESET, C.RESET.pack(target=C.RESET_BOOT))])
    assert all(s == Status.OK for s, _ in answers)
    assert C.BL_ENDED.unpack(answers[-3][1])["sha256"] == hashlib.sha256(data).digest()
    return (yield from until_mode(host, Mode.APP))


def test_never_brick_1000_cuts_at_random_instants_of_deploys(tmp_path, images):
    """Deploys of two images one after the other (half of them confirmed by the host,
    half left on test), each cut — power lost, or the reset button — after a random number of frames
    drawn over the whole flow: into the bootloader, erase, transfer, verify, activate,
    first boot, confirm. After every cut the board boots a signed image and answers
    INFO (a board left in its bootloader on purpose boots it on RESET)."""
    rng = random.Random(14)
    folder = tmp_path / "board"
    board = new_board(folder, images["factory"])
    flow_frames = sum(1 for _ in deploy(Host(board), images["new"]))
    assert 1000 < flow_frames < 6000
    signed = {mcuboot.parse(images[n]).sha256 for n in ("factory", "new", "next")}
    seen, outcomes = set(), {"power": 0, "reset": 0, "completed": 0}
    for trial in range(1000):
        data = images["next"] if trial % 2 else images["new"]
        flow = deploy(Host(board), data, confirm=trial % 4 < 2)
        for _ in range(rng.randrange(flow_frames + 200)):
            try:
                next(flow)
            except StopIteration:
                outcomes["completed"] += 1
                break
        if rng.random() < 0.5:
            outcomes["power"] += 1
            del board                                   # RAM, the UART, the retained flag: gone
            board = new_board(folder)
        else:
            outcomes["reset"] += 1
            board.reset()
        host = Host(board)
        info = drain(until_mode(host))
        if info["mode"] == Mode.BOOT:
            drain(ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_BOOT)))
            info = drain(until_mode(host, Mode.APP))
        version, sha, _ = running(board)
        assert sha in signed, trial
        assert (info["fw_major"], info["fw_minor"], info["fw_patch"]) == version
        seen.add(version)
    assert {(0, 9, 0), (0, 9, 5)} <= seen and min(outcomes.values()) > 50, outcomes


def test_the_flash_keeps_its_rules(tmp_path):
    chip = sst39sf040.SST39SF040(tmp_path / "flash.bin")
    assert chip.read(0, 4) == b"\xff" * 4
    assert chip.program(0x1000, b"\x0f\xf0") == pytest.approx(2 * sst39sf040.BYTE_PROGRAM_S)
    chip.program(0x1000, b"\xf3\x3f")                  # bits only cleared
    assert chip.read(0x1000, 2) == b"\x03\x30"
    assert chip.erase_sector(0x1FFF) == sst39sf040.SECTOR_ERASE_S
    assert chip.read(0x1000, 4096) == b"\xff" * 4096 and chip.erases[1] == 1
    chip.program(0x7FFFF, b"\x00")
    again = sst39sf040.SST39SF040(tmp_path / "flash.bin")  # without close: what a power cut leaves
    assert again.read(0x7FFFF, 1) == b"\x00"
    with pytest.raises(ValueError):
        chip.program(0x7FFFF, b"\x00\x00")
    (tmp_path / "short.bin").write_bytes(b"\xff" * 100)
    with pytest.raises(BoardFileError, match="short.bin"):
        sst39sf040.SST39SF040(tmp_path / "short.bin")
    assert (tmp_path / "short.bin").stat().st_size == 100     # refused, not wiped


def test_the_uart_starts_at_the_boards_rate_after_every_reset_and_the_firmware_knows_it(tmp_path, images):
    """mrs emulator --baud B in app mode: the port and the firmware agree on B from the
    first byte, a SET_BAUD falls back to B (not 115200), and a reset — after a deploy at
    921600 — starts at B again."""
    board = EmulatedBoard(tmp_path)
    board.uart_baud = 57600
    bootloader.factory_program(board, images["factory"])
    board.boot(bootloader.rom([DEV_PUBLIC]))
    host = Host(board)
    app = board.main_loop.__self__
    assert board.uart.baud == app.link.baud == app.link.responder.home_baud == 57600
    assert drain(ask(host, Cmd.SET_BAUD, C.SET_BAUD.pack(baud=921600)))[0] == Status.OK
    for _ in range(10):
        host.step()
    assert board.uart.baud == 921600
    board.run(2.1)                                      # no valid frame for 2 s: back home
    assert board.uart.baud == app.link.baud == 57600
    drain(ask(host, Cmd.SET_BAUD, C.SET_BAUD.pack(baud=921600)))
    for _ in range(10):
        host.step()
    board.reset()
    assert board.uart.baud == board.main_loop.__self__.link.baud == 57600


@functools.cache
def served_board(folder):
    board = EmulatedBoard(folder)
    return board, bootloader.Bootloader(board, [DEV_PUBLIC]), itertools.count()


def handled(bl, result):
    """A handler's answer, its generator run with the bootloader's passes between slices."""
    while not isinstance(result, tuple):
        try:
            next(result)
        except StopIteration as done:
            return done.value
        bl.main_loop()
    return result


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_any_cut_order_and_repeats_of_the_stream_store_the_image(tmp_path_factory, images, data):
    """BL_DATA as a lossy line delivers it: cut anywhere, chunks overtaking one another
    within the window, repeats — the slot ends up holding the image, byte for byte."""
    board, bl, examples = served_board(tmp_path_factory.getbasetemp() / "reassembly")
    bl.serve()
    slot = next(examples) % 2           # the other slot each time: the last one holds a good image
    image_bytes = images["new"]
    stream = zlib.compress(image_bytes, 9)
    cuts = sorted(data.draw(st.sets(st.integers(1, len(stream) - 1), min_size=20, max_size=120)))
    chunks = [(a, stream[a:b]) for a, b in zip([0] + cuts, cuts + [len(stream)])
              if b - a <= C.BL_DATA_MAX]
    if sum(len(c) for _, c in chunks) != len(stream):
        chunks = [(o, stream[o:o + C.BL_DATA_MAX]) for o in range(0, len(stream), C.BL_DATA_MAX)]
    sent = []
    for offset, chunk in chunks:
        pieces = [(offset, chunk)]
        if len(chunk) > 2 and data.draw(st.booleans()):    # lost, and sent again cut elsewhere:
            k1 = data.draw(st.integers(1, len(chunk) - 2))  # two pieces that overlap
            k2 = data.draw(st.integers(k1 + 1, len(chunk) - 1))
            pieces = [(offset, chunk[:k2]), (offset + k1, chunk[k1:])]
            if data.draw(st.booleans()):
                pieces.reverse()
        for piece in pieces:
            sent.insert(data.draw(st.integers(max(0, len(sent) - 6), len(sent))), piece)
            if data.draw(st.booleans()) and data.draw(st.booleans()):
                sent.append(piece)                      # a repeat
    begin = C.BL_BEGIN.pack(slot=slot, size=len(image_bytes), compression=C.COMPRESSION_ZLIB, flags=b"")
    assert handled(bl, bl._begin(begin)) == (Status.OK, b"")
    busy = 0
    while sent:                                         # BUSY (too many ahead): sent again later
        offset, chunk = sent.pop(0)
        status = handled(bl, bl._data(C.BL_DATA.pack(offset=offset, data=chunk)))[0]
        assert status in (Status.OK, Status.BUSY)
        if status == Status.BUSY:
            busy += 1
            sent.append((offset, chunk))
        assert busy < 10 * len(chunks)
    status, payload = handled(bl, bl._end(b""))
    assert status == Status.OK
    assert C.BL_ENDED.unpack(payload)["sha256"] == hashlib.sha256(image_bytes).digest()
    assert bl.slots[slot].stored(len(image_bytes)) == image_bytes


def test_the_image_runs_its_own_modules_and_the_hosts_stay_as_they_were(tmp_path, images):
    import sys

    import firmware.app
    mine = {n: m for n, m in sys.modules.items() if n.split(".")[0] in ("firmware", "hal", "protocol")}
    board = new_board(tmp_path, images["factory"])
    drain(deploy(Host(board), images["new"]))
    app = board.main_loop.__self__
    assert type(app) is not firmware.app.App and "<image " in type(app).__init__.__code__.co_filename
    after = {n: m for n, m in sys.modules.items() if n.split(".")[0] in ("firmware", "hal", "protocol")}
    assert after.keys() == mine.keys() and all(after[n] is mine[n] for n in mine)
    # its loader serves its sources: the tick's width declarations compile away (fixed.widths
    # reads them), and a traceback shows the image's own lines
    step = type(app.pipeline).step
    assert "<image " in step.__code__.co_filename and "i32" not in step.__code__.co_names
    assert "i32(" in inspect.getsource(step)
    assert linecache.getline(step.__code__.co_filename, step.__code__.co_firstlineno) == \
        "    def step(self, codes):\n"                  # what a traceback prints


@pytest.mark.parametrize("name", ["broken", "crashing"])
def test_an_image_that_cannot_start_is_reverted_and_the_old_one_runs(tmp_path, images, name):
    """Signed and whole, but its firmware imports a module it does not carry (never the
    host's file instead), or raises while it sets up: the watchdog (started by the
    bootloader) resets it, the old image comes back, the slot is marked bad."""
    board = new_board(tmp_path, images["factory"])
    host = Host(board)
    host.link.timeout_s = 2.0                           # 8 KB in flight at 115200 baud
    drain(ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_BOOTLOADER)))
    drain(until_mode(host, Mode.BOOT))
    answers = drain(exchange(host, transfer(1, images[name]) + [
        (Cmd.BL_ACTIVATE, C.BL_ACTIVATE.pack(slot=1, mode=C.ACTIVATE_TEST)),
        (Cmd.RESET, C.RESET.pack(target=C.RESET_BOOT))]))
    assert all(s == Status.OK for s, _ in answers)
    board.run(3.0)
    assert running(board)[0] == (0, 7, 0)
    assert status_of(Host(board))[1] == [C.SLOT_CONFIRMED, C.SLOT_BAD]


def test_activate_refuses_what_end_refused_and_begin_forgets_a_downgrade_allowed_before(tmp_path, images):
    board = new_board(tmp_path, images["factory"])
    host = Host(board)
    drain(deploy(host, images["new"]))                 # confirmed, security counter 2
    host.link.timeout_s = 2.0                           # 8 KB in flight at 115200 baud
    drain(ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_BOOTLOADER)))
    drain(until_mode(host, Mode.BOOT))
    old, allow = images["old"], bytes((C.BEGIN_ALLOW_DOWNGRADE,))

    def send(flags):
        return drain(exchange(host, transfer(0, old, compressed=False, flags=flags)))[-1][0]
    assert send(allow) == Status.OK
    assert send(b"") == Status.AUTH_FAILED              # the allowance was for the last transfer
    activate = C.BL_ACTIVATE.pack(slot=0, mode=C.ACTIVATE_PERMANENT)
    assert drain(ask(host, Cmd.BL_ACTIVATE, activate))[0] == Status.AUTH_FAILED
    assert drain(ask(host, Cmd.BL_STATUS))[0] == Status.OK


def test_the_only_bootable_image_is_never_written_when_the_other_is_bad(tmp_path, images):
    board = new_board(tmp_path, images["factory"])
    host = Host(board)
    drain(deploy(host, images["next"], confirm=False))  # slot B on test ...
    board.reset()                                       # ... not confirmed: reverted, marked bad
    drain(until_mode(Host(board), Mode.APP))
    host = Host(board)
    drain(ask(host, Cmd.RESET, C.RESET.pack(target=C.RESET_BOOTLOADER)))
    drain(until_mode(host, Mode.BOOT))
    _, payload = drain(ask(host, Cmd.BL_STATUS))
    active, entries = C.unpack_bl_status(payload)
    assert active == 0 and [e["state"] for e in entries] == [C.SLOT_CONFIRMED, C.SLOT_BAD]
    begin = C.BL_BEGIN.pack(slot=0, size=1000, compression=0, flags=b"")
    assert drain(ask(host, Cmd.BL_BEGIN, begin))[0] == Status.NOT_ALLOWED
