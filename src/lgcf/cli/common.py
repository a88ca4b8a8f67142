"""Helpers shared by CLI commands: loading a config, printing JSON."""

from __future__ import annotations

import json
import math
import sys

from ..params import FacilityParams, load_params


def add_config_option(parser) -> None:
    parser.add_argument("--config", metavar="FILE.toml", help="parameter file (keys override the paper's defaults)")


def params_from_args(args) -> FacilityParams:
    """The parameters named by ``--config``, else the paper's defaults."""
    return load_params(args.config) if getattr(args, "config", None) else FacilityParams()


def _clean(obj):
    """JSON-safe copy: NaN/inf become null, numpy scalars become floats."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, str):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def print_json(obj) -> None:
    json.dump(_clean(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")
