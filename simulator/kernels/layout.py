"""Index constants of the packed arrays the kernels share with the Python side.

State row (S = 13 values, NED, the spec's order): position, ZYX Euler angles,
body-frame velocity, body rates, rotor thrust. Command row: the model's SI inputs.
Parameter vector: :meth:`simulator.params.PelicanParams.pack`, in this order.
"""

from __future__ import annotations

# State row, one per vehicle: (N, S).
PX, PY, PZ = 0, 1, 2
PHI, THETA, PSI = 3, 4, 5
U, V, W = 6, 7, 8
P, Q, R = 9, 10, 11
F = 12
STATE_SIZE = 13
ODE_SIZE = 12
"""The thrust is updated once per step before the ODE; the ODE carries 12 values."""

# Command row, one per vehicle: (N, 4), the spec's inputs in SI units.
CMD_PITCH, CMD_ROLL, CMD_THROTTLE, CMD_YAW_RATE = 0, 1, 2, 3
CMD_SIZE = 4

# Packed PelicanParams (simulator.params.PelicanParams.pack).
P_MASS = 0
P_G = 1
P_PITCH_LIM = 2
P_ROLL_LIM = 3
P_YAW_RATE_LIM = 4
P_VB_MIN = 5
P_VB_MAX = 6
P_ANGLE_PER_COUNT = 7
P_YAW_RATE_PER_COUNT = 8
P_TH_COUNTS = 9
P_KP0 = 10
P_KP1 = 11
P_KP2 = 12
P_KR0 = 13
P_KR1 = 14
P_RATE_LIM = 15
P_CTH0 = 16
P_CTH1 = 17
P_CTH2 = 18
P_TH_RELAX_BELOW = 19
P_TAU0 = 20
P_TAU1 = 21
P_CVB0 = 22
P_CVB1 = 23
P_KUV = 24
P_KW = 25
PARAM_SIZE = 26
