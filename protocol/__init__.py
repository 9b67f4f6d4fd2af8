"""The MTB MRS serial protocol, version 1 (docs/protocol.md), as a sans-IO core.

- ``frame``: COBS framing with CRC-16/CCITT-FALSE, and a decoder that drops and counts
  garbage (§2);
- ``commands``: command, kind and status codes, and every payload layout declared once (§3-§6);
- ``device``: the board's side of the link (last-response memory, SET_BAUD fallback);
- ``link``: the host's side (sequence numbers, up to 8 requests in flight, timeouts and
  retries with the same ``seq``);
- ``transport``: the thin I/O shell, a pyserial port opened from any pyserial URL.

Everything but ``transport`` is bytes in, frames and bytes out: no threads, no clocks
(times are passed in), no ports.
"""
