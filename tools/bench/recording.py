"""One ride on the bench: the firmware booted on a fresh ``EmulatedBoard`` whose user block
holds the calibration (made once at rest with the same seed) and the strategy, the
scenario ridden and the plant sampled once per tick (``Recording``); indices are taken
after ``SETTLE_S`` (the bike starts at static equilibrium, the road does not start flat
under the rear wheel). A ride is deterministic for a seed.
"""
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from emulator.board import EmulatedBoard
from emulator.plant import layout as L
from firmware.app import main as firmware
from firmware.params import STRATEGIES, Params
from tools.bench import metrics
from tools.bikes import DEFAULT as DEFAULT_BIKE

SETTLE_S = 0.5


@dataclass
class Result:
    scenario: str
    strategy: str
    metrics: dict
    t: np.ndarray
    acc: np.ndarray
    travel: np.ndarray
    force: np.ndarray
    stroke_vel: np.ndarray


def user_block(seed, strategy, *, bike=DEFAULT_BIKE, revision=1, **values):
    """The user block of a calibrated board (of ``revision``) on ``bike`` with
    ``strategy`` (and any other parameter values) saved in its parameters."""
    with tempfile.TemporaryDirectory() as folder:
        board = EmulatedBoard(folder, seed=seed, bike=bike, revision=revision)
        board.boot(firmware)
        board.main_loop.__self__.request_calibration()
        board.run(0.6)
        params = Params()
        params.set("strategy", STRATEGIES.index(strategy))
        for name, value in values.items():
            params.set(name, value)
        params.save(board.nvm)
        return board.nvm.read(0, 4096)


class Recording:
    """The plant sampled after every frame of a ride, and its state when the indices
    start (``SETTLE_S``) and at the end: what the indices are taken from. The same for
    an in-process ride and for the agent's board behind a serial link."""

    def __init__(self, board, scenario, duration):
        self.board, self.scenario = board, scenario
        self.ticks = round(duration / board.period.seconds)
        self.settle = int(SETTLE_S / board.period.seconds)
        self.obs = np.empty((self.ticks, L.NOUTPUT))
        self.states = np.empty((2, L.NSTATE))
        self.frames = 0
        self.riding_s = None                    # wall time of the frames (``ride``)
        self._now = board.plant.obs[0]          # the plant's observables, updated in place
        if self.settle == 0:
            self.states[0] = board.plant.S[0]

    @property
    def complete(self):
        return self.frames >= self.ticks

    def after_frame(self):
        k = self.frames
        if k >= self.ticks:
            return
        self.obs[k] = self._now
        self.frames = k + 1
        if self.frames == self.settle:
            self.states[0] = self.board.plant.S[0]
        if self.frames == self.ticks:
            self.states[1] = self.board.plant.S[0]

    def indices(self):
        p = self.board.plant.P[0]
        return metrics.indices(self.obs[self.settle:], self.states, 1.0 / self.board.period.seconds,
                               p[L.P_TRAVEL_F], p[L.P_TRAVEL_R], p[L.P_BS_ENGAGE],
                               self.scenario.pedalling)


def board_for(folder, scenario, seed, block=None, bike=DEFAULT_BIKE, revision=1):
    """An emulated board of ``revision`` on ``bike`` riding ``scenario``, its user block
    ``block`` (if given)."""
    if block is not None:
        (Path(folder) / "userblock.bin").write_bytes(block)
    return EmulatedBoard(folder, ride=scenario.ride(), seed=seed, bike=bike, revision=revision)


def ride(scenario, strategy, seed, duration, block, instrument=None, booted=None,
         bike=DEFAULT_BIKE, folder=None, revision=1):
    """Boot the firmware on a board on ``bike`` riding ``scenario``; returns the Recording.
    ``instrument(board)`` runs before the boot, ``booted(app)`` after it. The board lives
    in ``folder`` (kept: its DataFlash holds the ride's log) or in a scratch folder."""
    with tempfile.TemporaryDirectory() as scratch:
        board = board_for(folder or scratch, scenario, seed, block, bike, revision)
        if instrument:
            instrument(board)
        board.boot(firmware)
        if booted:
            booted(board.main_loop.__self__)
        rec = Recording(board, scenario, duration)
        t0 = time.perf_counter()
        for _ in range(rec.ticks):
            board.frame()
            rec.after_frame()
        rec.riding_s = time.perf_counter() - t0
        board.close()
        return rec


def result(rec, strategy, indices=None):
    """A Result from a Recording (with its indices, or indices computed elsewhere)."""
    period = rec.board.period.seconds
    obs = rec.obs[rec.settle:]
    t = rec.settle * period + np.arange(len(obs)) * period
    return Result(rec.scenario.name, strategy, indices or rec.indices(), t, obs[:, L.O_ACC_SADDLE],
                  obs[:, L.O_TRAVEL_R], obs[:, L.O_DAMPER_F], obs[:, L.O_STROKE_VEL])
