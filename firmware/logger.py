"""The ride recorder: every ride onto the AT45DB642D's page ring (``firmware.ride_ring``),
kept through power cuts. What reads it back is the LOG_* service (``firmware.log_service``);
the page format is ``protocol.ridelog``, docs/logs.md the reference.

Sans-IO like ``firmware.link``: the tick hands it records (``sample``, RAM only: it never
touches the chip), the main loop runs ``poll`` once per pass, and every DataFlash
transaction is a slice small enough to leave the tick on time (the chip's bus is a
serial port at 7.37 MHz: 1 KB is more than a 1 kHz tick). A pass's SPI, with the ADC's
scan, a LOG_READ slice and the LCD's, stays under 0.6 ms of a 1 kHz tick. Nothing ever
waits for the chip: each step reads the status register's ready bit and comes back on a
later pass.

- **Wear.** Every page is programmed with the built-in erase (0x83/0x86), once per pass
  of the ring, so each page of a sector is rewritten within 256 of the sector's
  operations: far inside the sibling-rewrite limit (10 000), and wear is even (100 000
  cycles of the whole chip).
- **Double buffering.** A page is encoded in RAM while the one before it is copied into
  one of the chip's SRAM buffers in slices and programmed from there; the next copy goes
  into the other buffer, which the chip accepts while it programs (datasheet: only the
  status register and the other buffer answer when busy).
- **Erasing** rides writes an erase note, a page of its own in the ring (one program,
  power-fail safe; the space is reused when the ring comes round). Any ride but the one
  being recorded can be erased while recording ("all" keeps it).
- **Losses.** A power cut loses the records not yet programmed: the page being filled
  (at most one page of records, with the up to 15 waiting to be encoded: the encoder
  takes 16 at a time, so that its code stays in the CPU's cache) and, when it falls
  while the page before is being written (copied into the chip's buffer and programmed,
  about 30 ms), that page too. A record that finds the RAM queue full (the chip busy
  for longer than the queue lasts) is counted in ``dropped``; the ride goes on in a new
  page.
- **Setup.** A ride's first page is a setup page: the whole parameter table at its start,
  the running image's hash and slot. A change made while recording (the menu, PARAM_SET,
  anything that moves ``Params.version``) is noted at the tick of the pass that saw it and
  written in a setup page of changes before the ride's next record page, or after
  SETUP_HOLD_S when no record page is due (a power cut loses at most that much of them).
"""
from collections import deque

from firmware import version
from firmware.params import TABLE
from firmware.ride_ring import NOTE, READY, Ride, Ring
from protocol import ridelog
from protocol.ridelog import PAGE_SIZE, Encoder, Head, Info, Setup

WRITE_CHUNK = 112               # bytes per pass into the chip's buffer
POLL_EVERY = 4                  # passes between looks at the ready bit while a page programs
QUEUE_MAX = 64                  # records waiting for the encoder
ENCODE_BATCH = 16               # encoded together: the code stays in the CPU's caches
IMAGES_MAX = 2                  # encoded pages waiting for the chip
NEVER = 1 << 62                 # next_tick when not recording
SETUP_HOLD_S = 1                # the longest a change waits for its setup page


class Logger:
    def __init__(self, dataflash, params, period_ns, offsets, revision=1, image=None):
        self.df = dataflash
        self.image = image              # hal.Image: the running image's hash for the setup page
        self.ring = Ring(dataflash)
        self.revision = revision        # in every page's header: what the channels carry
        self.params = params
        self.tick_hz = params["tick_hz"]
        self.period_ns = period_ns
        self.offsets = tuple(offsets)
        self.recording = None           # the Ride being recorded
        self.next_tick = NEVER          # the firmware tick of the next record
        self.dropped = 0
        self.want = bool(params["log_auto"]) and params["log_hz"] > 0
        self._queue = deque()
        self._enc = None
        self._k = ridelog.K_START
        self._images = deque()
        self._xfer = None               # [page, image, ride, last, buffer, offset] being copied
        self._programming = None        # (page, ride, last) while the chip programs it
        self._poll_in = 0               # passes until the ready bit is looked at again
        self._buffer = 0
        self._values = None             # the parameters as the ride's setup pages have them
        self._seen = 0                  # Params.version when they were taken
        self._changes = []              # (tick, id, value) not yet in a setup page

    # --- the tick's side: RAM only -------------------------------------------------------
    def sample(self, ticks, record):
        """A record of tick ``ticks`` (the 8 codes, mA, DAC code, strategy, faults)."""
        t = ticks - self._start
        if len(self._queue) >= QUEUE_MAX:
            self.dropped += 1
        else:
            self._queue.append((t, record))
        self.next_tick = ticks + self._decimation

    # --- the main loop's side ----------------------------------------------------------------
    def poll(self, ticks):
        """One pass: the boot scan, then encode what the tick queued and one slice of the
        chip's work. log_auto's ride starts in the pass the directory is built, before
        any LOG_LIST sees it."""
        if not self.ring.ready and not self.ring.poll():
            return
        if self.ring.failed is not None:
            return
        if self.want and self.recording is None:
            self.want = False
            self.start(ticks)
        if self.recording is not None:
            self._note_changes(ticks)
        if len(self._queue) >= ENCODE_BATCH:
            self._encode()
        if self._xfer is not None or self._images or self._programming is not None:
            self._write()

    def set_offsets(self, offsets):
        """New calibration: the next page carries it."""
        self.offsets = tuple(offsets)

    def start(self, ticks):
        """Start a ride at firmware tick ``ticks`` at the ``log_hz`` of now; the ride (the
        current one if already recording), None when ``log_hz`` is 0."""
        log_hz = self.params["log_hz"]
        if self.recording is None and log_hz > 0:
            number = self.ring.next_number()
            dec = self._decimation = max(1, (2 * self.tick_hz + log_hz) // (2 * log_hz))
            first = ticks + 1                   # the first record is the next tick's
            self.recording = self.ring.rides[number] = Ride(number, first, self.tick_hz // dec)
            self._start = first
            self._index = 0
            self._last_t = None
            self.next_tick = first
            self._seen = self.params.version
            self._values = dict(self.params.values)
            self._changes = []
            self._setup_page(ridelog.SETUP_START, [(0, p.id, self._values[p.name]) for p in TABLE])
        return self.recording

    def stop(self):
        """Stop the ride: what is queued goes into its last page (flagged so); the ride."""
        ride = self.recording
        if ride is None:
            return None
        self._encode(everything=True)
        # a change made since the last pass: at the ride's last record (the last page flushes it)
        self._note_changes(self._start + (self._last_t or 0))
        if self._enc is None:                    # an empty last page says the ride ended
            self._enc = Encoder(self.offsets, self._k, self.revision)
            self._first_t = 0 if self._last_t is None else self._last_t + self._decimation
        self._finish(last=True)
        ride.ending = True
        self.recording = None
        self.next_tick = NEVER
        return ride

    def erase(self, number):
        """Erase a ride (ridelog.ALL: every ride but the one being recorded) with one
        erase note; False when there is no such ride (the one being recorded cannot be:
        stop it first)."""
        keep = self.recording.number if self.recording is not None else 0
        rides = self.ring.rides
        if number == ridelog.ALL:
            gone = [n for n in rides if n != keep]
        elif number in rides and number != keep:
            gone = [number]
        else:
            return False
        if not gone:
            return True
        self.ring.forget(gone)
        self._queue_page(ridelog.note(self.ring.seq, number, self.ring.last_number, keep, self._info(0)),
                         NOTE, False)
        return True

    # --- encoding ------------------------------------------------------------------------
    def _encode(self, everything=False):
        queue = self._queue
        if self.recording is None:
            queue.clear()
            return
        while queue and (everything or len(self._images) < IMAGES_MAX):
            t, rec = queue.popleft()
            enc = self._enc
            if enc is not None and (t != self._last_t + self._decimation or not enc.add(rec)):
                self._finish(last=False)
                enc = None
            if enc is None:
                enc = self._enc = Encoder(self.offsets, self._k, self.revision)
                enc.start(rec)
                self._first_t = t
            self._last_t = t

    # --- setup pages ---------------------------------------------------------------------------
    def _note_changes(self, ticks):
        params = self.params
        if params.version != self._seen:
            self._seen = params.version
            t = max(0, ticks - self._start)
            for p in TABLE:
                value = params.values[p.name]
                if value != self._values[p.name]:
                    self._values[p.name] = value
                    self._changes.append((t, p.id, value))
        changes = self._changes
        if changes and (len(changes) >= ridelog.SETUP_MAX
                        or ticks - self._start - changes[0][0] >= SETUP_HOLD_S * self.tick_hz):
            self._flush_changes()

    def _flush_changes(self):
        while self._changes:
            self._setup_page(ridelog.SETUP_CHANGE, self._changes[:ridelog.SETUP_MAX])
            del self._changes[:ridelog.SETUP_MAX]

    def _setup_page(self, form, entries):
        running = self.image.running() if self.image is not None else None
        if running is None:
            setup = Setup(form, entries=entries)
        else:
            slot, slots = running
            setup = Setup(form, slots[slot][5], slot, entries)
        ride = self.recording
        self._queue_page(ridelog.setup_page(self.ring.seq, ride.number, self._index, self._info(0), setup),
                         ride, False)
        self._index += 1

    def _finish(self, last):
        self._flush_changes()
        enc, ride = self._enc, self.recording
        head = Head(ridelog.KIND_RIDE, ridelog.LAST if last else 0, ride.number, self.ring.seq,
                    self._index, self._first_t, enc.records)
        info = self._info(enc.bits, enc.k0)
        self._queue_page(ridelog.page(head, info, enc.payload), ride, last)
        self._k = enc.k if enc.records else self._k
        self._index += 1
        self._enc = None

    def _info(self, bits, k=ridelog.K_START):
        start = self.recording.start_tick if self.recording is not None else 0
        dec = self._decimation if self.recording is not None else 0
        return Info(start & 0xFFFFFFFF, self.period_ns, self.tick_hz, dec, bits,
                    (version.MAJOR, version.MINOR, version.PATCH), self.offsets, k, self.revision)

    def _queue_page(self, image, ride, last):
        self._images.append((self.ring.take(), image, ride, last))

    # --- the ring writer ---------------------------------------------------------------------
    def _write(self):
        df = self.df
        if self._programming is not None:
            self._poll_in -= 1
            if self._poll_in > 0 or not df.status() & READY:
                self._poll_in = self._poll_in or POLL_EVERY
            else:
                self.ring.landed(*self._programming)
                self._programming = None
        if self._xfer is None and self._images:
            self._xfer = [*self._images.popleft(), self._buffer, 0]
        x = self._xfer
        if x is None:
            return
        page, image, ride, last, buffer, offset = x
        if offset < PAGE_SIZE:
            df.write_buffer(buffer, offset, image[offset:offset + WRITE_CHUNK])
            x[5] = offset + WRITE_CHUNK
        elif self._programming is None:
            self.ring.overwrite(page, self.recording)
            df.program(buffer, page, erase=True)
            self._programming = (page, ride, last)
            self._poll_in = POLL_EVERY
            self._buffer ^= 1
            self._xfer = None
