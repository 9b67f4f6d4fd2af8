"""``mrs deploy``: a signed firmware image onto a board over its serial link, as esptool
writes an ESP32's flash (docs/protocol.md §7, docs/image.md).

    mrs deploy --port URL FW.img [--test | --permanent | --no-reset] [--baud B]
               [--allow-downgrade] [--json] [--timeout S] [--retries N]
    mrs deploy --port URL --status | --erase-slot

The flow: connect; a board in app mode is reset into its bootloader (RESET target 1);
BL_STATUS picks the slot the board does not boot from; the link switches to ``--baud``
(default 921600); BL_BEGIN names the image by its SHA-256, and the board answers where
the stream starts: 0 after erasing the slot, further on when the slot kept part of the
same image from a transfer that was cut (the sectors it verified), the whole size when
it holds the image already (nothing is sent: "Slot B holds this image already") — and
when the other slot, the one it boots, holds this very file, nothing is written at all
(the slot keeps the image a revert would come back to); BL_DATA carries the image
zlib-compressed, 8 requests in flight, with a progress bar; BL_END's SHA-256 of what the board stored
must be the file's ("Hash of data verified"); BL_ACTIVATE; the link comes back to
115200 and RESET boots the new image; the tool waits for the application, checks that
INFO reports the image's version, and confirms it with CONFIRM — unless ``--test``
(the firmware's own health check decides: it confirms itself after 5 s of healthy
ticks, else the next reset reverts to the old image) or ``--permanent`` (activated for
good, no test boot). A refused image (AUTH_FAILED: not signed by a key the board
trusts, or a lower security counter than the confirmed image's without
``--allow-downgrade``; VERIFY_FAILED: corrupt or cut) leaves the old image running.

``--no-reset`` writes and activates the image but leaves the board in its bootloader (the
next reset — ``mrs reset`` — boots it), as esptool's ``--after no_reset``. ``--erase-slot``
erases the slot the board does not boot from. ``--json`` prints a line of JSON a chunk
(``{"event": "progress", "sent": …, "total": …}``) and one at the end, for scripts.

``--status`` shows both slots as ``smpmgr image state-read`` does — version, hash and the
bootable, pending, confirmed, active and permanent flags — asked over SMP on the same
port (docs/protocol.md §8); a firmware without SMP is asked BL_STATUS (in app mode: no
reset, so an image on test stays on test), or taken into its bootloader and back.

From a script: ``deploy_file(port_url, "fw.img")`` (or ``deploy`` on an open link, and
``status``), a ``Deployed`` back, a UserError for a refusal.
"""
import dataclasses
import hashlib
import json
import sys
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from protocol import commands as C
from protocol import smp, smp_image
from protocol.commands import Cmd, Mode, Status
from protocol.device import SUPPORTED_BAUDS
from protocol.transport import LinkError, StatusError
from tools import chunks, port
from tools.deploy import image as images
from tools.deploy import smp_client
from tools.errors import UserError

DEPLOY_BAUD = 921600
BOOT_WAIT_S = 10.0              # a board's reset and boot, at most
MIN_CHUNK = 32                  # the smallest BL_DATA a bad line is tried with
POLL_S = 0.02                   # INFO's patience while the board resets
RESET_SETTLE_S = 0.6            # a RESET whose answer was lost: the app resets within 0.25 s


def register(sub):
    p = sub.add_parser("deploy", help="write a signed firmware image to a board over serial",
                       description="Deploy a signed firmware image (mrs image build) to a board: "
                                   "bootloader, transfer, verify, activate, boot, confirm.")
    p.add_argument("image", nargs="?", metavar="FW.img")
    port.add_port(p, "app mode or its bootloader")
    how = p.add_mutually_exclusive_group()
    how.add_argument("--test", action="store_true",
                     help="boot it on test: the firmware's health check confirms it or the "
                          "next reset reverts it")
    how.add_argument("--permanent", action="store_true", help="activate it for good, no test boot")
    p.add_argument("--baud", type=int, default=DEPLOY_BAUD, metavar="B",
                   help=f"rate for the transfer (default {DEPLOY_BAUD})")
    p.add_argument("--allow-downgrade", action="store_true",
                   help="accept a lower security counter than the confirmed image's")
    how.add_argument("--no-reset", action="store_true",
                     help="write and activate it, leave the board in its bootloader")
    p.add_argument("--json", action="store_true", help="progress and result as JSON lines")
    p.add_argument("--status", action="store_true", help="show both slots, write nothing")
    p.add_argument("--erase-slot", action="store_true",
                   help="erase the slot the board does not boot from")
    port.add_patience(p)
    p.set_defaults(run=run)


def run(args):
    if (args.status or args.erase_slot) == (args.image is not None) or args.status and args.erase_slot:
        raise UserError("give FW.img to deploy, or one of --status and --erase-slot")
    if args.baud not in SUPPORTED_BAUDS:
        raise UserError(f"--baud {args.baud}: valid rates are {', '.join(map(str, SUPPORTED_BAUDS))}")
    data, image = (None, None) if args.image is None else images.read_image(args.image)
    if args.status and smp_status(args):
        return 0
    with port.client(args, args.baud) as client:
        if args.status:
            return status(client)
        if args.erase_slot:
            return erase_slot(client)
        report = json_lines if args.json else None
        done = deploy(client, data, image, args.image, test=args.test, permanent=args.permanent,
                      allow_downgrade=args.allow_downgrade, baud=args.baud, reset=not args.no_reset,
                      progress=sys.stderr.isatty() and not args.json, report=report)
    if args.json:
        json_lines({"event": "done", **dataclasses.asdict(done)})
    else:
        print(said(done, args.image, image))
    return 0


def json_lines(event):
    print(json.dumps(event), flush=True)


def smp_status(args):
    """Both slots as ``smpmgr image state-read`` shows them, asked over SMP; False when the
    board does not answer SMP (a firmware without it)."""
    try:
        found = smp_client.request(args.port, smp.READ, smp_image.GROUP, smp_image.STATE, {},
                                   timeout_s=min(args.timeout or 1.0, 2.0))
    except smp_client.NoAnswer:
        return False
    except LinkError as e:
        raise UserError(str(e)) from None
    print_slots(found.get("images", []))
    return True


FLAGS = ("bootable", "pending", "confirmed", "active", "permanent")


def print_slots(images):
    """Slots as ``smpmgr image state-read`` reports them (its fields, a row a slot)."""
    print(f"{'slot':<5} {'version':<9} {'flags':<40} hash")
    for entry in images:
        flags = " ".join(f for f in FLAGS if entry.get(f))
        print(f"{'AB'[entry['slot']]:<5} {entry['version']:<9} {flags:<40} {entry['hash'].hex()}")
    if not images:
        print("no image in either slot")


def as_smp_state(active, entries, running):
    """BL_STATUS's slots in the SMP state read's terms: ``running`` when ``active`` is the
    slot the application runs (else the one the next reset boots)."""
    out = []
    for i, e in enumerate(entries):
        if e["state"] == C.SLOT_EMPTY or not e["size"]:
            continue
        state = e["state"]
        out.append({"slot": i, "version": f"{e['major']}.{e['minor']}.{e['patch']}", "hash": e["sha256"],
                    "bootable": state in (C.SLOT_VALID, C.SLOT_TEST, C.SLOT_CONFIRMED) or running and i == active,
                    "confirmed": state == C.SLOT_CONFIRMED, "active": running and i == active,
                    "pending": not running and i == active and state == C.SLOT_TEST})
    return out


def erase_slot(client):
    """BL_ERASE of the slot the board does not boot from, in the bootloader, and back."""
    reported = running_slots(client) if C.INFO.unpack(client.call(Cmd.INFO))["mode"] == Mode.APP else None
    if reported is not None and reported[0] != 0xFF and reported[1][reported[0]]["state"] == C.SLOT_TEST:
        raise UserError(f"{client.url}: the running image is on test: the bootloader would revert it; "
                        "let it confirm itself (or mrs deploy again) before erasing the other slot")
    was_app = into_bootloader(client)
    active, _ = slots(client)
    slot = 1 if active == 0xFF else 1 - active
    try:
        client.call(Cmd.BL_ERASE, C.BL_ERASE.pack(slot=slot))
        print(f"slot {'AB'[slot]} erased")
    except StatusError as e:
        raise UserError(f"the board did not erase slot {'AB'[slot]}: {Status(e.status).name}") from None
    finally:
        if was_app:
            boot_application(client)
    return 0


def wait_for(client, mode, what):
    """INFO once the board answers in ``mode`` (None: in any) after a reset: asked every POLL_S (the
    board forgot every seq in its reset, so this session's go on without a new sync)."""
    deadline = time.monotonic() + BOOT_WAIT_S
    link = client.link
    saved = link.timeout_s, link.retries
    link.timeout_s, link.retries = POLL_S, 0
    try:
        while True:
            try:
                info = C.INFO.unpack(client.call(Cmd.INFO))
                if mode is None or info["mode"] == mode:
                    return info
            except LinkError:
                pass
            if time.monotonic() > deadline:
                raise UserError(f"{client.url}: no {what} within {BOOT_WAIT_S:.0f} s of the reset")
            time.sleep(POLL_S)
    finally:
        link.timeout_s, link.retries = saved


def into_bootloader(client):
    """The board in its bootloader (reset into it from the application); True when it
    was in the application."""
    info = C.INFO.unpack(client.call(Cmd.INFO))
    if info["mode"] == Mode.BOOT:
        return False
    if info["mode"] != Mode.APP:
        raise UserError(f"{client.url}: the board is in agent mode: restart it in app mode "
                        "to deploy (mrs emulator --mode app)")
    try:
        reset(client, C.RESET_BOOTLOADER, Mode.BOOT, "bootloader")
    except StatusError as e:
        if e.status == Status.NOT_ALLOWED:
            raise UserError(f"{client.url}: this board has no bootloader to deploy with") from None
        raise
    return True


def reset(client, target, mode, what):
    """RESET ``target``, then INFO until the board answers in ``mode``. The RESET is never
    sent again on a timeout as other requests are: the board answers, then resets, and a
    repeat that reached the new boot would reset that one too — a test image not yet
    confirmed is then reverted (seen on a noisy line). When its answer is lost the board
    is given RESET_SETTLE_S to reset, and the RESET is sent again — up to ``--retries``
    times, as any request — only if it still answers in its old mode: it never got there."""
    link = client.link
    sends = link.retries + 1                        # --retries, as for any request
    for _ in range(sends):
        retries, link.retries = link.retries, 0
        try:
            client.call(Cmd.RESET, C.RESET.pack(target=target))
            return wait_for(client, mode, what)
        except LinkError:
            time.sleep(RESET_SETTLE_S)
        finally:
            link.retries = retries
        info = wait_for(client, None, what)
        if info["mode"] == mode:
            return info
    raise UserError(f"{client.url}: the board did not reset into its {what} ({sends} RESETs sent)")


def slots(client):
    """(active, the slots' BL_SLOT fields): in the bootloader the slot the next reset boots,
    in the application the slot running now."""
    return C.unpack_bl_status(client.call(Cmd.BL_STATUS))


def boot_application(client):
    return reset(client, C.RESET_BOOT, Mode.APP, "application")


def running_slots(client):
    """The slots as the running application reports them, or None when its firmware does
    not (an older one: UNKNOWN_COMMAND)."""
    try:
        return slots(client)
    except StatusError as e:
        if e.status == Status.UNKNOWN_COMMAND:
            return None
        if e.status == Status.NOT_ALLOWED:
            raise UserError(f"{client.url}: this board has no bootloader (no slots)") from None
        raise


def status(client):
    info = C.INFO.unpack(client.call(Cmd.INFO))
    reported = running_slots(client) if info["mode"] == Mode.APP else None
    if reported is None:                # the bootloader's own view (and back)
        was_app = into_bootloader(client)
        active, entries = slots(client)
    else:
        was_app = False
        active, entries = reported
    print_slots(as_smp_state(active, entries, running=reported is not None))
    if active == 0xFF:
        print("no bootable image: the board stays in its bootloader")
    elif was_app:
        info = boot_application(client)
        print(f"back in the application: {info['fw_major']}.{info['fw_minor']}.{info['fw_patch']}")
    return 0


REFUSED = {Status.AUTH_FAILED: "no key the board trusts signed it, or a lower security "
                               "counter than the confirmed image's (--allow-downgrade)",
           Status.VERIFY_FAILED: "the image arrived corrupt or cut short",
           Status.NOT_ALLOWED: "the slot may not be written now",
           Status.OUT_OF_RANGE: "larger than the board's slot"}


def refusal(e, image):
    """Why the board refused the image: the rule its AUTH_FAILED names, else the status's gist."""
    if e.status == Status.AUTH_FAILED and len(e.payload) == C.BL_REFUSED.size:
        why = C.BL_REFUSED.unpack(e.payload)
        if why["reason"] == C.REFUSED_KEY:
            return (f"no key this board trusts signed it (the image names key hash "
                    f"{image.key_hash.hex()[:16]})" if image.key_hash else "the image carries no signature")
        if why["reason"] == C.REFUSED_SIGNATURE:
            return ("its signature does not verify with the key it names, which this board trusts: "
                    "the image changed after signing")
        if why["reason"] == C.REFUSED_DOWNGRADE:
            return (f"a downgrade: its security counter {why['counter']} is below the confirmed image's "
                    f"{why['floor']}; --allow-downgrade if that is what you mean")
    return REFUSED[e.status]


class HeldAlready(Exception):
    """The other slot — the one the board boots — holds this very file already."""

    def __init__(self, slot):
        super().__init__(slot)
        self.slot = slot


@dataclass
class Deployed:
    """An image written, verified, booted and (unless on test or permanent) confirmed."""
    slot: int
    how: str                    # "confirmed", "permanent" or "on test: ..."
    size: int                   # the image's bytes
    start: int                  # where the transfer began: what the slot kept of an earlier one
    sent: int                   # the zlib stream's bytes
    erase_s: float              # BL_BEGIN's erase
    write_s: float              # BL_BEGIN to BL_END's answer
    total_s: float
    baud: int


def deploy_file(port_url: str, path: str | Path, *, test: bool = False, permanent: bool = False,
                allow_downgrade: bool = False, baud: int = DEPLOY_BAUD, progress: bool = False,
                timeout_s: float | None = None, retries: int = port.RETRIES) -> Deployed:
    """Deploy the image file at ``path`` to the board at ``port_url``: the whole flow of
    ``mrs deploy``; a refusal or a failure is one line (UserError), the old image running."""
    data, image = images.read_image(path)
    with port.connected(port_url, timeout_s or port.timeout_for(baud), retries) as client:
        return deploy(client, data, image, str(path), test=test, permanent=permanent,
                      allow_downgrade=allow_downgrade, baud=baud, progress=progress)


def deploy(client, data: bytes, image, name: str, *, test: bool = False, permanent: bool = False,
           allow_downgrade: bool = False, baud: int = DEPLOY_BAUD, reset: bool = True,
           progress: bool = False, report=None) -> Deployed:
    """The flow of the module's docstring on an open link, for the image ``data`` (parsed:
    ``image``; ``name`` for the messages); ``report(event)`` gets the progress as dicts."""
    started = time.monotonic()
    into_bootloader(client)
    try:
        active, _ = slots(client)
        slot = 0 if active == 0xFF else 1 - active
        erased, sent, start, stream = write(client, slot, data, baud=baud, permanent=permanent,
                                            allow_downgrade=allow_downgrade, progress=progress,
                                            report=report)
    except HeldAlready as held:
        if reset:
            boot_application(client)
        how = (f"the board holds this very file in slot {'AB'[held.slot]} already, the one it boots: "
               f"nothing written (slot {'AB'[1 - held.slot]} keeps its image)")
        return Deployed(held.slot, how, len(data), len(data), 0, 0.0, 0.0, time.monotonic() - started, baud)
    except BaseException as e:
        try:
            boot_application(client)        # whatever went wrong, the old image runs again
            still = "; the old image still runs"
        except (LinkError, StatusError, UserError):
            still = "; the board stays in its bootloader (mrs deploy again)"
        if isinstance(e, StatusError) and e.status in REFUSED:
            raise UserError(f"the board refused {name}: {Status(e.status).name} "
                            f"({refusal(e, image)}){still}") from None
        if isinstance(e, (UserError, LinkError)):
            raise UserError(f"{e}{still}") from None
        raise
    if not reset:
        how = "activated; the board stays in its bootloader (mrs reset boots it)"
        return Deployed(slot, how, len(data), start, len(stream), erased, sent,
                        time.monotonic() - started, baud)
    info = boot_application(client)
    running = (info["fw_major"], info["fw_minor"], info["fw_patch"])
    reported = running_slots(client)
    if reported is not None:
        now, entries = reported
        if now != slot or entries[slot]["sha256"] != image.sha256:
            raise UserError(f"the board did not boot the new image (it runs slot {'AB'[now]}, "
                            f"{'.'.join(map(str, running))}: reverted)")
    elif running != image.version[:3]:
        raise UserError(f"the board runs {'.'.join(map(str, running))}, not {image.version_text}: "
                        "it did not boot the new image (reverted)")
    if not (test or permanent):
        client.call(Cmd.CONFIRM)
    how = "permanent" if permanent else ("on test: the firmware confirms itself" if test else "confirmed")
    return Deployed(slot, how, len(data), start, len(stream), erased, sent, time.monotonic() - started, baud)


def said(d: Deployed, name, image):
    """The command's line for a deploy."""
    head = f"{name}: {image.version_text} in slot {'AB'[d.slot]}, {d.how}. "
    if d.start == d.size:
        held = "" if d.how.startswith("the board holds") else "The slot held this image already: nothing sent, verified; "
        return head + f"{held}deploy {d.total_s:.2f} s"
    kept = f"resumed at {d.start} of {d.size} bytes (the slot kept them from a cut transfer): " \
        if d.start else ""
    rate = f"{d.sent / (d.write_s - d.erase_s) / 1024:.1f} KB/s effective" if d.write_s > d.erase_s else "-"
    return (head + kept + f"{d.size - d.start} bytes ({d.sent} compressed, {(d.size - d.start) / d.sent:.2f}:1) "
            f"erased in {d.erase_s:.2f} s, written and verified in {d.write_s:.2f} s "
            f"({rate} at {d.baud} baud); deploy {d.total_s:.2f} s")


def write(client, slot, data, *, baud, permanent, allow_downgrade, progress, report=None):
    """BL_BEGIN (naming the image: the board says where the stream starts), BL_DATA,
    BL_END (its SHA-256 checked) and BL_ACTIVATE at ``baud``; (seconds erasing, seconds
    from BL_BEGIN to BL_END's answer, the image offset the stream began at, the stream)."""
    sha = hashlib.sha256(data).digest()
    flags = bytes((C.BEGIN_ALLOW_DOWNGRADE if allow_downgrade else 0,)) + sha
    with client.faster(baud):
        sent_at = time.monotonic()
        begun = client.call(Cmd.BL_BEGIN, C.BL_BEGIN.pack(slot=slot, size=len(data),
                                                          compression=C.COMPRESSION_ZLIB, flags=flags))
        answer = C.BL_BEGUN.unpack(begun) if begun else {"start": 0, "held": C.HELD_NONE}
        if answer["held"] not in (C.HELD_NONE, slot):
            raise HeldAlready(answer["held"])
        start = answer["start"]
        erased = time.monotonic() - sent_at
        stream = zlib.compress(data[start:], 9) if start < len(data) else b""
        if start and not report:
            print(f"Resuming at {start} of {len(data)} bytes: the slot kept them from a cut transfer."
                  if start < len(data) else f"Slot {'AB'[slot]} holds this image already: nothing to send.")
        transfer(client, stream, progress, report)
        stored = C.BL_ENDED.unpack(client.call(Cmd.BL_END))["sha256"]
        sent = time.monotonic() - sent_at
        if stored != sha:
            raise UserError(f"the board stored an image with SHA-256 {stored.hex()[:16]}, "
                            "not the file's: not activated")
        if not report:
            print("Hash of data verified.")
        mode = C.ACTIVATE_PERMANENT if permanent else C.ACTIVATE_TEST
        client.call(Cmd.BL_ACTIVATE, C.BL_ACTIVATE.pack(slot=slot, mode=mode))
    return erased, sent, start, stream


def transfer(client, stream, progress, report=None):
    """BL_DATA over the whole stream, 8 in flight, request sizes adapting to the line
    (``tools.chunks``; the board takes repeats, and chunks that overtake a lost one)."""
    sent = [0]
    with tqdm(total=len(stream), unit="B", unit_scale=True, unit_divisor=1024, desc="writing",
              disable=not progress, leave=False) as bar:
        def request(offset, n):
            return Cmd.BL_DATA, C.BL_DATA.pack(offset=offset, data=stream[offset:offset + n])

        def answered(offset, n, payload):
            bar.update(n)
            sent[0] += n
            if report is not None:
                report({"event": "progress", "sent": sent[0], "total": len(stream)})
            return n
        chunks.transfer(client, 0, len(stream), request, answered, C.BL_DATA_MAX, MIN_CHUNK)
