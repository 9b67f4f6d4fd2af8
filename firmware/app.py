"""The firmware's entry point: parameters, calibration, the control tick and its safety.

``main(board)`` is the ``hal.Entry``: it loads the parameters and the calibration from the
user block, starts Timer B at ``tick_hz`` with ``App.tick`` as its handler and the
watchdog, and returns the main loop. Every tick:

    ADC scan → sensor monitor → pipeline (accelerations, velocities) → strategy → coil
    limits (or the fail-safe current on a fault) → DAC code for the W-Box (0-5 V = 0-2 A)

The tick also hands the ride logger (``firmware.logger``) its record when one is due:
the 8 codes, the current, the DAC code, the strategy and the faults.

The main loop serves the serial link (``firmware.link``, with the logger's LOG_*, the
parameters' PARAM_*, the panel's LCD_READ and BUTTON, and TELEMETRY), runs the logger's
pass over the DataFlash and the panel's (LCD and buttons, ``firmware.ui``), confirms a
test image once it has run healthy for a while (``firmware.health``, and CONFIRM), kicks the watchdog only while
ticks keep coming, none was missed in a burst (overrun) and no reset was asked for, and
makes the strategy again when a parameter changed (PARAM_SET, ``firmware.param_service``,
or the menu): a change takes effect between two ticks. Calibration runs on request
(``request_calibration``): SAMPLES ticks at rest, then, from the main loop, the offsets go
to Nvm if the samples are those of live sensors at rest (``calibration``), else the old
ones stay and ``calibration_message`` says which channel failed and how.
"""
import hal
from firmware import calibration, control
from firmware.calibration import Calibration
from firmware.health import Health
from firmware.link import Link
from firmware.log_service import LogService
from firmware.logger import Logger
from firmware.param_service import ParamService
from firmware.params import STRATEGIES, Params
from firmware.safety import FAULT_OVERRUN, CoilLimiter, SensorMonitor
from firmware.sensing import Pipeline
from firmware.telemetry import Telemetry
from firmware.ui.panel import Panel

OVERRUN_BURST = 3           # ticks missed in a row that stop the watchdog kicks


class App:
    def __init__(self, board):
        self.board = board
        self.params = Params()
        self.params.load(board.nvm)
        self.revision = board.revision
        offsets = calibration.load(board.nvm, self.revision)
        self.calibrated = offsets is not None
        self.offsets = offsets or [0] * 8
        self.period_ns = board.timer.start(self.params["tick_hz"], self.tick)
        self.pipeline = Pipeline(self.offsets, self.period_ns, self.params["tick_hz"], self.revision)
        self.monitor = SensorMonitor(self.offsets, self.revision)
        self.limiter = CoilLimiter()
        self.strategy_index = self.params["strategy"]
        self.strategy = control.make(STRATEGIES[self.strategy_index], self.params, self.period_ns)
        self.calibrating = None
        self.calibration_message = "" if self.calibrated else "not calibrated"
        self.ticks = 0
        self.overruns = 0
        self.missed_in_row = 0
        self.kicked_at = 0
        self.ma = 0
        self.code = 0
        self.last_codes = [0] * hal.ADC_CHANNELS
        self.serial = 0                 # unprogrammed (INFO reports the same)
        self.link = Link(board.uart, board.image, board.watchdog, self.revision)
        self.logger = Logger(board.dataflash, self.params, self.period_ns, self.offsets, self.revision,
                             board.image)
        self.log_service = LogService(self.logger, lambda: self.ticks)
        self.params_version = self.params.version
        self.panel = Panel(self)
        self.telemetry = Telemetry(self.link, self.params["tick_hz"])
        self.health = Health(board.image)
        # every service has one shape: its handlers, for the link to serve
        for service in (self.log_service, ParamService(self.params, board.nvm), self.panel,
                        self.telemetry, self.health):
            self.link.serve(service.handlers())
        board.watchdog.start(self.params["watchdog"])

    @property
    def faults(self):
        return self.monitor.faults | (FAULT_OVERRUN if self.missed_in_row >= OVERRUN_BURST else 0)

    @property
    def strategy_name(self):
        return STRATEGIES[self.strategy_index]

    def now_ms(self):
        """The firmware's time: its ticks in ms."""
        return self.ticks * self.period_ns // 1_000_000

    def request_calibration(self):
        self.calibrating = Calibration(self.revision)

    def clear_faults(self):
        """Unlatch the sensor faults (the menu's Faults page): the monitor starts afresh."""
        self.monitor = SensorMonitor(self.offsets, self.revision)
        self.missed_in_row = 0

    def tick(self):
        board = self.board
        self.ticks += 1
        missed = board.timer.ticks() - self.ticks
        if missed > 0:                       # interrupts raised while we were late
            self.overruns += missed
            self.missed_in_row += 1
            self.ticks += missed
        else:
            self.missed_in_row = 0
        codes = self.last_codes = board.adc.scan()
        if self.calibrating is not None and not self.calibrating.done:
            self.calibrating.add(codes)
        healthy = self.monitor.check(codes)
        signals = self.pipeline.step(codes)
        ma = self.strategy.command(signals) if healthy else self.params["failsafe_ma"]
        self.ma = self.limiter.limit(ma)
        self.code = hal.dac_code(self.ma)
        board.dac.write(self.code)
        if self.ticks >= self.logger.next_tick:
            self.logger.sample(self.ticks, (*codes, self.ma, self.code, self.strategy_index,
                                            self.faults))

    def _calibrated(self):
        """The samples are in (main loop: the user block is written here, not in the
        tick): save the offsets, or keep the old ones and say why not."""
        offsets, why = self.calibrating.result()
        self.calibrating = None
        if offsets is None:
            self.calibration_message = why
            return
        calibration.save(self.board.nvm, offsets, self.revision)
        self.offsets = offsets
        self.calibrated = True
        self.calibration_message = "calibrated"
        self.pipeline = Pipeline(self.offsets, self.period_ns, self.params["tick_hz"], self.revision)
        self.monitor = SensorMonitor(self.offsets, self.revision)
        self.logger.set_offsets(self.offsets)

    def main_loop(self):
        if self.calibrating is not None and self.calibrating.done:
            self._calibrated()
        now_ms = self.now_ms()
        self.link.poll(now_ms)
        self.logger.poll(self.ticks)
        self.log_service.poll()
        self.panel.poll(now_ms)
        self.telemetry.poll(self)
        if not self.health.confirmed:
            self.health.poll(now_ms, self.faults, self.overruns)
        if self.ticks != self.kicked_at and self.missed_in_row < OVERRUN_BURST and \
                not self.link.resetting:
            self.kicked_at = self.ticks
            self.board.watchdog.kick()
        if self.params.version != self.params_version:     # a gain or the strategy changed
            self.params_version = self.params.version
            self.strategy_index = self.params["strategy"]
            self.strategy = control.make(self.strategy_name, self.params, self.period_ns)


def main(board):
    """hal.Entry: set up, return the main loop (the App stays reachable as its __self__)."""
    return App(board).main_loop
