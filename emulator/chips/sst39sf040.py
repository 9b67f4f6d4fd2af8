"""The RCM3000's program flash: 512 KB of parallel NOR flash, modelled on Microchip's
SST39SF040 (DS25022: 128 uniform 4 KB sectors; Sector-Erase 18 ms typical; Byte-Program
14 µs typical; reads at bus speed). The bootloader and the slots it boots from live
here (``emulator.slots``); the calibration's user block is kept in its own file
(``emulator.backends.emulated.UserBlock``).

Flash rules: an erase sets a whole sector to 0xFF; a program can only clear bits (the
chip programs ``old & new``; the bootloader programs erased bytes only). Each call is
one operation, applied when it is issued: a power cut falls between operations, so a
byte is programmed or not — the bootloader's flags are single bytes for that reason.
The contents live in a file (mmap), so a board dropped without ``close`` (a power cut)
leaves on disk exactly what it had programmed. ``erase`` and ``program`` return the
seconds the chip is busy (the CPU polls its toggle bit meanwhile: bus time).
"""
import mmap
from pathlib import Path

from emulator import board_files

SIZE = 512 * 1024
SECTOR = 4096
SECTOR_ERASE_S = 0.018
BYTE_PROGRAM_S = 14e-6


class SST39SF040:
    def __init__(self, path):
        path = Path(path)
        board_files.ensure(path, SIZE)
        self.path = path
        self._file = open(path, "r+b")
        self._mem = mmap.mmap(self._file.fileno(), SIZE)
        self.erases = [0] * (SIZE // SECTOR)

    def read(self, address, length):
        if address < 0 or address + length > SIZE:
            raise ValueError(f"flash read {address:#x}+{length} outside the chip")
        return bytes(self._mem[address:address + length])

    def erase_sector(self, address):
        """Erase the 4 KB sector holding ``address``."""
        start = address - address % SECTOR
        self._mem[start:start + SECTOR] = b"\xff" * SECTOR
        self.erases[start // SECTOR] += 1
        return SECTOR_ERASE_S

    def program(self, address, data):
        """Program ``data`` from ``address`` (bits only cleared)."""
        end = address + len(data)
        if address < 0 or end > SIZE:
            raise ValueError(f"flash program {address:#x}+{len(data)} outside the chip")
        n = len(data)
        old = int.from_bytes(self._mem[address:end], "little")
        self._mem[address:end] = (old & int.from_bytes(data, "little")).to_bytes(n, "little")
        return len(data) * BYTE_PROGRAM_S

    def flush(self):
        self._mem.flush()

    def close(self):
        self._mem.close()
        self._file.close()
