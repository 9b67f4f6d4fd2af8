"""``mrs logs download``: a ride's bytes into ``DIR/ride-NNNN.bin``, verified, resumable.

Over the link (ArduPilot's log download, minus what its users complain of — no resume,
retry storms, silent corruption):

- LOG_CHECK first, so the board works out the ride's CRC-32 in the background while
  the bytes come; then LOG_READ with up to 8 requests in flight, each answer appended
  to ``ride-NNNN.bin.part`` as it arrives (in order), so an interrupted download keeps
  what it had and the next run asks only for the rest;
- the request size adapts to the line (``tools.chunks``: 32 to 1020 bytes);
- at the end LOG_CHECK gives (length, CRC-32) of the ride; a ride still being recorded
  has grown meanwhile and the rest is fetched up to that length; the file's CRC-32 must
  equal the board's ("CRC-32 verified"), else the ride is fetched once more from the
  start, then given up with a one-line error;
- the part file becomes ``ride-NNNN.bin`` only when verified; a ride downloaded before
  (a ride still recording then has grown since) goes on from the file already there.
"""
import binascii
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from protocol import commands as C
from protocol.commands import Cmd
from tools import chunks
from tools.errors import UserError

MIN_CHUNK, MAX_CHUNK = 32, C.LOG_READ_MAX
CHECK_POLL_S = 0.05
CHECK_WAIT_S = 120              # a full chip's CRC takes the board under 40 s


@dataclass
class Fetched:
    path: Path
    length: int
    fetched: int                # bytes asked for in this run (the rest came from the part file)
    resumed_at: int
    crc32: int
    seconds: float = 0.0        # from the first request to the verified file
    resent: int = 0             # requests the line made the link send again


def path_for(out, ride):
    return Path(out) / f"ride-{ride:04d}.bin"


def from_dump(rides, entry, out):
    """A ride of a chip dump into its file (the bytes are all here: no transfer)."""
    data = rides.data(entry.ride)
    path = path_for(out, entry.ride)
    path.write_bytes(data)
    return Fetched(path, len(data), len(data), 0, binascii.crc32(data))


def from_board(rides, entry, out, progress=True):
    """A ride over the link into its file, resuming a part file; verified by LOG_CHECK."""
    path = path_for(out, entry.ride)
    part = path.with_name(path.name + ".part")
    if path.exists() and not part.exists():
        shutil.copyfile(path, part)     # downloaded before (it may have grown since): go on from
        # a copy, so that the verified file stays until a newer one is verified too
    started, resent = time.monotonic(), rides.client.link.resent_frames
    for attempt in range(2):
        known = rides.check(entry.ride)             # starts the board's background check
        have = part.stat().st_size if part.exists() else 0
        length = max(entry.length, known[0] if known else 0)
        if have > length:
            part.unlink()
            have = 0
        resumed_at = have
        fetched = 0
        with open(part, "ab") as fh, tqdm(total=length, initial=have, unit="B", unit_scale=True,
                                          unit_divisor=1024, desc=f"ride {entry.ride}",
                                          disable=not progress, leave=False) as bar:
            while True:
                fetched += _fetch(rides.client, entry.ride, have, length, fh, bar)
                have = length
                asked = time.monotonic()
                while known is None or known[0] < length:
                    known = rides.check(entry.ride)
                    if known is None:
                        if time.monotonic() - asked > CHECK_WAIT_S:
                            raise UserError(f"ride {entry.ride}: the board has not worked out its "
                                            f"CRC-32 in {CHECK_WAIT_S} s (a ride being recorded over "
                                            "its own start?); the bytes are kept in " + part.name)
                        time.sleep(CHECK_POLL_S)
                if known[0] == have:
                    break
                if known[0] < have:
                    raise UserError(f"ride {entry.ride} shrank while it was read (the ring "
                                    "overwrote its start): download it again")
                length = known[0]                   # a ride being recorded grew
                bar.total = length
        crc = binascii.crc32(part.read_bytes()[:known[0]])
        if crc == known[1]:
            part.replace(path)
            return Fetched(path, known[0], fetched, resumed_at, crc, time.monotonic() - started,
                           rides.client.link.resent_frames - resent)
        part.unlink()
    raise UserError(f"ride {entry.ride}: CRC-32 {crc:08x} of the bytes received is not the "
                    f"board's {known[1]:08x}, twice")


def _fetch(client, ride, start, end, fh, bar):
    """LOG_READ [start, end) into ``fh``; the bytes fetched."""
    def sink(data):
        fh.write(data)
        bar.update(len(data))
    read(client, ride, start, end, sink)
    fh.flush()
    return end - start


def read(client, ride, start, end, sink):
    """LOG_READ [start, end) of a ride, each answer's bytes handed to ``sink`` in order
    (request sizes adapting to the line, tools.chunks)."""
    def request(offset, n):
        return Cmd.LOG_READ, C.LOG_READ.pack(ride=ride, offset=offset, length=n)

    def answered(offset, n, payload):
        reply = C.LOG_DATA.unpack(payload)
        if reply["offset"] != offset or not reply["data"]:
            raise UserError(f"ride {ride}: the board answered offset {reply['offset']} "
                            f"with {len(reply['data'])} bytes, expected {offset}")
        sink(reply["data"])
        return len(reply["data"])
    chunks.transfer(client, start, end, request, answered, MAX_CHUNK, MIN_CHUNK)
