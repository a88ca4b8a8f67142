"""Position controllers by name, each a record of what it is (:class:`ControllerSpec`):
``make_controller(name, params, axis)`` for the simulation, the studies and the CLI.

A controller's module is imported when one is made, not with the registry, so the names and capabilities
are known without numba (the command line lists them).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..choices import Registry
from ..errors import LgcfError
from ..params import FacilityParams

if TYPE_CHECKING:
    from .base import PositionController


@dataclass(frozen=True)
class ControllerSpec:
    """A registered position controller and its capabilities.

    ``factory(params, axis)`` builds it for axis ``crane`` or ``trolley``; ``preview``: it tracks the rover
    estimator's predicted state (the reference row's speed and acceleration), so it takes the rover's sensors
    beyond the vision; ``explicit_law``: it evaluates an explicit law (its ``law``, built offline and cached);
    ``compiled_step``: it has a step kernel the compiled engine runs; ``studies``: the studies it belongs to
    (``"reproduce"``: the reproduction's default set; ``"paper-law"``: the paper's explicit MPC of Fig. 8 and
    Eq. 20; ``"beyond-the-paper"``: the reproduction's controller on the fusion estimator); ``paper_rank``:
    its place in the paper's ranking (1 the best; 0 not compared by the paper); ``preview_variant``: the
    controller that runs this one's law on the previewed reference (the assumptions table's vision-estimate
    and told-future conditions)."""

    name: str
    factory: Callable[[FacilityParams, str], PositionController]
    preview: bool = False
    explicit_law: bool = False
    compiled_step: bool = False
    studies: frozenset = frozenset()
    paper_rank: int = 0
    preview_variant: str = ""


CONTROLLERS: Registry = Registry("controller")
register = CONTROLLERS.register


def controller_spec(name: str) -> ControllerSpec:
    """The record of controller ``name``; one error line naming the allowed ones otherwise."""
    try:
        return CONTROLLERS[name]
    except (KeyError, TypeError):
        raise LgcfError(f"controller = {name!r}: must be one of {', '.join(CONTROLLERS)}") from None


def controllers_with(**capabilities) -> tuple[str, ...]:
    """The names, in registry order, of the controllers whose fields equal ``capabilities``
    (``controllers_with(explicit_law=True)``); ``study="x"``: those with ``x`` in their studies."""
    study = capabilities.pop("study", None)
    return tuple(name for name, spec in CONTROLLERS.items()
                 if (study is None or study in spec.studies)
                 and all(getattr(spec, key) == value for key, value in capabilities.items()))


def paper_ranking() -> tuple[str, ...]:
    """The controllers the paper compares, its best first."""
    return tuple(sorted((n for n, s in CONTROLLERS.items() if s.paper_rank), key=lambda n: CONTROLLERS[n].paper_rank))


def make_controller(name: str, params: FacilityParams, axis: str) -> PositionController:
    """A fresh controller ``name`` (one of :data:`CONTROLLERS`) for ``axis`` (crane or trolley)."""
    return controller_spec(name).factory(params, axis)


def _pi(params: FacilityParams, axis: str) -> PositionController:
    from .pi import PIController

    return PIController(params.axis(axis), params.position_loop.Ts, params.loop(axis).pi)


def _lqi(params: FacilityParams, axis: str) -> PositionController:
    from .lqi import LQIController

    return LQIController(params.axis(axis), params.position_loop.Ts, params.loop(axis).lqi)


def _mpc(params: FacilityParams, axis: str) -> PositionController:
    from .mpc import make_online_mpc

    return make_online_mpc(params, axis)


def _empc(params: FacilityParams, axis: str) -> PositionController:
    from .empc import make_explicit_mpc

    return make_explicit_mpc(params, axis)


def _empc_preview(params: FacilityParams, axis: str) -> PositionController:
    from .preview import make_preview_mpc

    return make_preview_mpc(params, axis)


def _mpc_preview(params: FacilityParams, axis: str) -> PositionController:
    from .preview import make_preview_mpc

    return make_preview_mpc(params, axis, explicit=False)


REPRODUCE = frozenset({"reproduce"})
for _spec in (
    ControllerSpec("pi", _pi, compiled_step=True, studies=REPRODUCE, paper_rank=3),
    ControllerSpec("lqi", _lqi, compiled_step=True, studies=REPRODUCE, paper_rank=2),
    ControllerSpec("mpc", _mpc, preview_variant="mpc-preview"),
    ControllerSpec("empc", _empc, explicit_law=True, compiled_step=True,
                   studies=REPRODUCE | {"paper-law"}, paper_rank=1, preview_variant="empc-preview"),
    ControllerSpec("empc-preview", _empc_preview, preview=True, explicit_law=True, compiled_step=True,
                   studies=REPRODUCE | {"beyond-the-paper"}),
    ControllerSpec("mpc-preview", _mpc_preview, preview=True),
):
    register(_spec)
