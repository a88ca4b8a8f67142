"""Multi-rate, delay-aware fusion of vision, cable angle and rover telemetry (beyond the paper; docs/sensors.md).

Per axis, a Kalman filter of the rover with state s = [p, v, a, b_angle, b_accel, b_speed, y, y']: a
constant-acceleration rover driven by white jerk (PSD ``fusion.jerk_psd``), three biases as random walks
(the cable-angle bias in metres, b_angle = -L beta, and the telemetry's acceleration and speed biases) and
the cable's first mode y (its bow, driven by a: y'' + 2 zeta omega_1 y' + omega_1^2 (y - a) = 0), with

    vision       z = p + n                    (sigma_v, every 50 ms, one frame late)
    cable angle  z = p - L k_bow y + b_angle + n   (scale reading - L theta; k_bow the cable's bow per m/s^2)
    telemetry    z = a + b_accel + n,  z = v + b_speed + n   (time-stamped, 10-30 ms late, lossy)

Exact latency: every sample is processed at its sampling instant, in that order, among the samples that
have arrived. A committed filter runs ``max_age_s`` behind the control instant (every sample sampled before
then has arrived or is discarded as too old); at each control instant t_k a copy of it replays the samples
of the last ``max_age_s`` that have arrived by t_k (out-of-sequence arrivals included) and predicts to t_k.

Outliers: a sample whose innovation exceeds ``gate_sigma`` standard deviations is rejected (the telemetry
acceleration's gate is widened by the rover's largest acceleration change, 2 ``rover.max_accel_mps2``: a
step the rover makes is not an outlier). Disagreeing
sensors are excluded for the rest of the run (and reported), on three tests made on the committed filter:
a sensor rejected for ``reject_s`` in a row (a position sensor that is the only one left re-acquires
instead, as the vision-only estimator does), an angle reading repeated ``stuck_samples`` times (real
readings differ by their noise), and solution separation (:func:`fuse`): the estimate without a sensor
departs from the full one by more than ``separation_sigma`` sqrt(P_without - P_full) and the floors in
position, speed or acceleration for ``separation_s`` (compared on the committed filters, predicted to the
control instants); the output then continues on the filter without it. With two candidates (angle and
telemetry both on) the vision referees, for a separation alarm and for a sensor the full filter rejected:
the sensor excluded is the one whose removal leaves the filter nearest the vision-only one; the statistics
are then those of the filter the output continues on.

The filter takes its sensors as data (:class:`SensorSamples`, built by :mod:`lgcf.sim.rover_sensors`): each
sensor's channels (:class:`Channel`: its row of H, noise variance, period, gate, stuck test) and their samples;
a sensor with a position channel counts as a position sensor, the one marked ``referee`` (the vision) referees.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import LgcfError
from ..events import Event, EventKind
from ..jit import kernel_array, kernel_number
from ..params.schema import FacilityParams
from ..sampling import newest_age
from .fusion_filter import EPS_S, N_STATE, fusion_kernel

REFEREE_S = 0.5  # the vision's refereeing of solution separation compares the filters over this time (s)
# the least variance (m^2, or the state's unit squared) of a prior or a channel: a bias-free or noiseless
# sensor keeps the filter's matrices invertible
VARIANCE_FLOOR = 1e-12


class Channel(NamedTuple):
    """One measurement of a rover sensor as the filter models it: z = h s + n with var(n) = ``variance``
    (h over the state of the module docstring), one sample every ``period_s`` (s); ``gate_var`` the variance
    its gate admits beyond the innovation's; ``stuck``: ``fusion.stuck_samples`` equal raw readings in a row
    exclude the sensor."""

    h: np.ndarray
    variance: float
    period_s: float
    gate_var: float = 0.0
    stuck: bool = False


class SensorSamples(NamedTuple):
    """A rover sensor as :func:`fuse` takes it: its name, its channels (:class:`Channel`) and, per axis and
    channel, its samples (sampling time (s), arrival time (s; inf: lost), value (NaN: none), raw reading (NaN:
    none)); ``referee``: the sensor that referees solution separation (the vision)."""

    name: str
    channels: tuple
    samples: tuple
    referee: bool = False


class FusionEstimate(NamedTuple):
    """Both axes at the control instants: [p, v, a] (n, 2, 3); per-sensor statistics (dict) and the
    exclusion events (list of :class:`lgcf.events.Event`, SENSOR_EXCLUDED); the position's standard deviation
    (n, 2) (m) and, per sensor in the order given and axis, the age (n, n_sensors, 2) (s) of its newest sample
    the filter used (:func:`used_ages`; NaN once the sensor is excluded): what the supervisor's watchdog reads
    (:mod:`lgcf.safety.watchdog`)."""

    state: np.ndarray
    stats: dict
    events: list
    sigma_m: np.ndarray
    age_s: np.ndarray


class AxisSamples(NamedTuple):
    """One axis's samples for :func:`fusion_kernel`, sorted by sampling time, and its sensors' channels."""

    t_s: np.ndarray
    arrival_s: np.ndarray
    channel: np.ndarray
    z: np.ndarray
    raw: np.ndarray
    channels: tuple  # every sensor's channels (:class:`Channel`), in order
    sensor_of: np.ndarray  # the sensor of each channel
    position: np.ndarray  # per sensor: it has a position channel


def checked_sensor(sensor: SensorSamples) -> SensorSamples:
    """``sensor`` as the filter takes it, else an LgcfError (a ValueError) naming what is wrong: each channel's
    h of :data:`N_STATE` finite entries, a finite variance >= 0 and period > 0; per axis (two) one tuple per
    channel of four arrays of one length >= 1: finite sampling times, arrival times that are not NaN (inf:
    lost), values and raw readings (NaN: none)."""
    channels = tuple(c._replace(h=kernel_array(f"{sensor.name} channel {i} h", c.h, (N_STATE,)),
                                variance=kernel_number(f"{sensor.name} channel {i} variance", c.variance, 0.0),
                                period_s=kernel_number(f"{sensor.name} channel {i} period_s", c.period_s, 1e-300),
                                gate_var=kernel_number(f"{sensor.name} channel {i} gate_var", c.gate_var, 0.0))
                     for i, c in enumerate(sensor.channels))
    if len(sensor.samples) != 2 or any(len(per_axis) != len(channels) for per_axis in sensor.samples):
        raise LgcfError(f"{sensor.name} samples: must be per axis (2) one tuple per channel ({len(channels)})")
    samples = []
    for a, per_axis in enumerate(sensor.samples):
        checked = []
        for c, part in enumerate(per_axis):
            where = f"{sensor.name} samples[{a}][{c}]"
            if len(part) != 4:
                raise LgcfError(f"{where}: must be (sampling times, arrival times, values, raw readings)")
            t = kernel_array(f"{where} sampling times", part[0], (None,))
            checked.append((t, kernel_array(f"{where} arrival times", part[1], t.shape, "inf"),
                            kernel_array(f"{where} values", part[2], t.shape, "nan"),
                            kernel_array(f"{where} raw readings", part[3], t.shape, "nan")))
        samples.append(tuple(checked))
    return sensor._replace(channels=channels, samples=tuple(samples))


def axis_samples(axis: int, sensors: tuple) -> AxisSamples:
    """Merge the samples of ``sensors`` (:class:`SensorSamples`) into one axis's, channel after channel."""
    parts, channels, sensor_of = [], [], []
    for i, sensor in enumerate(sensors):
        for c, (t, arrival, z, raw) in zip(sensor.channels, sensor.samples[axis], strict=True):
            parts.append((t, arrival, len(channels), z, raw))
            channels.append(c)
            sensor_of.append(i)
    t = np.concatenate([p[0] for p in parts])
    order = np.argsort(t, kind="stable")
    cat = [np.concatenate([p[i] if i != 2 else np.full(len(p[0]), p[2]) for p in parts])[order] for i in range(5)]
    position = np.array([any(c.h[0] != 0.0 for c in s.channels) for s in sensors], dtype=np.bool_)
    return AxisSamples(cat[0].astype(float), cat[1].astype(float), cat[2].astype(np.int64), cat[3].astype(float),
                       cat[4].astype(float), tuple(channels), np.array(sensor_of, dtype=np.int64), position)


def model_arrays(params: FacilityParams):
    """(P0 (8, 8), q, qb (3,)) of the filter's state model from the sensors' parameters: the biases' prior
    and walks are the sensors' own specification."""
    L = params.rover.cable_height_m
    c, tl, f = params.cable_angle, params.telemetry, params.fusion
    P0 = np.zeros((N_STATE, N_STATE))
    P0[2, 2] = params.estimator.start_accel_sigma_mps2**2
    P0[3, 3] = (L * c.bias_rad) ** 2 + VARIANCE_FLOOR
    P0[4, 4] = tl.accel_bias_mps2**2 + VARIANCE_FLOOR
    P0[5, 5] = tl.speed_bias_mps**2 + VARIANCE_FLOOR
    qb = np.array([(L * c.bias_walk_rad_rts) ** 2, tl.accel_bias_walk_mps2_rts**2, tl.speed_bias_walk_mps_rts**2])
    return P0, f.jerk_psd, qb


def run_filter(t_ctrl, samples: AxisSamples, use, p0_m: float, params: FacilityParams, cable, replay=True):
    """:func:`fusion_kernel` on one axis with the sensors ``use`` (a bool per sensor) on; ``cable`` = (bow
    gain (rad s^2/m), first mode (rad/s)). The inputs are checked first (the kernel indexes by them)."""
    t_ctrl, p0_m = kernel_array("t_ctrl", t_ctrl, (None,)), kernel_number("p0_m", p0_m)
    n, n_channels, n_sensors = len(samples.t_s), len(samples.channels), len(samples.position)
    use = kernel_array("use", use, (n_sensors,), dtype=np.bool_)
    if (any(len(a) != n for a in (samples.arrival_s, samples.channel, samples.z, samples.raw))
            or len(samples.sensor_of) != n_channels
            or not np.all((samples.channel >= 0) & (samples.channel < n_channels))
            or not np.all((samples.sensor_of >= 0) & (samples.sensor_of < n_sensors))):
        raise LgcfError("fusion samples: arrays of unequal length, or a channel or sensor index out of range")
    P0, q, qb = model_arrays(params)
    omega = cable[1] if math.isfinite(cable[1]) else 1e3  # no bow: the mode's states are not observed
    f = params.fusion
    ch = samples.channels
    H = np.array([c.h for c in ch])
    R = np.array([c.variance for c in ch])
    reject_n = np.array([max(1, round(f.reject_s / c.period_s)) for c in ch], dtype=np.int64)
    s0 = np.zeros(N_STATE)
    s0[0] = p0_m
    return fusion_kernel(np.asarray(t_ctrl, dtype=float), samples.t_s, samples.arrival_s, samples.channel,
                         samples.z, samples.raw, H, R, samples.sensor_of,
                         np.array([c.stuck for c in ch], dtype=np.bool_), samples.position,
                         np.array(use, dtype=np.bool_), s0, P0, q, qb,
                         np.array([omega, params.rover.cable_damping_ratio]), f.max_age_s,
                         f.gate_sigma, reject_n, f.stuck_samples, replay, np.array([c.gate_var for c in ch]),
                         replay_capacity(samples.t_s, f.max_age_s))



def replay_capacity(t_s: np.ndarray, max_age_s: float) -> int:
    """Checkpoints the replay may hold: the most samples sampled within any ``max_age_s`` (and one)."""
    if len(t_s) == 0:
        return 1
    return int(np.max(np.searchsorted(t_s, t_s + max_age_s + 1e-6, side="right") - np.arange(len(t_s)))) + 1


def separation_alarm(full, full_var, sub, sub_var, params: FacilityParams, Ts: float) -> int:
    """First control step at which the estimate without a sensor (``sub``) has departed from the full one
    beyond the separation test for ``separation_s`` in a row (-1: never)."""
    f = params.fusion
    floors = np.array([f.separation_floor_m, f.separation_floor_mps, f.separation_floor_mps2])
    limit = f.separation_sigma * np.sqrt(np.maximum(sub_var - full_var, 0.0)) + floors
    beyond = np.any(np.abs(sub - full) > limit, axis=1)
    need = max(1, round(f.separation_s / Ts))
    run = np.convolve(beyond.astype(np.int64), np.ones(need, dtype=np.int64))[: len(beyond)]
    hits = np.flatnonzero(run >= need)
    return int(hits[0]) if hits.size else -1


def normalised_distance(est, est_var, ref, ref_var, k: int, Ts: float) -> float:
    """Mean over the last ``REFEREE_S`` before step k of the largest component of |est - ref| /
    sqrt(var_ref - var_est): how far a filter is from a reference filter using a subset of its sensors."""
    k0 = max(0, k - round(REFEREE_S / Ts))
    spread = np.maximum(ref_var[k0:k + 1] - est_var[k0:k + 1], VARIANCE_FLOOR)
    d = np.abs(est[k0:k + 1] - ref[k0:k + 1]) / np.sqrt(spread)
    return float(d.max(axis=1).mean())


def used_ages(t_ctrl: np.ndarray, samples: AxisSamples, used: np.ndarray, excluded_t: np.ndarray,
              max_age_s: float) -> np.ndarray:
    """Per control instant and sensor, the age (s) of the sensor's newest sample the committed filter has
    used (it decides on a sample ``max_age_s`` after its sampling; :func:`lgcf.sampling.newest_age`), NaN from
    the sensor's exclusion (``excluded_t``, s) on: (n, n_sensors)."""
    age = np.empty((len(t_ctrl), len(excluded_t)))
    for sen in range(len(excluded_t)):
        mine = used & (samples.sensor_of[samples.channel] == sen)
        age[:, sen] = newest_age(t_ctrl, samples.t_s[mine], samples.t_s[mine] + max_age_s - EPS_S)
        age[t_ctrl >= excluded_t[sen], sen] = np.nan
    return age


REASONS = {1: "rejected", 2: "stuck reading", 3: "solution separation"}


def fuse(t_ctrl: np.ndarray, sensors: tuple, start_m, params: FacilityParams, cable) -> FusionEstimate:
    """Both axes at the control instants from ``sensors`` (:class:`SensorSamples`), with solution separation
    against the filter without each sensor but the referee when another sensor remains; ``cable`` = (bow gain
    (rad s^2/m), first mode (rad/s)) of :mod:`lgcf.sensors.cable_angle`."""
    t_ctrl = kernel_array("t_ctrl", t_ctrl, (None,))
    start_m = kernel_array("start_m", start_m, (2,))
    cable = (kernel_number("bow gain", cable[0]), kernel_array("first mode", [cable[1]], (1,), "inf")[0])
    if not sensors:
        raise LgcfError("sensors: none, must be one or more")
    sensors = tuple(checked_sensor(s) for s in sensors)
    use = (True,) * len(sensors)
    referee = tuple(s.referee for s in sensors)
    Ts = float(t_ctrl[1] - t_ctrl[0]) if len(t_ctrl) > 1 else 1.0
    n = len(t_ctrl)
    state, sigma, age = np.empty((n, 2, 3)), np.empty((n, 2)), np.empty((n, len(sensors), 2))
    stats = {s.name: {"used": 0, "rejected": 0, "too_old": 0, "lost": 0, "excluded": []} for s in sensors}
    events = []
    for axis in range(2):
        samples = axis_samples(axis, sensors)
        out, var, full, full_var, excl_t, reason, counts, used = run_filter(t_ctrl, samples, use, start_m[axis],
                                                                             params, cable)
        out, var = out.copy(), var.copy()
        # solution separation on the committed filters (the subsets' replays run only for the one switched to)
        subs, alarms = {}, []  # sensor -> the committed filter without it; (alarm step, sensor, reason)
        for sen in range(len(sensors)):
            if not referee[sen] and sum(use) >= 2:
                without = tuple(u and i != sen for i, u in enumerate(use))
                subs[sen] = (without, *run_filter(t_ctrl, samples, without, start_m[axis], params, cable, False)[2:])
                k = separation_alarm(full, full_var, subs[sen][1], subs[sen][2], params, Ts)
                if k >= 0 and t_ctrl[k] < excl_t[sen]:
                    alarms.append((k, sen, 3))
        if len(subs) > 1:  # with two candidates a rejection is an alarm too: which sensor disagrees is refereed
            alarms += [(int(np.searchsorted(t_ctrl, excl_t[c])), c, 1) for c in subs
                       if reason[c] == 1 and excl_t[c] <= t_ctrl[-1]]
        if alarms:
            k, sen, why = min(alarms)
            if len(subs) > 1 and any(referee):  # the vision referees: removing the faulty sensor leaves the filter
                ref, ref_var = run_filter(t_ctrl, samples, referee, start_m[axis], params, cable, False)[2:4]
                chosen = min(subs, key=lambda c: normalised_distance(subs[c][1], subs[c][2], ref, ref_var, k, Ts))
                why, sen = (why if chosen == sen else 3), chosen
            without, _, _, sub_t, sub_reason, counts, sub_used = subs[sen]
            switched = run_filter(t_ctrl, samples, without, start_m[axis], params, cable)
            out[k:], var[k:] = switched[0][k:], switched[1][k:]
            used = np.where(samples.t_s + params.fusion.max_age_s >= t_ctrl[k], sub_used, used)
            later = excl_t > (t_ctrl[k - 1] if k > 0 else -np.inf)  # from t_k on: the filter without the sensor
            excl_t[later], reason[later] = sub_t[later], sub_reason[later]
            excl_t[sen], reason[sen] = t_ctrl[k], why
        state[:, axis] = out
        sigma[:, axis] = np.sqrt(var[:, 0])
        age[:, :, axis] = used_ages(t_ctrl, samples, used, excl_t, params.fusion.max_age_s)
        for sen, name in enumerate(stats):
            st = stats[name]
            st["used"] += int(counts[sen, 0])
            st["rejected"] += int(counts[sen, 1])
            st["too_old"] += int(counts[sen, 2])
            st["lost"] += int(counts[sen, 3])
            if np.isfinite(excl_t[sen]):
                axis_name = ("crane", "trolley")[axis]
                st["excluded"].append({"axis": axis_name, "t_s": float(excl_t[sen]), "reason": REASONS[reason[sen]]})
                events.append(Event(float(excl_t[sen]), EventKind.SENSOR_EXCLUDED,
                                    reason=f"{name} ({axis_name}): {REASONS[reason[sen]]}"))
    return FusionEstimate(state, stats, sorted(events, key=lambda e: e.t_s), sigma, age)
