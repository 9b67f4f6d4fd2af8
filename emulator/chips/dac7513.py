"""TI DAC7513: 12-bit voltage-output DAC with a 3-wire serial interface.

Datasheet facts (docs/board.md, TI SBAS217): a 16-bit word, MSB first, while SYNC is low;
DB15-14 don't care, DB13-12 PD1-PD0 (00 normal, 01 1 kΩ to GND, 10 100 kΩ to GND,
11 high impedance), DB11-0 the code; the DAC register updates on the 16th falling SCLK
edge; VOUT = VREF·D/4096; power-on reset to code 0, normal mode: 0 V. (The seed's Table 1
says 8 bits; the part is 12-bit.)

Bad input, as the chip would: SYNC raised before the 16th clock aborts the write (nothing
changes; ``aborted`` counts it); clocks after the 16th are ignored until SYNC rises.

The load is the LORD Wonder Box control input (``load_ohm``, an estimate): powered down,
the output sinks into 1 kΩ or 100 kΩ, or floats and the W-Box input pulls it to 0 V.
"""

PD_NORMAL, PD_1K, PD_100K, PD_HIZ = range(4)
PD_OHM = {PD_1K: 1e3, PD_100K: 100e3}


def word(code, power_down=PD_NORMAL):
    """The 16-bit word for a code and a power-down mode, as two bytes, MSB first."""
    return (((power_down & 0b11) << 12) | (code & 0xFFF)).to_bytes(2, "big")


class DAC7513:
    def __init__(self, vref=5.0, load_ohm=10e3):
        self.vref, self.load_ohm = vref, load_ohm
        self.code = 0
        self.power_down = PD_NORMAL
        self.vout = 0.0                 # volts at the W-Box input (the board reads it every period)
        self.writes = 0
        self.aborted = 0

    def transaction(self, tx):
        """Clock ``tx`` in with SYNC low; the DAC has no data output (returns zeros)."""
        if len(tx) < 2:
            self.aborted += 1
        else:
            w = (tx[0] << 8) | tx[1]
            self.power_down = (w >> 12) & 0b11
            self.code = w & 0xFFF
            self.vout = self.vref * self.code / 4096.0 if self.power_down == PD_NORMAL else 0.0
            self.writes += 1
        return bytes(len(tx))
