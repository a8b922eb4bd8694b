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

# Packed realism configuration (simulator.config.SimConfig.pack), one float64 vector.
C_WIND_ON = 0
C_W20 = 1
"""Mean wind speed at 20 ft (6 m) [m/s]."""
C_WIND_COS = 2
C_WIND_SIN = 3
"""cos and sin of the NED heading the mean wind blows towards."""
C_Z0_FT = 4
C_TURB_ON = 5
C_TURB_MIN_H_FT = 6
C_TURB_MAX_H_FT = 7
C_AIRSPEED_OFFSET = 8
C_SENS_ON = 9
C_ATT_DECIM = 10
C_ATT_DECAY = 11
C_ATT_SIGMA = 12
C_BARO_DECIM = 13
C_BARO_DECAY = 14
C_BARO_SIGMA = 15
C_ACC_SIGMA = 16
C_GYR_SIGMA = 17
C_GPS_DECIM = 18
C_GPS_DELAY = 19
C_GPS_CM_DECAY = 20
C_GPS_CM_DRIVE_H = 21
C_GPS_CM_DRIVE_V = 22
C_GPS_RX_SIGMA = 23
C_K1_XY = 24
C_K2_XY = 25
C_K3_XY = 26
C_K1_Z = 27
C_K2_Z = 28
C_K3_Z = 29
C_BAT_ON = 30
C_BAT_CAPACITY_AS = 31
C_BAT_FULL_V = 32
C_BAT_EMPTY_V = 33
C_BAT_R = 34
C_BAT_HOVER_I = 35
C_BAT_HOVER_F = 36
C_BAT_IDLE_I = 37
C_COLL_ON = 38
C_COLL_DIST = 39
C_VEH_RADIUS = 40
C_TOUCHDOWN_MAX_SPEED = 41
CFG_SIZE = 42

# Sensor and estimator state, one row per vehicle: (N, SENS_SIZE), NED.
S_ATT_ERR = 0
"""3 values: Gauss-Markov errors of roll, pitch, yaw [rad]."""
S_ATT_EST = 3
"""3 values: orientation estimate, held between 50 Hz samples [rad]."""
S_BARO_ERR = 6
S_BARO_H = 7
"""Barometric height reading [m, up], held between samples."""
S_ACC = 8
"""3 values: accelerometer reading, body [m/s²]."""
S_GYR = 11
"""3 values: gyroscope reading, body [rad/s]."""
S_GPS_PEND = 14
"""3 values: GPS fix measured at the last tick, not yet delivered (NED) [m]."""
S_GPS_PEND_T = 17
S_GPS_OUT = 18
"""3 values: last delivered GPS fix (NED) [m]."""
S_GPS_OUT_T = 21
"""Time at which the delivered fix was measured [s]."""
S_GPS_COUNT = 22
"""Fixes delivered since reset."""
S_EST_BASE = 23
"""3 values: inertial position estimate before correction (NED) [m]."""
S_EST_CORR = 26
"""3 values: accumulated position correction (NED) [m]."""
S_EST_VEL = 29
"""3 values: velocity estimate (NED) [m/s]."""
S_EST_BIAS = 32
"""3 values: accelerometer correction (NED) [m/s²]."""
S_EST_ERR = 35
"""3 values: position error held since the last measurement (NED) [m]."""
S_EST_HIST = 38
"""3 values: uncorrected position estimate when the pending fix was measured [m]."""
S_PEND_VALID = 41
S_ROT = 42
"""9 values: body-to-NED rotation of the orientation estimate, row-major, refreshed
with the estimate (50 Hz) so that the 200 Hz estimator needs no trigonometry, and
carried between estimates by the gyroscope, every step (the autopilot's attitude runs
at its IMU's rate)."""
S_TRANSPORT = 51
"""3 values: ``omega x v`` of the true body rates and body velocity at the end of
the last step (body) [m/s²], the start of the next step's accelerometer average."""
S_ROT_MID = 54
"""9 values: the same rotation at the middle of the last step, row-major, with which
the estimator rotates that step's accelerometer reading."""
SENS_SIZE = 63

# Battery state, one row per vehicle: (N, BAT_SIZE).
B_SOC = 0
"""Remaining charge fraction, 0..1."""
B_V = 1
"""Terminal voltage under the present load [V]."""
B_I = 2
"""Current drawn [A]."""
BAT_SIZE = 3

# Event buffer: integer and float columns, one row per event.
EV_KIND = 0
EV_VEHICLE = 1
EV_OTHER = 2
EVI_SIZE = 3
EV_TIME = 0
EV_PN = 1
EV_PE = 2
EV_PD = 3
EV_SPEED = 4
EVF_SIZE = 5
KIND_CRASH_VEHICLE = 1
KIND_CRASH_OBSTACLE = 2
KIND_CRASH_GROUND = 3
KIND_BATTERY_DEPLETED = 4
