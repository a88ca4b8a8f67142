"""Position controllers by name: ``make_controller(name, params, axis)`` for the simulation and the CLI.

A controller's module is imported when one is made, not with the registry, so the names are known without
numba (the command line lists them).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import LgcfError
from ..params import FacilityParams

if TYPE_CHECKING:
    from .base import PositionController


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


CONTROLLERS = {"pi": _pi, "lqi": _lqi, "mpc": _mpc, "empc": _empc, "empc-preview": _empc_preview,
               "mpc-preview": _mpc_preview}


def make_controller(name: str, params: FacilityParams, axis: str) -> PositionController:
    """A fresh controller ``name`` (one of :data:`CONTROLLERS`) for ``axis`` (crane or trolley)."""
    try:
        factory = CONTROLLERS[name]
    except KeyError:
        raise LgcfError(f"controller = {name!r}: must be one of {', '.join(CONTROLLERS)}") from None
    return factory(params, axis)
