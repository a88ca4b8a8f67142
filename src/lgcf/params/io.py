"""TOML load/save of :class:`FacilityParams` (partial files override the defaults)."""

from __future__ import annotations

import os
from pathlib import Path

import tomli_w

from ..errors import LgcfError
from .schema import FacilityParams, ParameterError


def load_params(path: str | os.PathLike) -> FacilityParams:
    """Read a TOML file; keys not given keep the paper's defaults. Raises ParameterError naming the field."""
    from ..fileio import read_toml  # here: the parameters' classes import without numpy

    p = Path(path)
    try:
        data = read_toml(p)
    except LgcfError as exc:
        raise ParameterError(str(exc)) from None
    try:
        return FacilityParams.from_dict(data)
    except ParameterError as exc:
        raise ParameterError(f"{p}: {exc}") from None


def save_params(params: FacilityParams, path: str | os.PathLike) -> Path:
    """Write all parameters as TOML, atomically (temporary file, then rename)."""
    from ..fileio import atomic_write_text

    return atomic_write_text(path, tomli_w.dumps(params.to_dict()))
