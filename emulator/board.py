"""The emulated MTB MRS board: the HAL implemented on chip models, driving the plant.

ArduPilot's SITL split: ``hal`` is the interface, ``emulator.backends.emulated`` the board
port (its SPI and bus drivers talk to the chip models in ``emulator.chips`` byte by
byte), the plant (``emulator.plant``) the physics, and this module the board holding
them. The board owns simulated time, kept exactly
in perclk cycles of the Rabbit 3000, and advances in frames of one Timer B period:

    timer interrupt → the firmware's tick handler (reads the ADC, writes the DAC)
    → one pass of the firmware's main loop → DAC7513 volts into the W-Box → the plant
    over one period → accelerometers → ADS8345 inputs for the next interrupt.

It boots whatever firmware entry point it is given (``hal.Entry``) and never imports
``firmware``. A watchdog timeout reboots it: the entry point runs again with RAM lost;
DataFlash, the user block (Nvm) and the DAC keep their contents, and the bike rides on.
Everything is deterministic for a seed and a ride.
"""
from pathlib import Path

import numpy as np

import hal
from emulator.backends import emulated
from emulator.chips import ads8345
from emulator.chips.ads8345 import ADS8345
from emulator.chips.at45db642d import AT45DB642D
from emulator.chips.dac7513 import DAC7513
from emulator.chips.hd44780 import HD44780
from emulator.chips.keypad import Keypad
from emulator.chips.rabbit import PERCLK_HZ, TimerB, Uart, Watchdog
from emulator.plant import bicycle, integrator, layout as L
from emulator.plant.jit import kernel
from emulator.plant.ride import Ride
from emulator.plant.simulation import Plant, ride_inputs
from emulator.sensors import adxl326, memsic, potentiometer
from emulator.sensors.memsic import Accelerometers
from emulator.sensors.potentiometer import PotSpec

IDLE_RATE_HZ = 1000
INPUT_CHUNK_TICKS = 1000
NOISY = object()                # an injected fault: noise on the sensor's output
NOISY_V = 0.05                  # its rms: 160 mg at 312 mV/g


@kernel
def _analog(S, P, chunk, k, sub, cmd, h, work, obs, site_v, sens, noise, row, pot, codes):
    """The analog side of one frame, in one compiled call: the plant over the frame's
    steps (inputs chunk[0, k·sub … (k+1)·sub]), the accelerometers on the sites' mean
    accelerations over it, on rev 2 the shock's potentiometer (``pot``: its constants,
    none on rev 1) at the frame's end, and the ADS8345's single-ended results of their
    volts."""
    bicycle.site_velocities(S[0], P[0], site_v[0])
    integrator.bike_tick(S[0], P[0], chunk[0, k * sub:(k + 1) * sub + 1], cmd, h, work, obs[0])
    bicycle.site_velocities(S[0], P[0], site_v[1])
    site_v[2] = (site_v[1] - site_v[0]) / (sub * h)
    memsic.sense(sens, site_v[2], S[0, L.PHI], P[0, L.P_G], noise[row])
    if pot.size:
        sens[memsic.VOLTS, hal.CH_STROKE] = potentiometer.volts(obs[0, L.O_STROKE], pot,
                                                                noise[row, hal.CH_STROKE])
    ads8345.convert(sens[memsic.VOLTS], hal.ADC_VREF_V, hal.ADC_COM_V, codes)


class EmulatedBoard:
    """The board, its chips and the bike it rides on.

    ``folder`` holds what survives power cycles (DataFlash, user block); ``ride`` is what
    the bike rides through (a ``Ride``, default standing still), ``seed`` fixes the
    sensors' tolerances and noise and the buttons' bounce; ``revision`` is the board's
    (hal.REVISIONS: rev 2 has the shock's potentiometer and ±16 g axle sensors).
    """

    def __init__(self, folder, ride=None, seed=0, bike="g-zero", revision=1):
        if revision not in hal.REVISIONS:
            raise ValueError(f"board revision {revision}: there are {hal.REVISIONS}")
        self.revision = revision
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        self.folder = folder
        self.ride = ride or Ride(speed_ms=0.0)
        self.seed = seed
        self.ads = ADS8345(vref=hal.ADC_VREF_V, com=hal.ADC_COM_V)
        self.dac_chip = DAC7513(vref=hal.DAC_VREF_V)
        self.dataflash_chip = AT45DB642D(folder)
        self.lcd_chip = HD44780(hal.LCD_ROWS, hal.LCD_COLS)
        self.keypad = Keypad(seed=seed)
        self.wdt_chip = Watchdog()
        self.uart_baud = hal.UART_BAUD         # the rate the serial port starts at after a reset
        self.uart = Uart(self.uart_baud)
        self.cycles = 0
        self._bus_s = 0.0
        self.set_period(TimerB.configure(IDLE_RATE_HZ))
        self.plant = Plant(bike, tick_s=self.period.seconds)
        self.sensors = Accelerometers(self.period.seconds, seed=seed, spec=adxl326.specs(revision))
        self._pot = np.zeros(0)
        if (stroke := hal.BOARDS[revision].stroke_channel) is not None:
            # the potentiometer's noise (volts) is drawn in its channel's column of the stream
            pot = PotSpec()
            self._pot = pot.consts()
            self.sensors.noise_sigma[stroke] = pot.noise_v
        self._g = self.plant.P[0, L.P_G]
        obs = self.plant.observe(np.zeros((1, L.NINPUT)), [0.0])
        at_rest = memsic.sites(obs[0])
        self.sensors.settle(at_rest, self.plant.S[0, L.PHI], self._g)
        self._volts = self.sensors.update(at_rest, self.plant.S[0, L.PHI], self._g)
        if self._pot.size:
            self._volts[hal.CH_STROKE] = potentiometer.volts(obs[0][L.O_STROKE], self._pot, 0.0)
        self.ads.set_inputs(self._volts)
        self.nvm = emulated.UserBlock(folder / "userblock.bin")
        self.adc, self.dac, self.buttons = emulated.Adc(self), emulated.Dac(self), emulated.Buttons(self)
        self.dataflash = emulated.DataFlash(self)
        self.dataflash_spi_s = 0.0              # SPI time spent on the DataFlash, all told
        self.program_flash = None               # opened by the bootloader (emulator.bootloader)
        self.boots = 0
        self.watchdog_resets = 0
        self.last_reset = "power-on"
        self.tick_handler = None
        self.main_loop = None
        self.image = hal.Direct()              # a bootloader entry sets its own
        self.boot_target = 0                   # what the next reset starts (kept through it)
        self.timer_ticks = 0
        self.frames = 0
        self._chunk = None
        self.sensor_faults = {}
        self._fault_rng = np.random.default_rng([seed, 0x464C54])
        self._entry = None
        self._work = integrator.scratch()
        self._site_v = np.zeros((3, 4))        # the sites' velocities before and after a frame, their mean accelerations
        self._codes = np.zeros(8, dtype=np.int64)

    # --- time -------------------------------------------------------------------------
    def set_period(self, period):
        """The Timer B period frames advance by (a rabbit.TickPeriod)."""
        self.period = period
        self._period_s, self._period_cycles = period.seconds, period.cycles
        self._chunk_k = INPUT_CHUNK_TICKS       # the plant's inputs are sampled anew

    def now(self):
        """Simulated time (s): the current frame's start plus bus time spent in it."""
        return self.cycles / PERCLK_HZ + self._bus_s

    def perclk(self):
        """Simulated time as the board's free-running clock counts it: perclk cycles,
        bus time rounded to a cycle."""
        return self.cycles + round(self._bus_s * PERCLK_HZ)

    def bus_time(self, seconds):
        """A driver spent ``seconds`` on a bus (SPI frame, waiting on a busy chip)."""
        self._bus_s += seconds

    # --- boot and run -------------------------------------------------------------------
    def boot(self, entry):
        """Power on (or reset): the firmware's entry point sets up and returns its main loop.
        ``None`` powers the board on without one (the agent: the firmware is elsewhere)."""
        self._entry = entry
        self._reset_cpu()

    def reset(self):
        """The reset button: the CPU restarts (RAM lost); the chips, powered, go on."""
        self.last_reset = "reset"
        self._reset_cpu()

    def _reset_cpu(self):
        self.tick_handler = None
        self.wdt_chip = Watchdog()
        self.timer = emulated.Timer(self)
        self.watchdog = emulated.Watchdog(self)
        self.lcd = emulated.Lcd(self)
        self.uart.reset(self.uart_baud)
        self.boots += 1
        self.main_loop = self._entry(self) if self._entry is not None else None

    def run(self, seconds):
        """Advance ``seconds`` of simulated time, frame by frame."""
        end = self.cycles + round(seconds * PERCLK_HZ)
        while self.cycles < end:
            self.frame()

    def frame(self):
        """One interrupt: the handler, one pass of the main loop, then the analog side for
        as many Timer B periods as they took — a handler that spends more than a period
        on its buses makes the next interrupts late (``timer_ticks`` counts them, as the
        hardware would raise them), and the DAC holds meanwhile."""
        self.begin_frame()
        if self.tick_handler is not None:
            self.tick_handler()
        if self.main_loop is not None:
            self.main_loop()
        self.end_frame()

    def begin_frame(self):
        """The interrupt: a new frame's bus time starts, Timer B counts it."""
        self._bus_s = 0.0
        if self.tick_handler is not None:
            self.timer_ticks += 1

    def end_frame(self):
        """The analog side of the frame and the watchdog; returns the late periods."""
        late = int(self._bus_s / self._period_s)
        if self.tick_handler is not None:
            self.timer_ticks += late
        self._bus_s = 0.0
        for _ in range(1 + late):
            self._analog_period()
        self.frames += 1
        if self.wdt_chip.expired(self.cycles / PERCLK_HZ):     # now(): no bus time yet
            self.watchdog_resets += 1
            self.last_reset = "watchdog"
            self._reset_cpu()
        return late

    def _analog_period(self):
        """One Timer B period of the analog side: the plant, the sensors, the ADC's inputs
        and the UART's line."""
        k = self._chunk_k
        if k == INPUT_CHUNK_TICKS:
            k = self._sample_inputs()
        self._chunk_k = k + 1
        plant, sensors = self.plant, self.sensors
        noise, row = sensors.noise_block()
        _analog(plant.S, plant.P, self._chunk, k, plant.substeps, self.dac_chip.vout, plant.h,
                self._work, plant.obs, self._site_v, sensors.sens, noise, row, self._pot, self._codes)
        if self.sensor_faults:
            vin = self._volts.tolist()
            for ch, volts in self.sensor_faults.items():
                vin[ch] = volts if volts is not NOISY else vin[ch] + self._fault_rng.normal(0.0, NOISY_V)
            self.ads.set_inputs(vin)
        else:
            self.ads.set_inputs(self._volts, self._codes.tolist())
        self.uart.advance(self._period_s)
        self.cycles += self._period_cycles

    def _sample_inputs(self):
        """The plant's inputs for the next INPUT_CHUNK_TICKS periods, sampled at the present
        period from now on; returns the chunk's first index."""
        plant = self.plant
        plant.tick_s = self._period_s
        plant.h = self._period_s / plant.substeps
        self._chunk = ride_inputs(plant, _Shifted(self.ride, self.cycles / PERCLK_HZ),
                                  INPUT_CHUNK_TICKS)
        return 0

    # --- what a person at the bench sees and does ------------------------------------------
    def inject_fault(self, channel, kind):
        """Break one accelerometer output: "stuck" (holds its present volts),
        "disconnected" (the ADC input pulled to 0 V), "railed" (shorted to 5 V), "noisy"
        (a bad ground: NOISY_V rms of white noise on it, seeded), or None to mend it."""
        if kind is None:
            self.sensor_faults.pop(channel, None)
        elif kind == "stuck":
            self.sensor_faults[channel] = float(self.ads.vin[channel])
        elif kind in ("disconnected", "railed"):
            self.sensor_faults[channel] = 0.0 if kind == "disconnected" else 5.0
        elif kind == "noisy":
            self.sensor_faults[channel] = NOISY
        else:
            raise ValueError(f"unknown fault {kind!r}; valid: stuck, disconnected, railed, noisy")

    def lcd_text(self):
        return self.lcd_chip.text()

    def press(self, mask, hold_s=0.1, at_s=None):
        """Press buttons (hal.BTN_*) for ``hold_s``, now or at ``at_s``."""
        self.keypad.press(mask, self.now() if at_s is None else at_s, hold_s)

    def release(self, mask):
        """Lift the finger off buttons (hal.BTN_*) now, however long it meant to hold them."""
        self.keypad.release(mask, self.now())

    def close(self):
        self.dataflash_chip.flush()
        if self.program_flash is not None:
            self.program_flash.flush()


class _Shifted:
    """A ride seen from time t0 on (the plant's inputs are sampled from t = 0)."""

    def __init__(self, ride, t0):
        self.ride, self.t0 = ride, t0

    def inputs(self, t, wheelbase_m):
        return self.ride.inputs(np.asarray(t) + self.t0, wheelbase_m)
