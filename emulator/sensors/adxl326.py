"""ADXL326 ±16 g analog accelerometers on the axles of board revision 2.

Analog Devices ADXL326, Rev. 0 data sheet (at VS = 3 V): sensitivity 57 mV/g (51-63),
zero g at VS/2, a measurement range of ±16 g at least, noise density 350 µg/√Hz rms on
Z, and an output low-pass set by a capacitor against the part's 32 kΩ: 0.01 µF gives
1/(2π·32 kΩ·0.01 µF) ≈ 500 Hz on both axes used (Z up, X forward). A ×2 stage moves
the output onto the ADS8345's COM: 114 mV/g about 2.5 V (hal.ACCEL16_MV_PER_G).

A MEMS part, not a thermal one, but its chain is the same shape as the MEMSIC's (noise,
a first-order low-pass, gain and offset errors, saturation, volts about COM), so it is
that chain with these numbers (``memsic.Accelerometers`` with one spec per channel).
"""
import hal
from emulator.sensors.memsic import MXA2312A, SensorSpec

ADXL326 = SensorSpec(
    mv_per_g=float(hal.ACCEL16_MV_PER_G),
    com_v=2.5,
    bandwidth_hz=500.0,          # Cz = Cx = 0.01 µF against the 32 kΩ output resistor
    noise_g_rthz=350e-6,         # Z axis (X: 300): both taken at Z's
    saturation_g=19.0,           # "±16 g minimum": a little beyond (estimate)
    rail_low_v=0.05, rail_high_v=4.95,   # the ×2 stage's rails (estimate)
    offset_sigma_g=0.05,         # after the stage's trim (estimate; the part alone: ±150 mV)
    offset_max_g=0.2,
    gain_sigma=0.03,             # 51-63 mV/g: ±10 %
    gain_max=0.10,
)


def specs(revision):
    """The eight ADC channels' parts (memsic.Accelerometers' ``spec``) of a board
    revision (hal.BOARDS). A stroke channel carries the potentiometer, whose volts the
    board writes over that channel's (``emulator.sensors.potentiometer``)."""
    return tuple(ADXL326 if part is hal.ADXL326_16G else MXA2312A for part in hal.BOARDS[revision].parts)
