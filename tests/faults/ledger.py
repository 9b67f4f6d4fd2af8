"""The fault campaign's ledger (docs/faults.md): each test under ``tests/faults``
writes a line for every fault it injects — its kind, whether the board survived it (came
to or kept a defined state: controlling, fail-safe, or rebooted into the application or
its bootloader, with nothing that was already safe gone), how long that took in board
time, and what was lost: bytes that were safe (on the chip, in a file) and records that
were not yet (in RAM when the fault came). The session's summary adds them up; the plan
says how many of each kind the campaign injects, and docs/faults.md states it."""
from collections import defaultdict
from dataclasses import dataclass, field

# faults injected per kind, seeded: the same instants and positions every run
PLAN = {
    "sensor stuck": 16, "sensor disconnected": 16, "sensor railed": 16, "sensor noisy": 16,
    "watchdog reset": 12, "tick overrun burst": 12,
    "power cut": 24,
    "bit flip userblock.bin": 12, "bit flip dataflash.bin": 12, "bit flip dataflash.wear": 8,
    "bit flip flash.bin": 8,
    "line drop and corruption": 16, "host vanishes mid-transfer": 2,
}


@dataclass
class Line:
    kind: str
    survived: bool
    seconds: float = 0.0            # board time from the fault to the defined state (0: none measured)
    safe_bytes_lost: int = 0
    unsaved_records_lost: int = 0
    outcome: str = ""


@dataclass
class Ledger:
    lines: list = field(default_factory=list)

    def write(self, kind, survived, seconds=0.0, safe_bytes_lost=0, unsaved_records_lost=0, outcome=""):
        assert kind in PLAN, kind
        self.lines.append(Line(kind, survived, seconds, safe_bytes_lost, unsaved_records_lost, outcome))

    def rows(self):
        """Per kind that ran: (kind, injected, survived, worst ms or None, safe bytes
        lost, unsaved records lost, {outcome: count})."""
        by = defaultdict(list)
        for line in self.lines:
            by[line.kind].append(line)
        out = []
        for kind in PLAN:
            lines = by.get(kind, [])
            if not lines:
                continue
            outcomes = defaultdict(int)
            for line in lines:
                outcomes[line.outcome] += 1
            worst = max(x.seconds for x in lines)
            out.append((kind, len(lines), sum(x.survived for x in lines), 1e3 * worst if worst else None,
                        sum(x.safe_bytes_lost for x in lines), sum(x.unsaved_records_lost for x in lines),
                        dict(outcomes)))
        return out

    def total(self):
        lines = self.lines
        return (f"total: {len(lines)} faults injected, {sum(x.survived for x in lines)} survived, "
                f"{sum(x.safe_bytes_lost for x in lines)} bytes that were safe lost, "
                f"{sum(x.unsaved_records_lost for x in lines)} unsaved records lost")

    def summary(self):
        """The table's lines, then the totals."""
        out = [f"{'fault':<28}{'injected':>9}{'survived':>9}{'worst ms':>10}{'safe B lost':>12}"
               f"{'records lost':>13}  outcomes"]
        for kind, n, survived, worst, safe, records, outcomes in self.rows():
            out.append(f"{kind:<28}{n:>9}{survived:>9}{'-' if worst is None else f'{worst:.1f}':>10}"
                       f"{safe:>12}{records:>13}  " + ", ".join(f"{c} {o}" for o, c in sorted(outcomes.items())))
        out.append(self.total())
        return out


LEDGER = Ledger()
