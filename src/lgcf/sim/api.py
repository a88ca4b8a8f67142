"""Python entry point: ``simulate(path, controller, ...)`` -> :class:`SimulationResult`."""

from __future__ import annotations

import lgcf

from ..analysis.metrics import summarize
from ..errors import LgcfError
from ..params import AXES, FacilityParams
from ..paths import DesiredPath, load_path
from ..position.registry import make_controller
from .kinematic import simulate_kinematic
from .results import SimulationResult

FIDELITIES = ("kinematic",)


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
    signals = simulate_kinematic(desired, controllers, params, seed)
    meta = {
        "path": desired.name,
        "controller": controller,
        "fidelity": fidelity,
        "seed": seed,
        "lgcf_version": lgcf.__version__,
        "params": params.to_dict(),
    }
    return SimulationResult(signals, meta, summarize(signals, params))
