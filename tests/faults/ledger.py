"""The fault campaign's ledger (README, "Fault campaign"): each test under ``tests/faults``
writes a line for every fault it injects — its kind, whether the board survived it (came
to or kept a defined state: controlling, fail-safe, or rebooted into the application or
its bootloader, with nothing that was already safe gone), how long that took in board
time, and what was lost: bytes that were safe (on the chip, in a file) and records that
were not yet (in RAM when the fault came). The session's summary adds them up; the plan
says how many of each kind the campaign injects, and the README states it."""
from collections import defaultdict
from dataclasses import dataclass, field

# faults injected per kind, seeded: the same instants and positions every run
PLAN = {
    "sensor stuck": 16, "sensor disconnected": 16, "sensor railed": 16, "sensor noisy": 16,
    "watchdog reset": 12, "tick overrun burst": 12,
    "power cut": 24,
    "bit flip userblock.bin": 12, "bit flip dataflash.bin": 12, "bit flip dataflash.wear": 8,
    "bit flip flash.bin": 8,
    "line drop and corruption": 16, "host vanishes mid-transfer": 4,
}


@dataclass
class Line:
    kind: str
    survived: bool
    seconds: float = 0.0            # board time from the fault to the defined state
    safe_bytes_lost: int = 0
    unsaved_records_lost: int = 0
    outcome: str = ""


@dataclass
class Ledger:
    lines: list = field(default_factory=list)

    def write(self, kind, survived, seconds=0.0, safe_bytes_lost=0, unsaved_records_lost=0, outcome=""):
        assert kind in PLAN, kind
        self.lines.append(Line(kind, survived, seconds, safe_bytes_lost, unsaved_records_lost, outcome))

    def summary(self):
        """The table's lines: per kind injected, survived, worst time, bytes and records
        lost, the outcomes seen; then the totals."""
        by = defaultdict(list)
        for line in self.lines:
            by[line.kind].append(line)
        out = [f"{'fault':<28}{'injected':>9}{'survived':>9}{'worst ms':>10}{'safe B lost':>12}"
               f"{'records lost':>13}  outcomes"]
        for kind in PLAN:
            lines = by.get(kind, [])
            if not lines:
                continue
            outcomes = defaultdict(int)
            for line in lines:
                outcomes[line.outcome] += 1
            out.append(f"{kind:<28}{len(lines):>9}{sum(x.survived for x in lines):>9}"
                       f"{1e3 * max(x.seconds for x in lines):>10.1f}"
                       f"{sum(x.safe_bytes_lost for x in lines):>12}"
                       f"{sum(x.unsaved_records_lost for x in lines):>13}  "
                       + ", ".join(f"{n} {o}" for o, n in sorted(outcomes.items())))
        n = len(self.lines)
        out.append(f"total: {n} faults injected, {sum(x.survived for x in self.lines)} survived, "
                   f"{sum(x.safe_bytes_lost for x in self.lines)} bytes that were safe lost, "
                   f"{sum(x.unsaved_records_lost for x in self.lines)} unsaved records lost")
        return out


LEDGER = Ledger()
