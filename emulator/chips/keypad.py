"""The board's four push buttons (UP, DOWN, OK, BACK) with contact bounce.

A real contact chatters for a few milliseconds after it is pressed or released. Each
transition here is followed by ``bounce_s`` of chatter: the level flips between open and
closed in slots of ``chatter_s``, pseudo-randomly but reproducibly for a seed, then
settles. Levels are active high (1 = pressed), as ``hal.Buttons.read`` returns them.
"""
import bisect
import hashlib

BUTTONS = (1, 2, 4, 8)   # hal.board.BTN_UP, BTN_DOWN, BTN_OK, BTN_BACK


class Keypad:
    def __init__(self, bounce_s=0.005, chatter_s=0.0004, seed=0):
        self.bounce_s, self.chatter_s, self.seed = bounce_s, chatter_s, seed
        self._times = {b: [] for b in BUTTONS}
        self._states = {b: [] for b in BUTTONS}
        self._settled_at = 0.0          # from then on nothing changes: the level is …
        self._settled = 0               # … this

    def press(self, mask, at_s, hold_s):
        """Press the buttons of ``mask`` at ``at_s`` for ``hold_s``."""
        for b in BUTTONS:
            if mask & b:
                self._add(b, at_s, 1)
                self._add(b, at_s + hold_s, 0)

    def release(self, mask, at_s):
        """Lift the finger off the buttons of ``mask`` at ``at_s`` (a press planned to
        last longer ends there, with its chatter)."""
        for b in BUTTONS:
            if mask & b:
                k = bisect.bisect_right(self._times[b], at_s)
                del self._times[b][k:], self._states[b][k:]
                self._add(b, at_s, 0)

    def _add(self, b, t, state):
        i = bisect.bisect_right(self._times[b], t)
        self._times[b].insert(i, t)
        self._states[b].insert(i, state)
        self._settled_at = max(self._settled_at, t + self.bounce_s)
        self._settled = sum(key * states[-1] for key, states in self._states.items() if states)

    def _chatter(self, b, k, slot):
        h = hashlib.blake2b(f"{self.seed}:{b}:{k}:{slot}".encode(), digest_size=1).digest()[0]
        return h & 1

    def level(self, now):
        """Raw levels (a bit mask) at time ``now``."""
        if now >= self._settled_at:             # after the last press and its chatter
            return self._settled
        mask = 0
        for b in BUTTONS:
            k = bisect.bisect_right(self._times[b], now) - 1
            if k < 0:
                continue
            since = now - self._times[b][k]
            state = self._states[b][k]
            if since < self.bounce_s:
                state = self._chatter(b, k, int(since / self.chatter_s)) if since > 0 else 1 - state
            mask |= b * state
        return mask
