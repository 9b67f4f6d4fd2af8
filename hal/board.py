"""Constants of the MTB MRS board: channel map, units, buttons, chip geometry.

Sources: the datasheets as docs/board.md cites them, and the seed's Table 1.
"""
from typing import NamedTuple

# --- Rabbit 3000 / RCM3000 -----------------------------------------------------------
PERCLK_HZ = 29_491_200            # RCM3000 main oscillator, 29.4912 MHz
WATCHDOG_TIMEOUTS_S = (0.25, 0.5, 1.0, 2.0)   # hardware watchdog settings
NVM_SIZE = 4096                   # the flash "user block" the firmware uses (bytes)
UART_BAUD = 115200                # the link's rate after a reset (docs/protocol.md §1; serial port C, docs/porting.md)

# --- accelerometer sites and ADC channels (ADS8345 single-ended inputs) -------------------
# 4 MEMSIC two-axis sensors, vertical (Z) and longitudinal (X) axes of the frame.
SITES = ("front_axle", "bars", "saddle", "rear_axle")   # z2, z1, z4 (near), z3 of the seed
CH_FRONT_Z, CH_FRONT_X, CH_BARS_Z, CH_BARS_X, CH_SADDLE_Z, CH_SADDLE_X, CH_REAR_Z, CH_REAR_X = range(8)
ADC_CHANNELS = 8
CHANNEL_NAMES = ("front_z", "front_x", "bars_z", "bars_x", "saddle_z", "saddle_x", "rear_z", "rear_x")

# ADS8345 with COM = VREF = 2.5 V: input COM ± VREF as signed 16-bit codes
ADC_VREF_V = 2.5
ADC_COM_V = 2.5
ADC_FULL_SCALE = 32768            # code = (V − COM) / VREF · 32768, clipped to int16
# MEMSIC ±2 g thermal accelerometer (MXA2312A-class), 312 mV/g around COM
ACCEL_MV_PER_G = 312
ACCEL_CODES_PER_G = ACCEL_MV_PER_G * ADC_FULL_SCALE // int(ADC_VREF_V * 1000)  # 4089

# --- board revisions, described once ----------------------------------------------------
# The firmware reads its own revision from the board (hal.Board.revision); everything that
# differs between revisions is in its Revision below, and the code asks it (a channel's
# part, its codes per g, the monitor's windows, whether the axles need lead-lag
# sections, the calibration record's magic), never the revision's number.
# Rev 1 is the seed's board. Rev 2 measures what rev 1 cannot: a linear potentiometer on
# the rear shock (its stroke into CH_STROKE, the channel of rev 1's front longitudinal
# axis) and ±16 g ADXL326 accelerometers on both axles (CH_FRONT_Z; CH_REAR_Z, CH_REAR_X).
CH_STROKE = CH_FRONT_X
AXLE16_CHANNELS = (CH_FRONT_Z, CH_REAR_Z, CH_REAR_X)
# ADXL326 (Analog Devices, Rev. 0): 57 mV/g at VS = 3 V, zero g at VS/2; a ×2 stage
# shifts it onto COM = 2.5 V: 114 mV/g, ±16 g in ±1.82 V
ACCEL16_MV_PER_G = 114
ACCEL16_CODES_PER_G = ACCEL16_MV_PER_G * ADC_FULL_SCALE // int(ADC_VREF_V * 1000)  # 1494
# the potentiometer: 75 mm of electrical travel over 0-5 V (the ADC's whole span, so a
# code is 75 mm / 65536 = 1.14 µm), mounted so that the shock's full extension sits
# 10 mm into it: the 53 mm stroke spans 0.67-4.2 V
POT_TRAVEL_UM = 75_000
POT_TOPOUT_UM = 10_000
POT_UM_PER_CODE_Q13 = POT_TRAVEL_UM * 8192 // (2 * ADC_FULL_SCALE)     # 9375: 75000/65536 exactly

# the sensor monitor's windows (firmware.safety), in codes
RAIL = 32000                      # the ADC's end of scale: a lead cut or shorted


class Part(NamedTuple):
    """What sits behind an ADC channel, as the firmware treats it."""
    name: str
    codes_per_g: int | None       # None: not an accelerometer (nothing to zero)
    implausible: int              # |code| from here to RAIL is no reading the part makes
    in_range: int                 # |code − zero| below it: a live part's code always moves


# MXA2312A ±2 g: implausible past ≈ 2.9 g; in range for stuck within ±2.3 g (below its
# saturation, where a live sensor's noise always moves it)
MEMSIC_2G = Part("memsic", ACCEL_CODES_PER_G, 12000, 9400)
# ADXL326 ±16 g: implausible past its saturation (19 g, 28400); in range within ±16 g
ADXL326_16G = Part("adxl326", ACCEL16_CODES_PER_G, 31000, 23900)
# the shock's potentiometer: only ever railed (its wiper off the track); it spans most of
# the scale and may hold its code while the bike stands
STROKE_POT = Part("stroke", None, RAIL, 0)


class Revision(NamedTuple):
    number: int
    about: str                    # a line for --help and the docs
    parts: tuple                  # the Part behind each ADC channel
    lead_lag: bool                # the axles' MEMSIC lag is compensated by lead sections
    calibration_magic: int        # the user block's calibration record (firmware.calibration)

    @property
    def stroke_channel(self):
        """The channel of the shock's potentiometer, None on a board without one."""
        return next((ch for ch, part in enumerate(self.parts) if part is STROKE_POT), None)


BOARDS = {
    1: Revision(1, "the seed's board: eight ±2 g MEMSIC axes", (MEMSIC_2G,) * ADC_CHANNELS,
                lead_lag=True, calibration_magic=0x4D524331),                      # "MRC1"
    2: Revision(2, "a stroke sensor on the shock and ±16 g axle accelerometers",
                tuple(STROKE_POT if ch == CH_STROKE else ADXL326_16G if ch in AXLE16_CHANNELS
                      else MEMSIC_2G for ch in range(ADC_CHANNELS)),
                lead_lag=False, calibration_magic=0x4D524332),                     # "MRC2"
}
REVISIONS = tuple(BOARDS)


def codes_per_g(revision, ch):
    """A channel's codes per g on a board revision; None for a potentiometer."""
    return BOARDS[revision].parts[ch].codes_per_g


def channel_names(revision):
    """The ADC channels' names on a board revision (a potentiometer's is "stroke")."""
    return tuple(STROKE_POT.name if part is STROKE_POT else name
                 for part, name in zip(BOARDS[revision].parts, CHANNEL_NAMES))


def stroke_um(code):
    """The shock's stroke (µm from full extension) at a stroke channel's code (the
    product stays below 6.2·10⁸: an int32)."""
    return ((code + ADC_FULL_SCALE) * POT_UM_PER_CODE_Q13 >> 13) - POT_TOPOUT_UM


# --- DAC7513 into the LORD Wonder Box ------------------------------------------------------
DAC_BITS = 12
DAC_FULL_SCALE = 4096             # VOUT = VREF · D / 4096
DAC_VREF_V = 5.0                  # the W-Box control input spans 0-5 V
DAC_PD_NORMAL, DAC_PD_1K, DAC_PD_100K, DAC_PD_HIZ = range(4)
WBOX_AMPS_PER_VOLT_MILLI = 400    # 0-5 V → 0-2 A: 0.4 A/V
COIL_LIMIT_CONTINUOUS_MA = 1000   # RD-1005-3: 1 A continuous
COIL_LIMIT_INTERMITTENT_MA = 2000  # RD-1005-3: 2 A intermittent


def dac_code(ma):
    """The DAC code that makes the W-Box drive ``ma`` (≥ 0): 0-5 V = 0-2 A, so 4096
    codes per 2000 mA, rounded half up, at most 4095."""
    code = (ma * DAC_FULL_SCALE + 1000) // 2000
    return 4095 if code > 4095 else code


# --- AT45DB642D DataFlash -------------------------------------------------------------------
DF_PAGES = 8192
DF_PAGE_SIZE = 1056               # 1024 in power-of-two mode
DF_BUFFERS = 2
DF_ID = bytes((0x1F, 0x28, 0x00))  # Atmel, DataFlash 64 Mbit

# --- 16×2 LCD and keyboard ----------------------------------------------------------------
LCD_ROWS, LCD_COLS = 2, 16
BTN_UP, BTN_DOWN, BTN_OK, BTN_BACK = 1, 2, 4, 8   # bit masks, as docs/protocol.md's BUTTON
BUTTON_NAMES = {BTN_UP: "UP", BTN_DOWN: "DOWN", BTN_OK: "OK", BTN_BACK: "BACK"}
