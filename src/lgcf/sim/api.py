"""Python entry point: ``simulate(path, controller, ...)`` -> :class:`SimulationResult`."""

from __future__ import annotations

import numpy as np

import lgcf

from ..analysis.metrics import drive_limits_summary, summarize
from ..errors import LgcfError
from ..params import AXES, FacilityParams
from ..paths import DesiredPath, load_path
from ..position.registry import make_controller
from ..sensors.vision import measure
from .closed_loop import run_closed_loop
from .kinematic import run_kinematic
from .results import SimulationResult

FIDELITIES = ("kinematic", "drive")


def reference(desired, params: FacilityParams, seed: int):
    """Time base t_k = k Ts over the path, the rover's true (X, Y) and the reference the position loop
    sees at each t_k: the newest delayed vision sample (Sec. 4.1). Arrays (n,), (n, 2), (n, 2)."""
    Ts = params.position_loop.Ts
    t = np.arange(int(np.floor(desired.duration_s / Ts + 1e-9)) + 1) * Ts
    x, y, _, _ = desired.at(t)
    vision = measure(desired, params.sensors, seed)
    return t, np.column_stack([x, y]), np.column_stack(vision.latest(t))


def to_signals(t, rover, ref, logs) -> dict:
    """Named signals (SI units in the names) of a run from the engine's logs."""
    sig = {"t_s": t, "rover_x_m": rover[:, 0], "rover_y_m": rover[:, 1], "vision_x_m": ref[:, 0],
           "vision_y_m": ref[:, 1]}
    for a, name in enumerate(AXES):
        sig[f"{name}_position_m"] = logs["pos"][:, a]
        sig[f"{name}_speed_mps"] = logs["speed"][:, a]
        sig[f"{name}_speed_cmd_mps"] = logs["cmd"][:, a]
        sig[f"{name}_error_m"] = logs["pos"][:, a] - rover[:, a]
    sig["error_m"] = np.hypot(sig["crane_error_m"], sig["trolley_error_m"])
    if "current" in logs:
        for m, name in enumerate(logs["motor_axis"]):
            sig[f"motor{m}_{name}_current_a"] = logs["current"][:, m]
    return sig


def check_run_args(fidelity: str, seed) -> None:
    """Refuse an unknown fidelity or a seed that is not an integer >= 0."""
    if fidelity not in FIDELITIES:
        raise LgcfError(f"fidelity = {fidelity!r}: must be one of {', '.join(FIDELITIES)}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise LgcfError(f"seed = {seed!r}: must be an integer >= 0")


def simulate(
    path: str | int | DesiredPath = 1,
    controller: str = "pi",
    fidelity: str = "kinematic",
    params: FacilityParams | None = None,
    seed: int = 0,
) -> SimulationResult:
    """Simulate both axes following ``path`` (1-4, a CSV file name, or a DesiredPath) with the named
    position controller on every axis; ``seed`` drives the path noise and every sensor."""
    params = params or FacilityParams()
    check_run_args(fidelity, seed)
    desired = path if isinstance(path, DesiredPath) else load_path(str(path), seed=seed, params=params)
    controllers = {axis: make_controller(controller, params, axis) for axis in AXES}
    t, rover, ref = reference(desired, params, seed)
    x0 = rover[0]
    if fidelity == "kinematic":
        logs = run_kinematic(params, controllers, ref, x0, seed)
    else:
        logs = run_closed_loop(params, controllers, ref, x0, seed)
    signals = to_signals(t, rover, ref, logs)
    meta = {
        "path": desired.name,
        "controller": controller,
        "fidelity": fidelity,
        "seed": seed,
        "lgcf_version": lgcf.__version__,
        "params": params.to_dict(),
    }
    metrics = summarize(signals, params)
    if fidelity == "drive":
        drive = drive_limits_summary(logs["motor_current_peak_a"], logs["motor_voltage_peak_v"], logs["motor_axis"],
                                     params)
        metrics.update(drive, constraint_violations=metrics["constraint_violations"] + drive["eq7_violations"])
    return SimulationResult(signals, meta, metrics)
