"""The I/O shell of the host's link: a pyserial port (any pyserial URL: a device, a pty,
``socket://127.0.0.1:PORT``, ``loop://``, ``rfc2217://…``) driving a ``Link``.

``Client.call`` is one request and its response; ``Client.pipeline`` keeps up to the
window's requests in flight over an iterable of them and yields responses in order.
A non-OK status raises ``StatusError``; an unopenable or busy port, and a board that
does not answer after its retries, raise ``LinkError`` with the reason in one line.

A board answers a request whose (seq, cmd) it remembers from memory, and a new host
process cannot know which seqs the last one used: so ``Client`` starts its seqs at a
random point and ``sync`` (run when it opens) pushes whatever the board remembers out
with a round of PINGs, each with a fresh nonce, before the first real request — else a
second ``mrs logs list`` could be answered with the first one's list.
"""
import os
import random
import time
from contextlib import contextmanager

import serial

from protocol import commands as C
from protocol.commands import DEFAULT_BAUD, WINDOW, Cmd, Status, command_name
from protocol.device import MEMORY, SUPPORTED_BAUDS
from protocol.link import Link, LinkTimeout

POLL_S = 0.002      # longest wait for a byte before the link's timeouts are checked again
SYNC_TIMEOUT_S, SYNC_TRIES = 0.25, 5
SEARCH_TIMEOUT_S, SEARCH_TRIES = 0.1, 2     # per rate, when the board is not at the home one


class LinkError(Exception):
    pass


class StatusError(Exception):
    def __init__(self, cmd, status, payload=b""):
        try:
            name = Status(status).name
        except ValueError:
            name = f"status {status}"
        super().__init__(f"{command_name(cmd)} answered {name}")
        self.cmd, self.status = cmd, status
        self.payload = payload                  # an error's payload, where a command states one


def open_port(url, baud=DEFAULT_BAUD, timeout_s=POLL_S):
    """A pyserial port for ``url`` whose reads wait at most ``timeout_s``; a local device
    is locked for us (a second user gets 'busy')."""
    is_device = "://" not in url
    try:
        port = serial.serial_for_url(url, baudrate=baud, timeout=timeout_s, do_not_open=True)
        if is_device:
            port.exclusive = True
        port.open()
    except (serial.SerialException, OSError, ValueError) as e:
        reason = str(e)
        if "exclusively lock" in reason or "Resource temporarily unavailable" in reason:
            reason = "the port is busy (another program has it open)"
        elif "No such file" in reason or "could not open port" in reason:
            reason = "no such port"
        elif "Connection refused" in reason:
            reason = "connection refused (is the emulator running?)"
        raise LinkError(f"cannot open {url}: {reason}") from None
    return port


class Client:
    def __init__(self, url, baud=DEFAULT_BAUD, timeout_s=0.25, retries=5, window=WINDOW,
                 port=None):
        self.url = url
        # a read waits no longer than a request's timeout: on a line that loses many
        # frames each loss costs its timeout, not the poll's 2 ms
        self.port = port or open_port(url, baud, min(POLL_S, timeout_s))
        self.link = Link(window=window, timeout_s=timeout_s, retries=retries,
                         first_seq=random.randrange(256))
        try:
            self.sync()
        except BaseException:
            self.port.close()
            raise

    def sync(self, rounds=4):
        """Rounds of MEMORY PINGs with fresh nonces until one comes back all fresh: the
        board then remembers only those. The first PING alone comes first, with at most
        SYNC_TRIES sends of SYNC_TIMEOUT_S: no board at all is said within seconds, whatever
        patience the caller gave the link for long transfers. A board that does not answer
        may have been left at another rate by a host that vanished in a fast transfer: the
        other rates are tried (as esptool tries its way into a chip), and one that answers
        is set back to ours."""
        self._find()
        for _ in range(rounds):
            nonces = [os.urandom(8) for _ in range(MEMORY)]
            try:
                if list(self.pipeline((Cmd.PING, n) for n in nonces)) == nonces:
                    return
            except LinkError:               # a board that just changed its rate, seen
                self._find()                # stalling a round now and then: find it again
        raise LinkError(f"{self.url}: the board keeps answering from an earlier session's memory")

    def _find(self):
        """A PING answered at our rate, else at another one, the board then set back to
        ours; the LinkError of our rate when it is at none."""
        try:
            self._ping(SYNC_TIMEOUT_S, SYNC_TRIES)
        except LinkError:
            if not self._search():
                raise

    def _ping(self, timeout_s, retries):
        link = self.link
        patience = link.timeout_s, link.retries
        link.timeout_s, link.retries = min(link.timeout_s, timeout_s), min(link.retries, retries)
        try:
            self.call(Cmd.PING, os.urandom(8))
        finally:
            link.timeout_s, link.retries = patience

    def _search(self):
        """PING at each other rate, fastest first; the board found is SET_BAUD back to
        ours. False when it is at none of them."""
        ours = self.port.baudrate
        for baud in sorted(set(SUPPORTED_BAUDS) - {ours}, reverse=True):
            self.link.abandon()
            self.port.baudrate = baud
            try:
                self._ping(SEARCH_TIMEOUT_S, SEARCH_TRIES)
                self.call(Cmd.SET_BAUD, C.SET_BAUD.pack(baud=ours))
            except (LinkError, StatusError):
                continue
            finally:
                self.port.baudrate = ours
            return True
        self.link.abandon()
        return False

    def close(self):
        self.port.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @contextmanager
    def faster(self, baud):
        """The link at ``baud`` inside the block, and back to 115200 after (a board that
        cannot switch stays where it was; a switch whose answer the line lost is followed
        to the new rate; when the way back fails on the line, the board is looked for at
        115200, then at the other rates, and set back)."""
        switched = False
        if baud != DEFAULT_BAUD:
            try:
                self.call(Cmd.SET_BAUD, C.SET_BAUD.pack(baud=baud))
                self.port.baudrate = baud
                switched = True
            except StatusError:
                pass
            except LinkError:
                switched = self._followed(baud)
        try:
            yield
        finally:
            if switched:
                self.link.abandon()
                try:
                    self.call(Cmd.SET_BAUD, C.SET_BAUD.pack(baud=DEFAULT_BAUD))
                    back = True
                except (LinkError, StatusError):
                    back = False
                self.port.baudrate = DEFAULT_BAUD
                if not back:                # lost on the way, or its answer was: find the board
                    try:
                        self._find()
                    except LinkError:
                        pass                # the next call says so, in one line

    def _followed(self, baud):
        """After a SET_BAUD to ``baud`` that was not answered: when its answer was what the
        line lost, the board went to ``baud`` and stays there until BAUD_FALLBACK_MS pass
        without a frame at it, deaf to the retries at ours — a host with less patience than
        that gave up on a board that had switched. Look for it at ``baud`` (True: found,
        switched), else at ours and the other rates (False: found, not switched); the
        LinkError when it is at none."""
        self.link.abandon()
        self.port.baudrate = baud
        try:
            self._ping(SYNC_TIMEOUT_S, SYNC_TRIES)
            return True
        except LinkError:
            self.port.baudrate = DEFAULT_BAUD
            self._find()
            return False

    def call(self, cmd, payload=b""):
        """Send one request, wait for its response; returns the response payload."""
        return next(self.pipeline([(cmd, payload)]))

    def pipeline(self, requests):
        """Responses (payloads) to an iterable of (cmd, payload), in order, up to the
        window in flight."""
        link = self.link
        pending = iter(requests)
        exhausted = False
        waiting = []
        while True:
            while not exhausted and len(link.queue) + len(link.in_flight) < link.window:
                try:
                    cmd, payload = next(pending)
                except StopIteration:
                    exhausted = True
                    break
                waiting.append(link.request(cmd, payload))
            while waiting and waiting[0].done:
                r = waiting.pop(0)
                if r.response.status != Status.OK:
                    raise StatusError(r.cmd, r.response.status, r.response.payload)
                yield r.response.payload
            if exhausted and not waiting:
                return
            self._pump()

    def _pump(self):
        """Write what the link wants sent, then read what has arrived (waiting at most
        POLL_S for the first byte)."""
        link = self.link
        try:
            out = link.send(time.monotonic())
        except LinkTimeout as e:
            link.abandon()                   # the link starts afresh if the caller goes on
            raise LinkError(f"{self.url}: {e} (is a board attached, at this baud rate?)") from None
        try:
            if out:
                self.port.write(out)
            data = self.port.read(1)
            if data:
                data += self.port.read(self.port.in_waiting)
                link.receive(data)
        except (serial.SerialException, OSError) as e:
            raise LinkError(f"{self.url}: the link failed ({e})") from None
