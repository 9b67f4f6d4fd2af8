"""Rider forces C1 (bars), C2 (saddle), C3 (pedals) of seed eqs (1) and (4), N, downwards.

The rider's mass is part of the sprung mass, so these are the *changes* of the rider's
load on the bike relative to sitting still, not the weight itself:

- ``Still``: no forces.
- ``Pedalling``: each leg pushes on its downstroke, F·max(±sin θ, 0), θ the crank angle at
  ``cadence_rpm``: a pedal load F·|sin θ| at twice the cadence, taken zero-mean. The part
  ``saddle_share`` of it comes off the saddle (the rider lifts); the rest is the net
  vertical force that bobs the bike. ``standing`` moves ``standing_share`` of the rider's
  weight from the saddle to the pedals (two thirds) and bars (one third).
- ``Braking``: a deceleration ``decel_ms2`` of the rider's centre of mass at
  ``cg_height_m`` transfers load from the saddle (rear) to the bars (front): the moment
  m·a·h as an equal and opposite pair C1 = −C2 over the wheelbase, ramped in over
  ``ramp_s`` from ``start_s``.
"""
import numpy as np


class Still:
    def forces(self, t):
        z = np.zeros_like(np.asarray(t, dtype=float))
        return z, z, z


class Pedalling:
    def __init__(self, cadence_rpm=90.0, pedal_force_n=250.0, saddle_share=0.5,
                 standing=False, standing_share=0.8, rider_weight_n=735.0):
        self.w = 2.0 * np.pi * cadence_rpm / 60.0
        self.f, self.share = pedal_force_n, saddle_share
        self.static = standing_share * rider_weight_n if standing else 0.0

    def forces(self, t):
        t = np.asarray(t, dtype=float)
        c3 = self.f * (np.abs(np.sin(self.w * t)) - 2.0 / np.pi)
        c2 = -self.share * c3 - self.static
        c1 = np.full_like(t, self.static / 3.0)
        return c1, c2, c3 + 2.0 * self.static / 3.0


class Braking:
    def __init__(self, decel_ms2=4.0, mass_kg=85.0, cg_height_m=1.0, wheelbase_m=1.07,
                 start_s=0.5, ramp_s=0.3):
        self.df = mass_kg * decel_ms2 * cg_height_m / wheelbase_m
        self.t0, self.ramp = start_s, ramp_s

    def forces(self, t):
        t = np.asarray(t, dtype=float)
        x = np.clip((t - self.t0) / self.ramp, 0.0, 1.0)
        c1 = self.df * (3.0 * x * x - 2.0 * x * x * x)
        return c1, -c1, np.zeros_like(t)
