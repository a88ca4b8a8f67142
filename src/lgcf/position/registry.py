"""Position controllers by name: ``make_controller(name, params, axis)`` for the simulation and the CLI."""

from __future__ import annotations

from ..errors import LgcfError
from ..params import FacilityParams
from .base import PositionController
from .empc import make_explicit_mpc
from .lqi import LQIController
from .mpc import make_online_mpc
from .pi import PIController
from .preview import make_preview_mpc


def _pi(params: FacilityParams, axis: str) -> PositionController:
    return PIController(params.axis(axis), params.position_loop.Ts, params.loop(axis).pi)


def _lqi(params: FacilityParams, axis: str) -> PositionController:
    return LQIController(params.axis(axis), params.position_loop.Ts, params.loop(axis).lqi)


def _mpc_preview(params: FacilityParams, axis: str) -> PositionController:
    return make_preview_mpc(params, axis, explicit=False)


CONTROLLERS = {"pi": _pi, "lqi": _lqi, "mpc": make_online_mpc, "empc": make_explicit_mpc,
               "empc-preview": make_preview_mpc, "mpc-preview": _mpc_preview}


def make_controller(name: str, params: FacilityParams, axis: str) -> PositionController:
    """A fresh controller ``name`` (one of :data:`CONTROLLERS`) for ``axis`` (crane or trolley)."""
    try:
        factory = CONTROLLERS[name]
    except KeyError:
        raise LgcfError(f"controller = {name!r}: must be one of {', '.join(CONTROLLERS)}") from None
    return factory(params, axis)
