"""Feasibility: is the preview MPC's remaining error the controller's, the estimator's or the facility's?

Four studies, each worst over paths and seeds (vision noise sigma, drive fidelity unless said):

1. Weight grid of the preview MPC at kinematic fidelity (an ideal speed loop) with the paper's acceleration
   limits: the best worst-case max dP any setting of (q_output, q_speed, r_input) reaches.
2. An oracle estimator that is told the true times of the rover's acceleration jumps (the segment
   boundaries of the path's plan), not their sizes: a Kalman filter of the constant-acceleration model whose
   acceleration variance grows by jump_sigma^2 at those instants only. If knowing *when* does not help, the
   jump-hypothesis bank is not what limits the tracking.
3. An asymmetric-risk lead: a lag costs more than a lead where the drives' margin is small (they brake with
   rolling friction's help), so the reference is shifted along the rover's motion by a fraction c of the
   minimax offset between the peaks of 4. for a step to +1 and to -1 m/s^2 (tau = 0.3 s, margins of the
   drives forward, 1.2 m/s^2 braking), trading typical error for the worst case.
4. The detection bound: after a step Da of the rover's acceleration, an axis that responds at tau with the
   acceleration margin m (its limit minus the rover's) peaks at e = Da tau^2 / 2 (1 + Da / m). For e <= e_max
   the step must be detected by tau_max; the frames taken by tau_max - delay carry a deviation of norm
   ||Da t_i^2 / 2||, i.e. a matched-filter signal-to-noise ratio d' against sigma even with the rover's state
   known exactly; the two-sided error rate of the best test at that d' is Phi(-d'/2) per decision.

Run: python examples/feasibility_study.py [--seeds N] [--paths 1 2 3 4] [--sigma 0.01] [--workers W] [--grid small]
"""

import itertools
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from scipy.stats import norm
from tracking_study import study_parser  # the sibling script (examples/ is on sys.path when run)

from lgcf.analysis.metrics import summarize
from lgcf.controller.unit import ControllerUnit
from lgcf.estimation.rover import RoverEstimate, ca_model, estimate_vision, jerk_psd_for, predict_to
from lgcf.params import FacilityParams, with_values
from lgcf.params.derived import drive_accel_limit_mps2
from lgcf.paths import load_path
from lgcf.paths.builtin import PLANS
from lgcf.sim.api import prepare_run, simulate, to_signals
from lgcf.sim.closed_loop import run_closed_loop
from lgcf.sim.kinematic import run_kinematic
from lgcf.sim.rover_sensors import faulted_vision, unfrozen
from lgcf.studies.reproduce import rover_offset_m

GRIDS = {"full": {"q_output": (300.0, 1000.0, 3000.0), "q_speed": (0.3, 10.0, 30.0, 100.0),
                  "r_input": (0.01, 0.08, 0.5)},
         "small": {"q_output": (1000.0,), "q_speed": (3.0, 10.0), "r_input": (0.08,)}}
ORACLE_JUMP_SIGMA = 1.5  # m/s^2: the largest jumps of paths 1-4 are 2 m/s^2
LEAD_TAU_S, LEAD_BRAKE_MARGIN_MPS2 = 0.3, 1.2
LEAD_FRACTIONS = (0.25, 0.5)


def oracle_states(z, T, noise_m, p0_m, jump_times_s, est):
    """Filtered [p, v, a] per frame of a CA Kalman filter told the jump instants (module docstring, 2)."""
    q, sigma = jerk_psd_for(noise_m, est)
    F, Q = ca_model(T, q)
    s, P = np.array([p0_m, 0.0, 0.0]), np.diag([0.0, 0.0, est.start_accel_sigma_mps2**2])
    out = np.empty((len(z), 3))
    for j, zj in enumerate(z):
        if j > 0:
            s, P = F @ s, F @ P @ F.T + Q
            for t_jump in jump_times_s:
                if (j - 1) * T < t_jump <= j * T:
                    d = np.array([(j * T - t_jump) ** 2 / 2, j * T - t_jump, 1.0])
                    P = P + ORACLE_JUMP_SIGMA**2 * np.outer(d, d)
        if np.isfinite(zj):
            K = P[:, 0] / (P[0, 0] + sigma**2)
            s, P = s + K * (zj - s[0]), P - np.outer(K, P[0])
        out[j] = s
    return out


def oracle_estimator(jump_times_s):
    """A drop-in for :func:`lgcf.estimation.rover.estimate_vision` that knows the jump instants."""
    def estimate(t_s, vision, start_m, params):
        state = np.empty((len(t_s), 2, 3))
        for axis, (z, p0) in enumerate(zip((vision.x_m, vision.y_m), start_m, strict=True)):
            frames = oracle_states(np.asarray(z, float), vision.period_s, params.sensors.vision_noise_m, p0,
                                   jump_times_s, params.estimator)
            state[:, axis] = predict_to(t_s, vision.t_s, frames, vision.delay_samples, p0)
        unwatched = np.full((len(t_s), 2), np.nan)  # an oracle: no covariance, no stream for the watchdog
        return RoverEstimate(state, np.zeros(2, dtype=np.int64), unwatched, unwatched)
    return estimate


def peak_after_step(step_mps2, margin_mps2, tau_s=LEAD_TAU_S):
    """Peak lag (m) of an axis that responds tau after a step of the rover's acceleration (docstring, 4)."""
    return 0.5 * step_mps2 * tau_s**2 * (1 + step_mps2 / margin_mps2)


def leading_estimator(fraction, params):
    """lgcf's estimator with the reference led along the rover's motion (module docstring, 3)."""
    forward = [drive_accel_limit_mps2(params.axis(n), params.drive, params.gravity_mps2) - params.rover.max_accel_mps2
               for n in ("crane", "trolley")]

    def estimate(t_s, vision, start_m, p):
        est = estimate_vision(t_s, vision, start_m, p)
        state = est.state.copy()
        for axis, m_f in enumerate(forward):
            v, a = state[:, axis, 1], state[:, axis, 2]
            along = np.where(np.abs(v) > 0.2, np.sign(v), 0.0)
            a_s = np.clip(a * along, -1.0, 1.0)
            state[:, axis, 0] += fraction * along * 0.5 * (
                peak_after_step(1.0 - a_s, m_f) - peak_after_step(1.0 + a_s, LEAD_BRAKE_MARGIN_MPS2))
        return est._replace(state=state)
    return estimate


def counterfactual_signals(path, fidelity, params, seed, estimator):
    """The preview MPC's run with its reference from ``estimator`` (an oracle, computed from the run's vision
    frames before the loop and given to the controller unit as a table): the run's signals."""
    desired = load_path(path, seed=seed, params=params)
    run = prepare_run(desired, params, "empc-preview", seed)
    est = estimator(run.t_s, unfrozen(faulted_vision(desired, params, seed)), tuple(run.rover_m[0]), params)
    n = len(run.t_s)
    unit = ControllerUnit(params, "empc-preview", run.rover_m[0], run.x0_m, "table",
                          (est.state, np.full((n, 2), np.nan), np.zeros((n, 0, 2))), ())
    engine = run_kinematic if fidelity == "kinematic" else run_closed_loop
    return to_signals(run.t_s, run.rover_m, engine(params, unit, run.packets, n, run.x0_m, seed))


def run(job):
    path, fidelity, overrides, seed, oracle = job
    params = with_values(FacilityParams(), overrides)
    if not oracle:
        signals = simulate(path, "empc-preview", fidelity, params, seed).signals
    else:
        estimator = (oracle_estimator(np.cumsum([s.duration_s for s in PLANS[int(path)].segments]))
                     if oracle == "jumps" else leading_estimator(oracle, params))
        signals = counterfactual_signals(path, fidelity, params, seed, estimator)
    metrics = summarize(signals, params.plant_params())
    return metrics["max_error_m"], metrics["rms_error_m"], rover_offset_m(signals)


def worst(pool, paths, seeds, fidelity, overrides, oracle=None):
    """Worst max dP, RMS dP and estimation floor over paths x seeds; ``oracle``: None (lgcf's estimator),
    "jumps" (told the jump instants) or a lead fraction."""
    res = list(pool.map(run, [(p, fidelity, overrides, s, oracle) for p in paths for s in seeds]))
    return tuple(max(r[i] for r in res) for i in range(3))


def detection_bound(e_max_m, accel_step_mps2, margin_mps2, sigma_m, period_s=0.05, delay_s=0.05):
    """(tau_max, d', error rate) of the detection bound (module docstring, 4), with the frames at the phase
    most favourable to detection (the newest usable one taken exactly tau_max - delay after the step)."""
    tau = math.sqrt(2 * e_max_m / (accel_step_mps2 * (1 + accel_step_mps2 / margin_mps2)))
    t = np.arange(tau - delay_s, 0.0, -period_s)
    d = float(np.linalg.norm(accel_step_mps2 * t**2 / 2) / sigma_m) if len(t) else 0.0
    return tau, d, float(norm.cdf(-d / 2))


def main() -> None:
    ap = study_parser(__doc__.splitlines()[0])
    ap.add_argument("--grid", choices=sorted(GRIDS), default="full")
    args = ap.parse_args()
    noise = {"sensors.vision_noise_m": args.sigma}
    seeds = range(args.seeds)
    print(f"sigma = {args.sigma} m, paths {' '.join(args.paths)}, seeds 0..{args.seeds - 1}; worst max / RMS dP, "
          "estimation floor (m)")
    with ProcessPoolExecutor(args.workers) as pool:
        grid = GRIDS[args.grid]
        print("\n1. preview weights at kinematic fidelity, the paper's acceleration limits")
        results = []
        for values in itertools.product(*grid.values()):
            w = dict(zip(grid, values, strict=True))
            over = {**noise, **{f"position_loop.{a}.preview.{k}": v for a in ("crane", "trolley")
                                for k, v in w.items()}}
            results.append((worst(pool, args.paths, seeds, "kinematic", over), w))
        for (mx, rms, _), w in sorted(results, key=lambda r: r[0][0])[:5]:
            print(f"   {mx:.4f} / {rms:.4f}  {w}")
        print(f"   ({len(results)} settings; default q_output 1000, q_speed 10, r_input 0.08)")
        print("\n2. estimator told the jump instants (oracle) against lgcf's")
        for fidelity in ("drive", "kinematic"):
            for label, oracle in (("lgcf", None), ("oracle", "jumps")):
                mx, rms, floor = worst(pool, args.paths, seeds, fidelity, noise, oracle)
                print(f"   {fidelity:>9} {label:>6}: {mx:.4f} / {rms:.4f}, floor {floor:.4f}")
        print("\n3. asymmetric-risk lead, drive fidelity (fraction c of the minimax offset; 0 = lgcf)")
        for c in LEAD_FRACTIONS:
            mx, rms, _ = worst(pool, args.paths, seeds, "drive", noise, c)
            print(f"   c = {c:.2f}: {mx:.4f} / {rms:.4f}")
    p = FacilityParams()
    print("\n4. detection bound for a 1 m/s^2 step of the rover's acceleration (max dP <= e_max)")
    print(f"   {'axis':>8} {'limit':>5} {'margin':>6} {'sigma':>7} {'e_max':>6} {'tau_max':>8} {'d_prime':>8} "
          f"{'error':>6}")
    for name in ("crane", "trolley"):
        ax = p.axis(name)
        drive = drive_accel_limit_mps2(ax, p.drive, p.gravity_mps2)
        for label, a_axis in (("paper", ax.accel_limit_mps2), ("drive", drive)):
            margin = a_axis - p.rover.max_accel_mps2
            for sigma, e_max in ((0.01, 0.10), (0.0033, 0.05)):
                tau, d, err = detection_bound(e_max, 1.0, margin, sigma)
                print(f"   {name:>8} {label:>5} {margin:6.3f} {sigma:7.4f} {e_max:6.2f} {tau:8.3f} {d:8.2f} {err:6.3f}")


if __name__ == "__main__":
    main()
