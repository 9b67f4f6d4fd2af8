"""``mrs reset``: reset a board over the link, as esptool's ``--after`` and ArduPilot's
reboot do, and wait until it answers again:

    mrs reset --port URL [--bootloader]

A board in its application reboots into it (RESET target 0), or with ``--bootloader``
stays in its bootloader after the reset (target 1); a board in its bootloader boots its
active image (one asked to stay in its bootloader stays: it is there). Either way the
command returns once the board answers INFO in the mode it should — from the
application into the application, once its link's counters started again from zero (a
new boot) — and says what runs. A board in agent mode runs no firmware of its own to
reset (its firmware is on the host: stop ``mrs run``), one line and exit 2, as a
board that does not come back.
"""
import time

from protocol import commands as C
from protocol.commands import Cmd, Mode, Status
from protocol.transport import LinkError, StatusError
from tools import port
from tools.deploy import deploy
from tools.errors import UserError


def register(sub):
    p = sub.add_parser("reset", help="reset a board and wait until it answers again",
                       description="Reset a board over the link (into its application, or "
                                   "with --bootloader into its bootloader) and wait until it "
                                   "answers again.")
    port.add_port(p, "app mode or its bootloader")
    p.add_argument("--bootloader", action="store_true", help="stay in the bootloader after the reset")
    port.add_patience(p, **port.SHORT)
    p.set_defaults(run=run)


def reset(url: str, bootloader: bool = False, timeout_s: float = port.SHORT["timeout_s"],
          retries: int = port.SHORT["retries"]) -> dict:
    """Reset the board at ``url`` (into its application, or its bootloader); INFO's
    fields once it answers in the mode asked."""
    with port.connected(url, timeout_s, retries) as client:
        mode = C.INFO.unpack(client.call(Cmd.INFO))["mode"]
        if mode == Mode.AGENT:
            raise UserError(f"{url}: the board is in agent mode: its firmware runs on the host "
                            "(stop mrs run); nothing to reset here")
        if bootloader:
            target, want, what = C.RESET_BOOTLOADER, Mode.BOOT, "bootloader"
        else:
            target, want, what = C.RESET_BOOT, Mode.APP, "application"
        counted = frames(client)
        try:
            info = deploy.reset(client, target, want, what)
        except StatusError as e:
            if e.status == Status.NOT_ALLOWED:
                raise UserError(f"{url}: this board has no bootloader to stay in") from None
            raise
        if mode == want == Mode.APP:    # the old boot answers in that mode too: wait for the new
            rebooted(client, counted, what)
            info = deploy.wait_for(client, want, what)
        return info


def frames(client):
    """The frames the board's link has received since it booted."""
    return C.LINK_STATS.unpack(client.call(Cmd.LINK_STATS))["rx_frames"]


def rebooted(client, counted, what):
    """Until the board's link counts fewer frames than it had: a new boot counts from 0
    (the old one answers on for a moment after its RESET's answer)."""
    deadline = time.monotonic() + deploy.BOOT_WAIT_S
    link = client.link
    saved = link.timeout_s, link.retries
    link.timeout_s, link.retries = deploy.POLL_S, 0
    try:
        while True:
            try:
                now = frames(client)
                if now < counted:
                    return
                counted = now
            except LinkError:
                pass                    # resetting: silent for a moment
            if time.monotonic() > deadline:
                raise UserError(f"{client.url}: the board did not reset into its {what} "
                                f"within {deploy.BOOT_WAIT_S:.0f} s")
            time.sleep(deploy.POLL_S)
    finally:
        link.timeout_s, link.retries = saved


def run(args):
    info = reset(args.port, args.bootloader, *port.of(args))
    where = "its bootloader" if info["mode"] == Mode.BOOT else "its application"
    print(f"{args.port}: reset; the board runs {where}, "
          f"{info['fw_major']}.{info['fw_minor']}.{info['fw_patch']}")
    return 0
