"""Slot layout of the plant's state, parameter, input and output vectors.

One bike is a row of numbers in each of four arrays, so that N bikes are N rows and the
same step function advances one bike (a 1-D row, compiled) or all of them at once
(numpy, rows transposed). The names follow the seed's eqs (1)-(15):

- ``zr``/``phi``: heave and pitch of frame + rider (eqs 1, 4), ``z2``/``z3``: front and
  rear unsprung masses (eqs 2, 3); positions are deviations from the *reference
  geometry*: struts fully extended, tyres touching a flat road at height 0, frame level.
- ``y``/``zbw``: the Spencer model's internal displacement and Bouc-Wen state (eqs 10, 11)
  in damper coordinates (x = extension, metres), ``u``: its filtered command (eq 15),
  ``drv``: the driver's output (W-Box coil current in A, or volts for a voltage driver).
- ``e_*``: energy quadratures (joules) integrated with the state, used by the energy
  balance and by the ride metrics.
"""

# --- state ---------------------------------------------------------------------------
ZR, PHI, Z2, Z3, VZR, VPHI, VZ2, VZ3, Y, ZBW, U, DRV = range(12)
E_ROAD, E_RIDER, E_FIELD, E_DISS, E_MR, E_COIL = range(12, 18)
NSTATE = 18
STATE_NAMES = ("zr", "phi", "z2", "z3", "vzr", "vphi", "vz2", "vz3", "y", "zbw", "u", "drv",
               "e_road", "e_rider", "e_field", "e_diss", "e_mr", "e_coil")

# --- inputs, sampled on the integration grid and interpolated linearly within a step ---
RF, RFD, RR, RRD, C1, C2, C3 = range(7)
NINPUT = 7
INPUT_NAMES = ("road_front_m", "road_front_ms", "road_rear_m", "road_rear_ms",
               "c1_bars_n", "c2_saddle_n", "c3_pedals_n")

# --- parameters (SI; filled by emulator.plant.params) ----------------------------------
(P_MR, P_J, P_M2, P_M3, P_G,
 P_F_AX, P_F_AZ, P_R_AX, P_R_AZ, P_G_AX, P_G_AZ,
 P_KF, P_PF, P_DF, P_TRAVEL_F,
 P_LEVER, P_KS, P_PS, P_TRAVEL_R,
 P_BS_K, P_BS_K3, P_BS_ENGAGE, P_TO_K, P_TO_K3,
 P_KT, P_CT,
 P_C0A, P_C0B, P_K0, P_C1A, P_C1B, P_K1, P_X0, P_ALA, P_ALB,
 P_GAMMA, P_BETA, P_A, P_ETA,
 P_DRV_GAIN, P_DRV_RATE, P_DRV_IDEAL, P_DRV_MAX, P_COIL_K) = range(44)
NPARAM = 44

# --- outputs, computed from a state (emulator.plant.bicycle.outputs) ------------------
(O_ACC_SADDLE, O_ACC_BARS, O_ACC_FRONT_AXLE, O_ACC_REAR_AXLE, O_PHI_ACC,
 O_TRAVEL_F, O_TRAVEL_R, O_STROKE, O_STROKE_VEL, O_DAMPER_F,
 O_TYRE_F, O_TYRE_R, O_DRIVE, O_COIL_W, O_DAMPER_W) = range(15)
NOUTPUT = 15
OUTPUT_NAMES = ("acc_saddle_ms2", "acc_bars_ms2", "acc_front_axle_ms2", "acc_rear_axle_ms2",
                "phi_acc_rads2", "travel_front_m", "travel_rear_m", "stroke_m", "stroke_vel_ms",
                "damper_force_n", "tyre_front_n", "tyre_rear_n", "drive", "coil_w", "damper_w")
