"""SMP with mcumgr's own client: ``smpclient`` (what smpmgr is built on) and ``smpmgr``
as a user types it, on a pseudo-terminal against ``mrs emulator --mode app``: the OS
group, state read, uploads at several line lengths, test boot then confirm, revert on a
reset without confirm, erase; and the refusals of a stranger's key, a flipped bit, a
lower security counter, an image bigger than a slot, offsets that skip or overlap, a
line with a bad CRC and a truncated one — the running image unchanged and the project's
protocol still answering on the same port. (The other image-group errors are checked
without a board, tests/protocol/test_smp_server.py.)"""
import asyncio
import hashlib
import subprocess
import sys

import pytest

from protocol import mcuboot
from protocol import smp as board_smp
from protocol.commands import Cmd, Mode
from tests.emulators import ROOT, Emulator
from tests.test_bootloader import images  # noqa: F401 — the signed images fixture
from tools.port import connected

pytest.importorskip("smpclient", reason="the [smp] extra is not installed")
from smp import error as smperr  # noqa: E402
from smpclient import SMPClient  # noqa: E402
from smpclient.generics import error, success  # noqa: E402
from smpclient.requests.image_management import ImageErase, ImageStatesRead, ImageStatesWrite, \
    ImageUploadWrite  # noqa: E402
from smpclient.requests.os_management import EchoWrite, MCUMgrParametersRead, \
    OSApplicationInfoRead, ResetWrite  # noqa: E402
from smpclient.transport.serial import SMPSerialTransport  # noqa: E402
from smpclient.transport.serial.encoded import BufferParams  # noqa: E402

pytestmark = pytest.mark.timeout(600)


BAUD = 921600                   # the board's UART starts there (mrs emulator --baud), as smpclient's


def run(url, steps, line_length=None):
    """``steps(client)`` (a coroutine function) on a connected smpclient."""
    async def session():
        transport = SMPSerialTransport(baudrate=BAUD) if line_length is None else SMPSerialTransport(
            baudrate=BAUD, fragmentation_strategy=BufferParams(line_length=line_length, line_buffers=8))
        client = SMPClient(transport, url, timeout_s=10)
        await client.connect()
        try:
            return await steps(client)
        finally:
            await client.disconnect()
    return asyncio.run(session())


async def states(client):
    r = await client.request(ImageStatesRead())
    assert success(r), r
    return {i.slot: i for i in r.images}


async def upload(client, data):
    offsets = [off async for off in client.upload(data)]
    return offsets


async def reset_and_wait(client):
    r = await client.request(ResetWrite())
    assert success(r), r
    await asyncio.sleep(1.5)           # the reset, the bootloader's checks, the firmware's start


def hash_of(data):
    return mcuboot.parse(data).sha256


@pytest.fixture
def board(tmp_path):
    emulator = Emulator(tmp_path, "--baud", str(BAUD))
    yield emulator
    emulator.stop()


def test_os_group_state_read_and_unknown_groups(board, images):
    async def steps(client):
        echo = await client.request(EchoWrite(d="over SMP"))
        params = await client.request(MCUMgrParametersRead())
        info = await client.request(OSApplicationInfoRead(format="a"))
        slots = await states(client)
        return echo, params, info, slots
    echo, params, info, slots = run(board.url, steps)
    assert echo.r == "over SMP"
    assert (params.buf_size, params.buf_count) == (1024, 2)
    assert "MTB MRS" in info.output and "app" in info.output
    assert set(slots) == {0}
    a = slots[0]
    assert a.hash == hash_of(images["factory"]) and a.active and a.confirmed and a.bootable
    assert a.version == mcuboot.parse(images["factory"]).version_text
    # an unknown group: "not supported", and the board answers on
    raw = board_smp.packet(board_smp.READ, 77, 3, {}, seq=9)

    async def unknown(client):
        client._transport._conn.write(b"".join(board_smp.lines(raw)))
        return await client._transport.receive()
    reply = board_smp.parse(run(board.url, unknown))
    assert reply.body == {"rc": smperr.MGMT_ERR.ENOTSUP} and reply.header.group == 77
    with connected(board.url, 1.0, 3) as c:     # the project's protocol, same port
        assert c.call(Cmd.PING, b"still") == b"still"


@pytest.mark.parametrize("line_length", [128, 48])
def test_upload_test_boot_revert_then_confirm_and_erase(board, images, line_length):
    new = images["new"]

    async def steps(client):
        offsets = await upload(client, new)
        before = await states(client)
        r = await client.request(ImageStatesWrite(hash=hash_of(new), confirm=False))
        assert success(r), r
        pending = await states(client)
        await reset_and_wait(client)
        on_test = await states(client)
        await reset_and_wait(client)                # not confirmed: reverted
        reverted = await states(client)
        again = await upload(client, new)           # the slot holds it: nothing sent
        r = await client.request(ImageStatesWrite(hash=hash_of(new), confirm=False))
        assert success(r), r
        await reset_and_wait(client)
        r = await client.request(ImageStatesWrite(confirm=True))
        assert success(r), r
        await reset_and_wait(client)
        confirmed = await states(client)
        r = await client.request(ImageErase(slot=0))
        assert success(r), r
        erased = await states(client)
        return offsets, before, pending, on_test, reverted, again, confirmed, erased
    offsets, before, pending, on_test, reverted, again, confirmed, erased = run(board.url, steps, line_length)
    assert offsets[-1] == len(new) and len(offsets) > 10
    assert before[1].hash == hash_of(new) and before[1].bootable and not before[1].pending
    assert before[0].active
    assert pending[1].pending and not pending[1].permanent
    assert on_test[1].active and not on_test[1].confirmed and on_test[1].version == "0.9.0"
    assert reverted[0].active and reverted[0].hash == hash_of(images["factory"])
    assert again == [len(new)]
    assert confirmed[1].active and confirmed[1].confirmed
    assert set(erased) == {1}


def test_smpmgr_upgrade_confirm_as_a_user_types_it(board, images, tmp_path):
    path = tmp_path / "fw.img"
    path.write_bytes(images["new"])
    smpmgr = [sys.executable, "-m", "smpmgr", "--port", board.url, "--baudrate", str(BAUD), "--timeout", "10"]
    p = subprocess.run([*smpmgr, "upgrade", str(path), "--confirm"], cwd=ROOT, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0 and "Upgrade complete" in p.stdout, p.stdout + p.stderr

    async def steps(client):
        await asyncio.sleep(1.5)
        return await states(client)
    slots = run(board.url, steps)
    assert slots[1].active and slots[1].confirmed and slots[1].hash == hash_of(images["new"])
    p = subprocess.run([*smpmgr, "image", "state-read"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "0.9.0" in p.stdout, p.stdout + p.stderr
    # a test upgrade: --slot 1 marks it for test, the reset boots it, unconfirmed until the
    # firmware's health check (5 s) confirms it
    path.write_bytes(images["next"])
    p = subprocess.run([*smpmgr, "upgrade", str(path), "--slot", "1"], cwd=ROOT, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0 and "Upgrade complete" in p.stdout, p.stdout + p.stderr
    slots = run(board.url, steps)
    assert slots[0].active and not slots[0].confirmed and slots[0].hash == hash_of(images["next"])
    assert slots[1].confirmed and slots[1].pending                 # what a revert comes back to


def refused_upload(client, data, **first):
    async def go():
        try:
            return [off async for off in client.upload(data, **first)], None
        except Exception as e:  # noqa: BLE001 — smpclient's SMPUploadError carries the response
            return None, e
    return go()


def test_refusals_leave_the_running_image_and_the_project_protocol(board, images):
    factory = hash_of(images["factory"])
    flipped = bytearray(images["new"])
    flipped[len(flipped) // 2] ^= 0x10

    async def steps(client):
        out = {}
        for name, data in (("foreign", images["foreign"]), ("flipped", bytes(flipped)),
                           ("unsigned", images["unsigned"])):
            _, e = await refused_upload(client, data)
            out[name] = e.args[0] if e else None
        # too big for a slot: its first chunk says so
        r = await client.request(ImageUploadWrite(off=0, data=images["new"][:512], image=0, len=1 << 20,
                                                  sha=hashlib.sha256(b"x").digest()))
        out["big"] = r
        # offsets that skip or overlap: not written, answered with where the board stands
        first = await client.request(ImageUploadWrite(off=0, data=images["next"][:400], image=0,
                                                      len=len(images["next"]),
                                                      sha=hashlib.sha256(images["next"]).digest()))
        skip = await client.request(ImageUploadWrite(off=first.off + 100, data=images["next"][500:900]))
        overlap = await client.request(ImageUploadWrite(off=first.off - 50, data=images["next"][350:750]))
        out["offsets"] = first.off, skip.off, overlap.off
        # a line with a bad CRC and a truncated base64 line: dropped, no answer; then one that is whole
        good = board_smp.lines(board_smp.packet(board_smp.WRITE, 0, 0, {"d": "after"}, seq=200))[0]
        bad_crc = good[:-4] + (b"B" if good[-4:-3] != b"B" else b"C") + good[-3:]
        client._transport._conn.write(bad_crc + good[:len(good) // 2] + b"\n")
        out["answered"] = await client.request(EchoWrite(d="after the noise"))
        out["slots"] = await states(client)
        return out
    out = run(board.url, steps)
    for name in ("foreign", "unsigned", "flipped"):     # IMG_MGMT_ERR.INVALID_TLV
        assert (out[name].err.group, out[name].err.rc) == (1, 5), (name, out[name])
    assert error(out["big"]) and out["big"].err.rc == 30
    first, skip, overlap = out["offsets"]
    assert first == 400 and skip == 400 and overlap == 400
    assert out["answered"].r == "after the noise"
    assert out["slots"][0].active and out["slots"][0].hash == factory
    with connected(board.url, 1.0, 3) as c:
        assert c.call(Cmd.PING, b"here") == b"here"
        assert mode_of(c) == Mode.APP


def mode_of(client):
    from protocol import commands as C
    return C.INFO.unpack(client.call(Cmd.INFO))["mode"]


def test_a_downgrade_is_refused_once_a_higher_counter_is_confirmed(board, images):
    async def steps(client):
        await upload(client, images["new"])                 # security counter 2
        r = await client.request(ImageStatesWrite(hash=hash_of(images["new"]), confirm=True))
        assert success(r), r
        await reset_and_wait(client)
        _, e = await refused_upload(client, images["old"])  # security counter 1
        return e.args[0], await states(client)
    refusal, slots = run(board.url, steps)
    assert refusal.err.group == 1 and refusal.err.rc == 27      # CURRENT_VERSION_IS_NEWER
    assert slots[1].active and slots[1].hash == hash_of(images["new"])
