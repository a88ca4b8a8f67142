"""Every parameter with its value, unit and what it may be (range or allowed values), from the fields'
declarations (:mod:`lgcf.fields`): what ``lgcf info`` lists and ``lgcf info --json`` gives as ``fields``."""

from __future__ import annotations

import math
from dataclasses import fields

from ..fields import range_text
from .base import Params

# the fields declared by their own check rather than by lgcf.fields, with what they allow
UNDECLARED = {"plant": "a table of parameter keys with the true plant's values where it departs from the nominal "
                       "(each key's own range; docs/mismatch.md)"}


def allowed_text(m: dict) -> str:
    """What a declaration allows, as the checker words it (``a number in (0, inf) m``, ``one of a, b``); a
    bound set by a sibling field is named by it."""
    if "choices" in m:
        return "one of " + ", ".join(map(str, m["choices"]))
    if m.get("flag"):
        return "true or false"
    if "lo" not in m:
        return ""
    text = range_text(m, m.get("lo_field"), m.get("hi_field"))
    return f"{m['length']} numbers, each {text}" if m.get("vector") else text


def _bound(x):
    return None if isinstance(x, float) and math.isinf(x) else x


def parameter_fields(params: Params, prefix: str = "") -> dict[str, dict]:
    """{dotted key: {"value", "unit", "allowed" (text), and "lo"/"hi" (None for an open infinite end,
    "lo_field"/"hi_field" where a sibling bounds it) or "choices"}} of every parameter of ``params``."""
    out = {}
    for f in fields(params):
        value, m, key = getattr(params, f.name), f.metadata, f"{prefix}{f.name}"
        if isinstance(value, Params):
            out.update(parameter_fields(value, f"{key}."))
            continue
        entry = {"value": list(value) if isinstance(value, tuple) else value, "unit": m.get("unit", ""),
                 "allowed": allowed_text(m) or UNDECLARED.get(f.name, "")}
        if "choices" in m:
            entry["choices"] = list(m["choices"])
        elif "lo" in m:
            entry.update(lo=_bound(m["lo"]), hi=_bound(m["hi"]), lo_open=bool(m.get("lo_open")),
                         hi_open=bool(m.get("hi_open")), integer=bool(m.get("integer")))
            entry.update({k: m[k] for k in ("lo_field", "hi_field") if m.get(k)})
        out[key] = entry
    return out
