"""The four buttons as key events: debounced, with auto-repeat on a held UP or DOWN.

``sample(level, now_ms)`` takes the raw levels (``hal.Buttons.read``, a bit a key) once
in a while and returns the keys pressed since: a level counts once it has held for
DEBOUNCE_MS, so the contact's chatter (a few ms, docs/board.md) makes no extra press. A
held UP or DOWN repeats after REPEAT_AFTER_MS, every REPEAT_MS; an event is (key,
repeats so far), and ``step(repeats)`` is how far a value moves for it: 1 for the press
and the first ten repeats, then 10, then 100 (the acceleration), so that a value walked
up from anywhere passes every multiple of 10 and then of 100.

Levels injected by ``press`` (the BUTTON command) are OR-ed with the raw ones, so a
press over the link goes through the very same path.
"""
import hal

DEBOUNCE_MS = 20
REPEAT_AFTER_MS = 400
REPEAT_MS = 100
REPEATING = hal.BTN_UP | hal.BTN_DOWN
KEYS = (hal.BTN_UP, hal.BTN_DOWN, hal.BTN_OK, hal.BTN_BACK)


def step(repeats):
    """How far one event of a held key moves a value."""
    return 1 if repeats <= 10 else 10 if repeats <= 30 else 100


class Keys:
    def __init__(self):
        self.stable = 0                 # the debounced levels
        self.candidate = 0
        self.changed_at = 0
        self.held = {}                  # key → (repeats, next repeat at)
        self.injected = 0
        self.injected_until = 0

    def press(self, mask, now_ms, hold_ms):
        """Hold the keys of ``mask`` down from now for ``hold_ms`` (as fingers would)."""
        self.injected, self.injected_until = mask & 0xF, now_ms + hold_ms

    def busy(self, mask):
        """A press of ``mask`` is still on its way: held, or not yet seen released."""
        return bool(self.injected) or bool(self.stable & mask)

    def sample(self, level, now_ms):
        """Key events [(key, repeats)] since the last sample."""
        if self.injected:
            if now_ms < self.injected_until:
                level |= self.injected
            else:
                self.injected = 0
        if level != self.candidate:
            self.candidate, self.changed_at = level, now_ms
            return self._repeats(now_ms)
        if level == self.stable or now_ms - self.changed_at < DEBOUNCE_MS:
            return self._repeats(now_ms)
        down = level & ~self.stable
        self.stable = level
        for key in list(self.held):
            if not level & key:
                del self.held[key]
        events = []
        for key in KEYS:
            if down & key:
                events.append((key, 0))
                if key & REPEATING:
                    self.held[key] = (0, now_ms + REPEAT_AFTER_MS)
        return events + self._repeats(now_ms)

    def _repeats(self, now_ms):
        if not self.held:
            return []
        events = []
        for key, (n, due) in self.held.items():
            if now_ms >= due:
                self.held[key] = (n + 1, due + REPEAT_MS)
                events.append((key, n + 1))
        return events
