"""``lgcf info``: every parameter with its value, unit and allowed range or values, and the quantities derived
from them (Eq. 4-10)."""

from __future__ import annotations

from ..params import derived_quantities
from .common import add_config_option, params_from_args, print_json


def register(subparsers) -> None:
    p = subparsers.add_parser("info", help="print parameters (value, unit, allowed) and derived quantities")
    add_config_option(p)
    p.add_argument("--json", action="store_true",
                   help="print JSON (derived keys like crane.a_max_mps2; parameters; fields: each parameter's "
                        "value, unit and allowed range or values)")
    p.set_defaults(func=run)


def flat(tree: dict, prefix: str = "") -> dict:
    """{'a': {'b': 1}} -> {'a.b': 1}."""
    out = {}
    for k, v in tree.items():
        key = f"{prefix}{k}"
        out.update(flat(v, key + ".") if isinstance(v, dict) else {key: v})
    return out


def run(args) -> int:
    from ..params.listing import parameter_fields

    params = params_from_args(args)
    derived = flat(derived_quantities(params))
    listing = parameter_fields(params)
    if args.json:
        print_json({**derived, "parameters": params.to_dict(), "fields": listing})
        return 0
    width = max(map(len, listing)) + 2
    values = {key: str(entry["value"]) for key, entry in listing.items()}
    value_width = min(max(map(len, values.values())), 24) + 2
    unit_width = max(len(e["unit"]) for e in listing.values()) + 2
    print(f"{'parameter':{width}s}{'value':{value_width}s}{'unit':{unit_width}s}allowed")
    for key, entry in listing.items():
        print(f"{key:{width}s}{values[key]:{value_width}s}{entry['unit'] or '-':{unit_width}s}{entry['allowed']}")
    print()
    for key, value in derived.items():
        print(f"{key:{width}s}{value:.6g}")
    return 0
