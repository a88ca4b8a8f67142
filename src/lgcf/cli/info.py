"""``lgcf info``: parameters and the quantities derived from them (Eq. 4-10)."""

from __future__ import annotations

from ..params import derived_quantities
from .common import add_config_option, params_from_args, print_json


def register(subparsers) -> None:
    p = subparsers.add_parser("info", help="print parameters and derived quantities")
    add_config_option(p)
    p.add_argument("--json", action="store_true", help="print JSON (keys like crane.a_max_mps2)")
    p.set_defaults(func=run)


def flat(tree: dict, prefix: str = "") -> dict:
    """{'a': {'b': 1}} -> {'a.b': 1}."""
    out = {}
    for k, v in tree.items():
        key = f"{prefix}{k}"
        out.update(flat(v, key + ".") if isinstance(v, dict) else {key: v})
    return out


def run(args) -> int:
    params = params_from_args(args)
    derived = flat(derived_quantities(params))
    if args.json:
        print_json({**derived, "parameters": params.to_dict()})
        return 0
    for key, value in flat(params.to_dict()).items():
        print(f"{key:45s} {value}")
    print()
    for key, value in derived.items():
        print(f"{key:45s} {value:.6g}")
    return 0
