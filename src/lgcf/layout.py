"""The drive kernel's arrays: their order in its tuple and every column, each declared here once.

All arrays are float64 and C-contiguous and travel as one tuple in the order ``D_*`` (numba type
:data:`DRIVE_ARRAYS_TYPE`, built by :func:`lgcf.sim.drive_arrays.build_drive`); each holds one kind of thing and
its columns are the constants with its prefix, ``<PREFIX>_N`` their count. Roles:

* state (what the next tick needs): ``motor_state``, ``axis_state``, ``delay_line``, ``global_state``;
* diagnostics (written for logs and metrics, never read to advance the state): ``motor_diag``, ``axis_diag``;
* fault and external inputs (set by the caller between calls; the kernel writes only MI_ENABLE):
  ``motor_input``, ``axis_input``;
* scratch (rewritten every tick before it is read): ``scratch``, ``motor_scratch``;
* parameters and configuration: ``motor_params``, ``axis_params`` (the true plant's,
  :meth:`lgcf.params.FacilityParams.plant_params`), ``motor_nominal``, ``axis_nominal`` (the same layouts with
  the controllers' nominal values), ``config``. The control code (:mod:`lgcf.drive.tick`) reads only the
  nominal arrays, and of the plant arrays only MP_UDC (the drive measures its bus); the plant code
  (:mod:`lgcf.plant.tick`) and the sensors (:mod:`lgcf.sensors.axis`) read only the plant arrays. The
  controller columns (gains, limits, AP_FF_INERTIA) are the nominal's in both. The bus-sag and encoder-burst
  faults (:func:`lgcf.safety.faults.apply_drive_faults`) change MP_UDC and CF_SIG_THETA, CF_SIG_OMEGA;
* the planar bridge's (``bridge.model = "planar"``): ``wheels``, ``sides``, ``bridge``, ``bridge_state``, their
  layouts in :mod:`lgcf.plant.bridge` (no rows for rigid axes).

Rows: motors (crane motors first), kernel axes (one per axis, or with the planar bridge the crane's two end
trucks, rows 0 and 1, each with half its motors, then the trolley), ``delay_line[motor, slot]`` with
CF_DELAY + 1 slots.
"""

from __future__ import annotations

from numba import types

# positions of the arrays in the kernel's tuple (lgcf.sim.drive_arrays.DriveArrays.kernel_args)
D_MOTOR_STATE = 0  # motor_state[n_motors, MS_N]
D_AXIS_STATE = 1  # axis_state[n_axes, AS_N]
D_DELAY_LINE = 2  # delay_line[n_motors, CF_DELAY + 1, DL_N]
D_GLOBAL_STATE = 3  # global_state[GS_N]
D_MOTOR_DIAG = 4  # motor_diag[n_motors, MD_N]
D_AXIS_DIAG = 5  # axis_diag[n_axes, AD_N]
D_MOTOR_INPUT = 6  # motor_input[n_motors, MI_N]
D_AXIS_INPUT = 7  # axis_input[n_axes, AI_N]
D_SCRATCH = 8  # scratch[n_axes, SC_N]
D_MOTOR_PARAMS = 9  # motor_params[n_motors, MP_N], the true plant
D_AXIS_PARAMS = 10  # axis_params[n_axes, AP_N], the true plant
D_MOTOR_NOMINAL = 11  # motor_nominal[n_motors, MP_N], the controllers' nominal
D_AXIS_NOMINAL = 12  # axis_nominal[n_axes, AP_N], the controllers' nominal
D_CONFIG = 13  # config[CF_N]
D_MOTOR_SCRATCH = 14  # motor_scratch[n_motors, MC_N]
D_WHEELS = 15  # wheels[n_motors or 0, WH_N] (lgcf.plant.bridge)
D_SIDES = 16  # sides[n_axes or 0, SD_N] (lgcf.plant.bridge)
D_BRIDGE = 17  # bridge[BR_N] (lgcf.plant.bridge)
D_BRIDGE_STATE = 18  # bridge_state[BS_N] (lgcf.plant.bridge)
_F1, _F2, _F3 = (types.Array(types.float64, n, "C") for n in (1, 2, 3))
DRIVE_ARRAYS_TYPE = types.Tuple((_F2, _F2, _F3, _F1, _F2, _F2, _F2, _F2, _F2, _F2, _F2, _F2, _F2, _F1, _F2, _F2, _F2,
                                 _F1, _F1))

# motor_state[n_motors, MS_N]: each motor's state
MS_ID = 0  # true d current at the tick end (A)
MS_IQ = 1  # true q current at the tick end (A)
MS_INT_D = 2  # d current-PI integrator (V)
MS_INT_Q = 3  # q current-PI integrator (V)
MS_IQ_MEAS = 4  # the i_q the current loop last used (A)
MS_U_ALPHA_REF = 5  # stationary alpha voltage reference of the last tick (V)
MS_U_BETA_REF = 6  # stationary beta voltage reference of the last tick (V)
MS_N = 7

# axis_state[n_axes, AS_N]: each kernel axis's state
AS_OMEGA = 0  # motor-shaft speed (rad/s)
AS_THETA = 1  # shaft angle (rad)
AS_SPEED = 2  # axis speed (m/s)
AS_POS = 3  # axis position (m)
AS_SLIP = 4  # 1 while the wheels slip
AS_POS_MEAS = 5  # last magnetic-scale reading (m; a lost scale's: its encoders' odometry)
AS_OMEGA_FILT = 6  # filtered measured shaft speed (rad/s)
AS_INT_W = 7  # speed-PI integrator (A)
AS_I_FF = 8  # the feed-forward current after the speed filter (A)
AS_DOB = 9  # the speed loop's disturbance-observer state (N m)
AS_N = 10

# delay_line[n_motors, CF_DELAY + 1, DL_N]: sensor samples, slot GS_HEAD written this tick
DL_THETA_E = 0  # measured electrical angle (rad)
DL_OMEGA = 1  # measured shaft speed (rad/s)
DL_I_ALPHA = 2  # measured alpha current (A)
DL_I_BETA = 3  # measured beta current (A)
DL_N = 4

# global_state[GS_N]
GS_TICK = 0  # ticks done
GS_HEAD = 1  # delay-line slot the next tick writes
GS_SKEW_INT = 2  # the cross-coupled scheme's skew integral (m s)
GS_N = 3

# motor_diag[n_motors, MD_N]: per motor, for logs and metrics
MD_UD_REF = 0  # controller d voltage after the Eq. 7 limit (V)
MD_UQ_REF = 1  # controller q voltage after the Eq. 7 limit (V)
MD_U_ALPHA = 2  # period-mean applied alpha voltage (V)
MD_U_BETA = 3  # period-mean applied beta voltage (V)
MD_TORQUE = 4  # period-mean shaft torque (N m)
MD_P_ELEC = 5  # period-mean electrical input power 1.5 Re(u conj(i)) (W)
MD_I_PEAK = 6  # largest |i| at a tick end so far (A, Eq. 7)
MD_U_PEAK = 7  # largest period-mean applied |u| so far (V, Eq. 7)
MD_I2_INT = 8  # running integral of |i_dq|^2 at the tick ends (A^2 s): phase RMS over T = sqrt(MD_I2_INT / (2 T))
MD_N = 9

# axis_diag[n_axes, AD_N]: per kernel axis; P_bus, the power of the axis's DC bus, is the sum of its MD_P_ELEC
AD_ID_REF = 0  # d current reference of the axis's motors (A)
AD_IQ_REF = 1  # q current reference of the axis's motors (A)
AD_F_TRACTION = 2  # wheel/rail force (N)
AD_E_REGEN = 3  # running integral of max(-P_bus, 0) (J): the energy returned to the bus
AD_E_REGEN_RUN = 4  # the same since the bus last drew power (J)
AD_E_REGEN_RUN_PEAK = 5  # largest AD_E_REGEN_RUN so far (J): the energy of the longest braking
AD_P_REGEN_PEAK = 6  # largest -P_bus (W)
AD_I_BUS_PEAK = 7  # largest |P_bus| / U_dc (A): the DC-bus current
# P_bus over the BUS_WINDOWS moving windows (drive.bus_windows_s): window w's block of WIN_N columns (WIN_*)
# starts at AD_WIN + w WIN_N; a window is BUS_RING sub-blocks of CF_BUS_SUB_TICKS + w ticks each, its mean
# P_bus taken at every sub-block's end once BUS_RING sub-blocks have passed
BUS_WINDOWS = 2
BUS_RING = 10
WIN_SUM = 0  # int P_bus dt over the current sub-block so far (J)
WIN_TICKS = 1  # ticks in the current sub-block so far
WIN_HEAD = 2  # the ring slot the current sub-block goes into
WIN_FILLED = 3  # sub-blocks completed, up to BUS_RING
WIN_P_PEAK = 4  # largest -P_bus over the window (W): the windowed regenerated power
WIN_I_PEAK = 5  # largest |P_bus| / U_dc over the window (A): the windowed DC-bus current
WIN_TOTAL = 6  # the sum of the ring's slots (J), kept as slots enter and leave it
WIN_RING = 7  # BUS_RING slots: int P_bus dt over each of the last BUS_RING sub-blocks (J)
WIN_N = WIN_RING + BUS_RING
AD_WIN = 8  # the first column of the windows' blocks; the named AD_ columns end here
AD_N = AD_WIN + BUS_WINDOWS * WIN_N

# motor_input[n_motors, MI_N]: faults, set by the caller
MI_TORQUE_SCALE = 0  # multiplies the torque the motor delivers (1: nominal; below: unequal sharing)
MI_ENABLE = 1  # 1 running, 0 gates off (i = 0, no torque); the kernel sets 0 when the axis has no encoder left
MI_ENCODER_VALID = 2  # 1 working, 0 lost: angle and speed from the first working encoder of the axis
MI_N = 3

# axis_input[n_axes, AI_N]: external inputs and faults, set by the caller
AI_LOAD_TORQUE = 0  # external load torque summed over the axis's shafts, opposing positive speed (N m)
AI_ACCEL_REF = 1  # acceleration of the speed reference, the feed-forward's input (m/s^2)
AI_SCALE_VALID = 2  # 1 working, 0 lost: the reading then follows the axis's encoders
AI_N = 3

# scratch[n_axes, SC_N]: per kernel axis, rewritten every tick
SC_COS_THETA_E = 0  # cos of the true theta_e
SC_SIN_THETA_E = 1  # sin of the true theta_e
SC_COS_TURN = 2  # cos of the true omega_e T_d
SC_SIN_TURN = 3  # sin of the true omega_e T_d
SC_COS_TURN_FILT = 4  # cos of the filtered measured omega_e T_d
SC_SIN_TURN_FILT = 5  # sin of the filtered measured omega_e T_d
SC_COS_ADVANCE = 6  # cos of the voltage-angle advance
SC_SIN_ADVANCE = 7  # sin of the voltage-angle advance
SC_ID_REF = 8  # d current reference (A)
SC_IQ_REF = 9  # q current reference (A)
SC_TORQUE = 10  # summed shaft torque of the axis's motors (N m)
SC_N = 11

# motor_scratch[n_motors, MC_N]: each motor's true shaft of the tick (its axis's with rigid shafts, its own
# wheel's with the planar bridge), rewritten every tick
MC_COS_THETA_E = 0  # cos of the true theta_e
MC_SIN_THETA_E = 1  # sin of the true theta_e
MC_COS_TURN = 2  # cos of the true omega_e T_d
MC_SIN_TURN = 3  # sin of the true omega_e T_d
MC_THETA = 4  # true shaft angle (rad)
MC_OMEGA = 5  # true shaft speed (rad/s)
MC_N = 6

# motor_params[n_motors, MP_N] (the plant's) and motor_nominal (the controllers')
MP_R = 0  # stator resistance (ohm)
MP_L = 1  # inductance (H)
MP_PSI = 2  # magnet flux (Wb)
MP_PN = 3  # pole pairs
MP_KT = 4  # torque constant (N m/A)
MP_IMAX = 5  # current limit sqrt(2) I_N (A)
MP_UDC = 6  # DC-bus voltage (V)
MP_KP_I = 7  # current-PI proportional gain (V/A)
MP_KI_I = 8  # current-PI integral gain (V/(A s))
MP_AXIS = 9  # row of the motor's kernel axis
MP_DECAY = 10  # e^{-R T_d / L}
MP_IQ_MAX = 11  # the speed PI's i_q* limit (A): T_out / k_t of Eq. 10 ("eq10"), CF_I_MARGIN MP_IMAX ("current")
MP_N = 12

# axis_params[n_axes, AP_N] (the plant's) and axis_nominal (the controllers')
AP_MASS = 0  # mass (kg; a planar end truck: the load its wheels carry over g, the cable's pull included)
AP_K = 1  # r_g / r_w (rad/m)
AP_MU = 2  # rolling friction coefficient
AP_G = 3  # gravity (m/s^2)
AP_V_SMOOTH = 4  # friction smoothing speed (m/s)
AP_ADH_SCALE = 5  # adhesion scale
AP_J_TOT = 6  # summed rotor inertia (kg m^2)
AP_B_TOT = 7  # summed rotor damping (N m s/rad)
AP_FIRST = 8  # first motor row of the axis
AP_COUNT = 9  # its motors: rows AP_FIRST .. AP_FIRST + AP_COUNT - 1
AP_PN = 10  # pole pairs, common to the axis's coupled motors
AP_KP_W = 11  # speed-PI proportional gain (A s/rad)
AP_KI_W = 12  # speed-PI integral gain (A/rad)
AP_FF_INERTIA = 13  # (m + J_tot k^2) / k (N m per m/s^2): the summed shaft torque that accelerates the axis
AP_POSITION_AXIS = 14  # the position axis (index in the run's axes) the kernel axis belongs to
AP_BUS_COUNT = 15  # motors on the DC bus that starts at the axis's first motor (0: counted with the previous row)
AP_N = 16

# config[CF_N]
CF_DRIVE_PERIOD_S = 0  # drive period T_d (s)
CF_PWM = 1  # 0 average, 1 switching (an index of lgcf.choices.PWM_MODES)
CF_DEAD_TIME = 2  # inverter dead time (s)
CF_FW = 3  # 1 field weakening on
CF_U_MARGIN = 4  # voltage margin of field weakening
CF_I_MARGIN = 5  # current-limit margin
CF_ENC_COUNT = 6  # angle of one encoder count (rad)
CF_SIG_THETA = 7  # encoder angle noise (rad)
CF_SIG_OMEGA = 8  # encoder speed noise (rad/s)
CF_SIG_I = 9  # current-sensor noise (A)
CF_SIG_X = 10  # magnetic-scale noise (m)
CF_SCALE_EVERY = 11  # ticks between magnetic-scale samples
CF_DELAY = 12  # sensor delay (ticks)
CF_SPEED_FILTER = 13  # speed low-pass coefficient 1 - e^{-omega_f T_d}
CF_ACCEL_FF = 14  # 1: the speed PI gets the feed-forward current (lgcf.drive.tick.feedforward_current)
CF_SPEED_DELAYED = 15  # 1: the speed loop reads the encoder speed CF_DELAY ticks late; 0: this tick's (Sec. 2.1)
CF_SYNC = 16  # the planar bridge's scheme, an index of lgcf.params.schema.SYNC_SCHEMES
CF_KP_SKEW = 17  # speed-reference skew coupling, proportional (1/s)
CF_KI_SKEW = 18  # speed-reference skew coupling, integral (1/s^2)
CF_DOB = 19  # 1: the speed loops' disturbance observer on
CF_DOB_BW = 20  # its bandwidth (rad/s)
CF_DOB_GAIN = 21  # 1 - e^{-w_q T_d}
CF_SPAN = 22  # nominal rail span (m)
CF_TROLLEY_MASS = 23  # nominal trolley mass (kg)
CF_KP_SKEW_I = 24  # current-level skew coupling, proportional (A/m)
CF_KD_SKEW_I = 25  # current-level skew coupling, derivative (A s/m)
CF_BUS_SUB_TICKS = 26  # ticks per sub-block of the first moving window of P_bus (AD_WIN); window w's at + w
CF_BUS_SUB_TICKS_1 = 27  # the same of the second (BUS_WINDOWS = 2)
CF_N = 28
