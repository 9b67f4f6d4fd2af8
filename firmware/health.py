"""The running image's health check, CONFIRM and BL_STATUS (docs/protocol.md §5, §7).

A test image (``hal.Image.testing``) boots once: unless it is confirmed before the next
reset, the bootloader reverts to the image before it. CONFIRM marks it good at the
host's word; on its own the firmware does so after CONFIRM_AFTER_MS of ticks on time
with healthy sensors — a firmware that hangs, stops ticking or loses its sensors never
gets there and the watchdog's reset brings the old image back. A fault or a late tick
starts the count again. Sans-IO: ``poll`` is given the firmware's state once a pass.

BL_STATUS is answered in the application too (the project's choice, docs/protocol.md):
``active`` is the slot running now, so a host can tell which image runs without a
reset — a reset would revert an image on test.
"""
from protocol import commands as C
from protocol.commands import Cmd, Status

CONFIRM_AFTER_MS = 5000


class Health:
    def __init__(self, image):
        self.image = image
        self.confirmed = not image.testing()
        self._since_ms = 0
        self._overruns = 0

    def poll(self, now_ms, faults, overruns):
        """One pass: ``faults`` of this tick, ``overruns`` counted since boot."""
        if self.confirmed:
            return
        if faults or overruns != self._overruns:
            self._since_ms = now_ms
            self._overruns = overruns
        elif now_ms - self._since_ms >= CONFIRM_AFTER_MS:
            self.confirm()

    def confirm(self):
        if not self.confirmed:
            self.image.confirm()
            self.confirmed = True

    def handlers(self):
        def confirm(payload):
            C.EMPTY.unpack(payload)
            self.confirm()
            return Status.OK, b""

        def status(payload):
            C.EMPTY.unpack(payload)
            running = self.image.running()
            if running is None:
                return Status.NOT_ALLOWED, b""      # no bootloader, no slots
            return Status.OK, C.pack_bl_status(*running)
        return {Cmd.CONFIRM: confirm, Cmd.BL_STATUS: status}
