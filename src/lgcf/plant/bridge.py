"""Planar crane bridge and per-wheel drive trains (beyond the paper's single body; docs/skew.md).

The bridge is a rigid body on two rails a span L apart (left rail at y = -L/2, right at +L/2). Its two end
trucks sit at x_left, x_right; the mean x_c = (x_left + x_right) / 2 is the crane position, the skew
e = x_left - x_right (m) gives the yaw angle psi = e / L (small angles). The trolley (mass m_t, pulled down by
the cable force F_c) rides on the bridge at y, a fraction eta = 1/2 + y / L of the span from the left rail,
and moves with it along X at x_t = (1 - eta) x_left + eta x_right. The kinetic energy

    T = 1/2 m_b x_c'^2 + 1/2 I psi'^2 + 1/2 m_t x_t'^2

gives the mass matrix of (x_left, x_right) (:func:`bridge_mass_matrix`; the slow change of eta is treated as
a parameter, its d/dt M terms, of order e eta' / L, are left out)

    M_ll = m_b/4 + I/L^2 + m_t (1 - eta)^2,  M_rr = m_b/4 + I/L^2 + m_t eta^2,
    M_lr = m_b/4 - I/L^2 + m_t eta (1 - eta).

Vertical loads (:func:`rail_loads_n`, statics): each rail carries half the bridge's weight and its lever
share of the trolley's weight plus the cable force, N_left = m_b g / 2 + (1 - eta)(m_t g + F_c); each of an
end truck's wheels carries an equal part. The trolley is a one-degree-of-freedom body on its own wheels,
each carrying an equal part of m_t g + F_c.

Every motor drives its own wheel through its own gearbox: its shaft speed omega_w and the side's speed v
are one while the wheel rolls (omega_w = k_w v with k_w = r_g / r_w,w of the wheel's true radius); each
wheel's traction is bounded by its own adhesion limit (Eq. 8-9 per wheel: F_adh,w = s mu_j(v) N_w, s the
rail's, a patch's and the drive's adhesion scales) and its rolling resistance follows its load,
F_r,w = mu s_mu N_w tanh(v / v_s). Stick/slip per wheel in the Karnopp manner (:func:`wheels_step`): with
the rolling wheels' shafts joined to their sides (their J_w k_w^2 added to the side's mass, their torques
k_w (T_w - T_load,w - B_w k_w v) applied) and the slipping wheels' forces fixed at +/- F_adh,w, the
accelerations a solve M' a = Q; a rolling wheel whose needed force k_w (T_w - T_load,w - B_w k_w v) - J_w
k_w^2 a_side exceeds its limit starts to slip (the worst first, then re-solved); a slipping wheel rolls
again when its slip speed omega_w / k_w - v changes sign. Explicit Euler at the drive period.

Guide flanges (:func:`flange_force_n`): an end truck yawed by psi displaces its wheels' flanges laterally
by psi b / 2 (b the end truck's wheelbase); past the clearance c they press on the rail with the lateral
force k_f delta + c_f delta' (delta = |psi| b / 2 - c > 0, never pulling), a couple of moment 2 b F_lat
per end truck pair, i.e. the generalised force -sign(e) 2 b F_lat / L on the skew coordinate: +F on the
left end truck, -F on the right. Contact begins at |e| = e_c = 2 c L / b.

Arrays (float64; built by :mod:`lgcf.sim.drive_arrays`, part of the drive kernel's tuple, :mod:`lgcf.layout`):
``wheels[n_motors, WH_N]`` one row per motor and its wheel, ``sides[n_sides, SD_N]``, ``bridge[BR_N]``
(parameters), ``bridge_state[BS_N]``; their columns below, one comment each.
"""

from __future__ import annotations

import math

from ..jit import kernel
from .drivetrain import adhesion_coefficient_jit

# wheels[n_motors, WH_N]: parameters, state, per-tick values and diagnostics of each motor's wheel
WH_K = 0  # k_w = r_g / r_w,w of the wheel's true radius (rad/m)
WH_J = 1  # rotor inertia (kg m^2)
WH_B = 2  # damping (N m s/rad)
WH_SIDE = 3  # row of ``sides``
WH_RAIL = 4  # 0 left, 1 right, -1 a trolley wheel
WH_LOAD_SHARE = 5  # the wheel's share of its rail's or its body's load
WH_OMEGA = 6  # shaft speed (rad/s)
WH_THETA = 7  # shaft angle (rad)
WH_SLIP = 8  # 1 while slipping
WH_DIR = 9  # the slipping wheel's force sign
WH_TORQUE = 10  # shaft torque of the tick (N m)
WH_LOAD_TORQUE = 11  # external load at the shaft (N m)
WH_NORMAL = 12  # normal load (N)
WH_F_ADH = 13  # adhesion limit (N)
WH_F_ROLL = 14  # rolling resistance (N)
WH_FORCE = 15  # traction (N), the output
WH_SLIP_TIME_S = 16  # time spent slipping (s)
WH_SLIP_PEAK_MPS = 17  # largest |slip speed| (m/s)
WH_ADH_SCALE = 18  # the wheel's adhesion scale, set by faults
WH_FAULT_DIAMETER_M = 19  # a fault's diameter change (m; 0 none)
WH_COS_E = 20  # cos p theta, the motor's electrical angle, carried forward by each tick's rotation
WH_SIN_E = 21  # sin p theta
WH_N = 22

# sides[n_sides, SD_N]: one row per kernel axis
SD_POS = 0  # position (m)
SD_SPEED = 1  # speed (m/s)
SD_RAIL = 2  # 0 left, 1 right, -1 a one-sided body
SD_N = 3

# bridge[BR_N]: parameters
BR_SPAN = 0  # rail span L (m)
BR_MASS = 1  # the bridge's own mass (kg)
BR_YAW_INERTIA = 2  # yaw inertia I (kg m^2)
BR_TROLLEY_MASS = 3  # trolley mass (kg)
BR_CABLE = 4  # cable force (N)
BR_G = 5  # gravity (m/s^2)
BR_WHEELBASE = 6  # end-truck wheelbase b (m)
BR_CLEARANCE = 7  # flange clearance c (m)
BR_K_FLANGE = 8  # flange stiffness (N/m)
BR_C_FLANGE = 9  # flange damping (N s/m)
BR_PATCH_RAIL = 10  # rail of the low-adhesion patch (-1 none, 0, 1)
BR_PATCH_FROM = 11  # the patch's start (m)
BR_PATCH_TO = 12  # the patch's end (m)
BR_PATCH_ADH = 13  # the patch's adhesion scale
BR_PATCH_MU = 14  # the patch's rolling-friction scale
BR_V_SMOOTH = 15  # friction smoothing speed (m/s)
BR_ADH_SCALE = 16  # the drive's adhesion scale
BR_ADH_LEFT = 17  # left rail's adhesion scale
BR_ADH_RIGHT = 18  # right rail's adhesion scale
BR_MU_LEFT = 19  # left rail's rolling-friction scale
BR_MU_RIGHT = 20  # right rail's rolling-friction scale
BR_MU = 21  # rolling friction coefficient of the crane
BR_MU_TROLLEY = 22  # rolling friction coefficient of the trolley
BR_N = 23

# bridge_state[BS_N]
BS_IN_CONTACT = 0  # 1 while a flange presses
BS_CONTACTS = 1  # contact onsets
BS_CONTACT_TIME_S = 2  # time in contact (s)
BS_SKEW_PEAK_M = 3  # largest |e| (m)
BS_FLANGE_FORCE_PEAK_N = 4  # largest lateral flange force (N)
BS_FLANGE_WORK_J = 5  # work of the flange forces (J: what they dissipate)
BS_N = 6


def rail_span_m(params) -> float:
    """Distance between the crane's rails (m): the field's width (2 trolley.travel_m) plus the clearance."""
    return 2.0 * params.trolley.travel_m + params.bridge.span_clearance_m


@kernel(error_model="numpy", inline="always")
def trolley_fraction(trolley_y_m, span_m):
    """eta = 1/2 + y / L, clipped to [0, 1]: the trolley's place across the span from the left rail."""
    return min(1.0, max(0.0, 0.5 + trolley_y_m / span_m))


@kernel(error_model="numpy", inline="always")
def rail_loads_n(eta, bridge):
    """Vertical loads (N) on the left and right rail: m_b g / 2 + (1 - eta, eta)(m_t g + F_c)."""
    half = 0.5 * bridge[BR_MASS] * bridge[BR_G]
    carried = bridge[BR_TROLLEY_MASS] * bridge[BR_G] + bridge[BR_CABLE]
    return half + (1.0 - eta) * carried, half + eta * carried


@kernel(error_model="numpy", inline="always")
def bridge_mass_matrix(eta, bridge):
    """(M_ll, M_lr, M_rr) of the end-truck coordinates (kg), module docstring."""
    quarter = 0.25 * bridge[BR_MASS]
    yaw = bridge[BR_YAW_INERTIA] / (bridge[BR_SPAN] * bridge[BR_SPAN])
    m_t = bridge[BR_TROLLEY_MASS]
    return (quarter + yaw + m_t * (1.0 - eta) ** 2, quarter - yaw + m_t * eta * (1.0 - eta),
            quarter + yaw + m_t * eta * eta)


@kernel(error_model="numpy", inline="always")
def flange_force_n(skew_m, skew_rate_mps, bridge):
    """(generalised force on the skew coordinate (N, + on the left end truck), lateral flange force (N)) of the
    guide-flange contact; both 0 inside the clearance."""
    ratio = 0.5 * bridge[BR_WHEELBASE] / bridge[BR_SPAN]  # lateral flange displacement per m of skew
    delta = ratio * abs(skew_m) - bridge[BR_CLEARANCE]
    if delta <= 0.0:
        return 0.0, 0.0
    direction = 1.0 if skew_m > 0.0 else -1.0
    lateral = max(0.0, bridge[BR_K_FLANGE] * delta + bridge[BR_C_FLANGE] * ratio * skew_rate_mps * direction)
    return -direction * 4.0 * ratio * lateral, lateral


@kernel(error_model="numpy", inline="always")
def in_patch(rail, x_m, bridge):
    """True if a wheel of ``rail`` at ``x_m`` is on the rail patch."""
    return rail == bridge[BR_PATCH_RAIL] and x_m >= bridge[BR_PATCH_FROM] and x_m <= bridge[BR_PATCH_TO]


@kernel(error_model="numpy", inline="always")
def wheel_limits(wheels, sides, bridge, trolley_y_m):
    """Per wheel: normal load, adhesion limit (Eq. 8-9 with its own load) and rolling resistance at its
    side's speed and place (the trolley at ``trolley_y_m``)."""
    eta = trolley_fraction(trolley_y_m, bridge[BR_SPAN])
    n_left, n_right = rail_loads_n(eta, bridge)
    body = bridge[BR_TROLLEY_MASS] * bridge[BR_G] + bridge[BR_CABLE]
    last, mu_j, rolling = -1, 0.0, 0.0
    for w in range(wheels.shape[0]):
        s = int(wheels[w, WH_SIDE])
        rail = wheels[w, WH_RAIL]
        if s != last:  # a side's wheels are consecutive rows: its speed's functions once per side
            v = sides[s, SD_SPEED]
            last, mu_j, rolling = s, adhesion_coefficient_jit(v), math.tanh(v / bridge[BR_V_SMOOTH])
        adh = bridge[BR_ADH_SCALE] * wheels[w, WH_ADH_SCALE]
        if rail == 0.0:
            load, adh, mu = n_left, adh * bridge[BR_ADH_LEFT], bridge[BR_MU] * bridge[BR_MU_LEFT]
        elif rail == 1.0:
            load, adh, mu = n_right, adh * bridge[BR_ADH_RIGHT], bridge[BR_MU] * bridge[BR_MU_RIGHT]
        else:
            load, mu = body, bridge[BR_MU_TROLLEY]
        if rail >= 0.0 and in_patch(rail, sides[s, SD_POS], bridge):
            adh *= bridge[BR_PATCH_ADH]
            mu *= bridge[BR_PATCH_MU]
        normal = wheels[w, WH_LOAD_SHARE] * load
        wheels[w, WH_NORMAL] = normal
        wheels[w, WH_F_ADH] = adh * mu_j * normal
        wheels[w, WH_F_ROLL] = mu * normal * rolling


@kernel(error_model="numpy", inline="always")
def rolling_force(w, wheels, v, a):
    """Traction (N) that keeps wheel w rolling with its side at speed v (m/s) and acceleration a (m/s^2)."""
    k = wheels[w, WH_K]
    drive = k * (wheels[w, WH_TORQUE] - wheels[w, WH_LOAD_TORQUE] - wheels[w, WH_B] * k * v)
    return drive - wheels[w, WH_J] * k * k * a


@kernel(error_model="numpy", inline="always")
def side_accelerations(wheels, sides, s0, n_s, m00, m01, m11, q0, q1):
    """Accelerations (m/s^2) of sides s0 (and s0 + 1 if ``n_s`` = 2) with mass matrix [[m00, m01], [m01, m11]]
    and external generalised forces q0, q1 (N), the rolling wheels joined, the slipping ones at +/- F_adh."""
    a00, a01, a11, b0, b1 = m00, m01, m11, q0, q1
    for w in range(wheels.shape[0]):
        j = int(wheels[w, WH_SIDE]) - s0
        if j < 0 or j >= n_s:
            continue
        k = wheels[w, WH_K]
        v = sides[s0 + j, SD_SPEED]
        if wheels[w, WH_SLIP] == 0.0:
            f = k * (wheels[w, WH_TORQUE] - wheels[w, WH_LOAD_TORQUE] - wheels[w, WH_B] * k * v)
            inertia = wheels[w, WH_J] * k * k
        else:
            f = wheels[w, WH_DIR] * wheels[w, WH_F_ADH]
            inertia = 0.0
        f -= wheels[w, WH_F_ROLL]
        if j == 0:
            a00 += inertia
            b0 += f
        else:
            a11 += inertia
            b1 += f
    if n_s == 1:
        return b0 / a00, 0.0
    det = a00 * a11 - a01 * a01
    return (a11 * b0 - a01 * b1) / det, (a00 * b1 - a01 * b0) / det


@kernel(error_model="numpy", inline="always")
def wheels_step(wheels, sides, s0, n_s, m00, m01, m11, q0, q1, h_s):
    """Advance the body of sides s0 .. s0 + n_s - 1 and its wheels by ``h_s`` (module docstring: per-wheel
    Karnopp stick/slip); WH_TORQUE, WH_LOAD_TORQUE, WH_F_ADH and WH_F_ROLL must be set."""
    a0, a1 = side_accelerations(wheels, sides, s0, n_s, m00, m01, m11, q0, q1)
    for _ in range(wheels.shape[0]):
        worst, excess = -1, 0.0
        for w in range(wheels.shape[0]):
            j = int(wheels[w, WH_SIDE]) - s0
            if j < 0 or j >= n_s or wheels[w, WH_SLIP] != 0.0:
                continue
            f = rolling_force(w, wheels, sides[s0 + j, SD_SPEED], a0 if j == 0 else a1)
            if abs(f) - wheels[w, WH_F_ADH] > excess:
                worst, excess = w, abs(f) - wheels[w, WH_F_ADH]
                wheels[w, WH_DIR] = 1.0 if f > 0.0 else -1.0
        if worst < 0:
            break
        wheels[worst, WH_SLIP] = 1.0
        a0, a1 = side_accelerations(wheels, sides, s0, n_s, m00, m01, m11, q0, q1)
    for w in range(wheels.shape[0]):
        j = int(wheels[w, WH_SIDE]) - s0
        if j < 0 or j >= n_s:
            continue
        s = s0 + j
        a = a0 if j == 0 else a1
        k = wheels[w, WH_K]
        v, v_new = sides[s, SD_SPEED], sides[s, SD_SPEED] + h_s * a
        omega = wheels[w, WH_OMEGA]
        wheels[w, WH_THETA] += omega * h_s
        if wheels[w, WH_SLIP] == 0.0:
            wheels[w, WH_FORCE] = rolling_force(w, wheels, v, a)
            wheels[w, WH_OMEGA] = k * v_new
            continue
        f = wheels[w, WH_DIR] * wheels[w, WH_F_ADH]
        wheels[w, WH_FORCE] = f
        omega_new = omega + h_s * (wheels[w, WH_TORQUE] - wheels[w, WH_LOAD_TORQUE] - wheels[w, WH_B] * omega
                                   - f / k) / wheels[w, WH_J]
        slip_new = omega_new / k - v_new
        wheels[w, WH_SLIP_TIME_S] += h_s
        wheels[w, WH_SLIP_PEAK_MPS] = max(wheels[w, WH_SLIP_PEAK_MPS], abs(slip_new))
        if slip_new * wheels[w, WH_DIR] <= 0.0:  # the slip speed changed sign: it rolls again
            wheels[w, WH_SLIP] = 0.0
            omega_new = k * v_new
        wheels[w, WH_OMEGA] = omega_new
    for j in range(n_s):
        s = s0 + j
        a = a0 if j == 0 else a1
        v_new = sides[s, SD_SPEED] + h_s * a
        sides[s, SD_POS] += 0.5 * (sides[s, SD_SPEED] + v_new) * h_s
        sides[s, SD_SPEED] = v_new


@kernel(error_model="numpy", inline="always")
def bridge_step(wheels, sides, bridge, bridge_state, s0, trolley_y_m, h_s):
    """Advance the bridge (sides s0 = left, s0 + 1 = right) with the trolley at ``trolley_y_m`` (m) by
    ``h_s``: wheel limits, flange contact, per-wheel stick/slip; records the skew and contact figures."""
    eta = trolley_fraction(trolley_y_m, bridge[BR_SPAN])
    m00, m01, m11 = bridge_mass_matrix(eta, bridge)
    skew = sides[s0, SD_POS] - sides[s0 + 1, SD_POS]
    skew_rate = sides[s0, SD_SPEED] - sides[s0 + 1, SD_SPEED]
    q, lateral = flange_force_n(skew, skew_rate, bridge)
    if lateral > 0.0:
        if bridge_state[BS_IN_CONTACT] == 0.0:
            bridge_state[BS_CONTACTS] += 1.0
        bridge_state[BS_IN_CONTACT] = 1.0
        bridge_state[BS_CONTACT_TIME_S] += h_s
        bridge_state[BS_FLANGE_FORCE_PEAK_N] = max(bridge_state[BS_FLANGE_FORCE_PEAK_N], lateral)
        bridge_state[BS_FLANGE_WORK_J] += q * skew_rate * h_s
    else:
        bridge_state[BS_IN_CONTACT] = 0.0
    bridge_state[BS_SKEW_PEAK_M] = max(bridge_state[BS_SKEW_PEAK_M], abs(skew))
    wheels_step(wheels, sides, s0, 2, m00, m01, m11, q, -q, h_s)
