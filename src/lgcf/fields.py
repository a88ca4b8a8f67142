"""Field declarations and the one checker of every input lgcf reads: parameters, sweep scenarios, faults.

A dataclass field is declared with :func:`num` (a number in a range, with its unit; an integer with
``integer=True``; a bound may name a sibling field, ``hi_field="prediction_horizon"``), :func:`vec` (a list
of such numbers), :func:`choice` (one of some values), :func:`flag` (true or false) or :func:`sub` (a nested
table). :func:`check` checks one value against its declaration (a field's metadata, :func:`declared` gives a
dataclass's by name; :func:`within` narrows one to bounds known only at run time), :func:`check_fields` every
field of an instance, :func:`check_keys` the keys of an input table. Every error is one line
``<field> = <value>: <what is wrong>, must be <what is allowed>``.
"""

from __future__ import annotations

import math
import sys
from dataclasses import MISSING, field, fields, is_dataclass

from .errors import LgcfError
from .limits import MAX_RUNS

INF = math.inf
FLOAT_MAX = sys.float_info.max


class FieldError(LgcfError):
    """A field has the wrong type, is not finite, is out of range, is not one of its values, or is unknown."""


def num(default, lo=-INF, hi=INF, *, unit="", lo_open=False, hi_open=False, integer=False, lo_field=None,
        hi_field=None, field_open=False, optional=False):
    """A numeric field with an allowed range ``lo <= x <= hi`` (open ends where flagged); ``lo_field`` /
    ``hi_field`` name a sibling field that bounds it too (closed, open with ``field_open``); ``optional``: None
    is allowed too (not set: its owner derives the value)."""
    meta = {"lo": lo, "hi": hi, "unit": unit, "lo_open": lo_open, "hi_open": hi_open, "integer": integer,
            "lo_field": lo_field, "hi_field": hi_field, "field_open": field_open, "optional": optional}
    return field(default=default, metadata=meta)


def vec(default, lo=-INF, hi=INF, *, unit="", length=None):
    """A tuple-of-floats field; every entry must lie in ``[lo, hi]``."""
    meta = {"lo": lo, "hi": hi, "unit": unit, "vector": True, "length": length or len(default)}
    return field(default=tuple(default), metadata=meta)


def choice(default, choices):
    """A field restricted to ``choices``; ``default`` may be ``dataclasses.MISSING`` (a required field). A dict
    (a registry) is kept as it is, so that a name registered later is a choice too."""
    return field(default=default, metadata={"choices": choices if isinstance(choices, dict) else tuple(choices)})


def flag(default: bool):
    """A true/false field."""
    return field(default=default, metadata={"flag": True})


def sub(factory):
    """A nested table (a dataclass instance)."""
    return field(default_factory=factory, metadata={"table": True})


def within(m, lo: float, hi: float, why: str = "") -> dict:
    """The declaration ``m`` narrowed to ``[lo, hi]``, bounds known only at run time (written to 4 significant
    digits), ``why`` they are so said after the range."""
    lo, hi = max(m["lo"], lo), min(m["hi"], hi)
    return {**m, "lo": lo, "hi": hi, "lo_open": m.get("lo_open") and lo == m["lo"],
            "hi_open": m.get("hi_open") and hi == m["hi"], "bounds_text": (f"{lo:.4g}", f"{hi:.4g}"), "why": why}


def declared(cls) -> dict:
    """The declarations of the dataclass ``cls``'s declared fields by name (what :func:`check` takes)."""
    return {f.name: f.metadata for f in fields(cls) if f.metadata}


def range_text(m, lo_text: str | None = None, hi_text: str | None = None) -> str:
    """What a numeric declaration allows, e.g. ``a number in (0, inf) m``; a sibling field's text may replace
    a bound (``lo_text``, ``hi_text``)."""
    lo, hi = m.get("bounds_text") or (_number_text(m["lo"]), _number_text(m["hi"]))
    lo_open = m.get("field_open") if lo_text else m.get("lo_open") or m["lo"] == -INF
    hi_open = m.get("field_open") if hi_text else m.get("hi_open") or m["hi"] == INF
    left, right = "(" if lo_open else "[", ")" if hi_open else "]"
    kind = "an integer" if m.get("integer") else "a number"
    unit = f" {m['unit']}" if m.get("unit") else ""
    why = f" ({m['why']})" if m.get("why") else ""
    return f"{kind} in {left}{lo_text or lo}, {hi_text or hi}{right}{unit}{why}"


def _number_text(x) -> str:
    """``x`` as Python writes it, or a float in %g form where that is shorter and exact (1e+06, not
    1000000.0)."""
    if isinstance(x, int):
        return str(x)
    short = f"{x:g}"
    return short if len(short) < len(repr(x)) and float(short) == x else repr(x)


def shown(value) -> str:
    """``value`` as an error line shows it: its repr, cut after 20 characters when longer than 40."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}... ({len(text)} characters)"


def _check_scalar(name: str, value, m, error):
    integer = m.get("integer", False)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise error(f"{name} = {shown(value)}: wrong type, must be {range_text(m)}")
    if isinstance(value, float) and integer and not value.is_integer():
        raise error(f"{name} = {shown(value)}: must be {range_text(m)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise error(f"{name} = {shown(value)}: not finite, must be {range_text(m)}")
    # an int beyond a float's range stays an int (it is out of every finite range)
    value = int(value) if integer or abs(value) > FLOAT_MAX else float(value)
    lo, hi = m["lo"], m["hi"]
    below = value <= lo if m.get("lo_open") else value < lo
    above = value >= hi if m.get("hi_open") else value > hi
    if below or above:
        raise error(f"{name} = {shown(value)}: out of range, must be {range_text(m)}")
    return value


def check(name: str, value, m, error=FieldError):
    """``value`` checked against the declaration ``m`` (a field's metadata) and normalised (ints/floats, tuples);
    an error names ``name``."""
    if "choices" in m:
        if value not in m["choices"]:
            raise error(f"{name} = {value!r}: must be one of {', '.join(map(str, m['choices']))}")
        return value
    if m.get("flag"):
        if not isinstance(value, bool):
            raise error(f"{name} = {value!r}: must be true or false")
        return value
    if m.get("table"):
        if not is_dataclass(value) or isinstance(value, type):
            raise error(f"{name} = {value!r}: must be a table of parameters")
        return value
    if m.get("vector"):
        if not isinstance(value, list | tuple) or len(value) != m["length"]:
            raise error(f"{name} = {value!r}: must be a list of {m['length']} numbers")
        return tuple(_check_scalar(f"{name}[{i}]", v, m, error) for i, v in enumerate(value))
    if "lo" in m:
        return None if value is None and m.get("optional") else _check_scalar(name, value, m, error)
    return value


def check_fields(obj, prefix: str = "", error=FieldError) -> None:
    """Check (and normalise in place, frozen-safe) every declared field of the dataclass instance ``obj``,
    then the bounds that name sibling fields; errors name ``prefix`` + the field."""
    declared = [f for f in fields(obj) if f.metadata]
    for f in declared:
        object.__setattr__(obj, f.name, check(f"{prefix}{f.name}", getattr(obj, f.name), f.metadata, error))
    for f in declared:
        m, value = f.metadata, getattr(obj, f.name)
        for side in ("lo", "hi"):
            other = m.get(f"{side}_field")
            if other is None:
                continue
            bound = getattr(obj, other)
            if (value == bound and m.get("field_open")) or ((value < bound) if side == "lo" else (value > bound)):
                text = {f"{side}_text": f"{other} = {bound!r}"}
                raise error(f"{prefix}{f.name} = {value!r}: out of range, must be {range_text(m, **text)}")


def build(cls, values: dict, prefix: str = "", error=FieldError):
    """An instance of the dataclass ``cls`` from ``values`` (other fields keep their defaults), checked by
    :func:`check_fields` with errors naming ``prefix`` + the field."""
    obj = cls.__new__(cls)
    for f in fields(cls):
        if f.name in values:
            value = values[f.name]
        elif f.default is not MISSING:
            value = f.default
        elif f.default_factory is not MISSING:
            value = f.default_factory()
        else:
            raise error(f"{prefix}{f.name}: missing")
        object.__setattr__(obj, f.name, value)
    check_fields(obj, prefix, error)
    return obj


def check_keys(prefix: str, data: dict, allowed, context: str = "", error=FieldError) -> None:
    """Refuse the first key of ``data`` (sorted) that is not in ``allowed``, naming ``prefix`` + the key."""
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise error(f"{prefix}{unknown[0]}: unknown key{context} (allowed: {', '.join(allowed)})")


# local worker processes of a study (``workers``, ``--workers``; None: one per core); the command line caps a
# count by the runs and the cores (lgcf.limits.worker_count)
WORKERS = num(None, 1, 1024, integer=True).metadata
# the runs of one sweep (``runs``, ``--runs``)
RUNS = num(None, 1, MAX_RUNS, integer=True).metadata
# a run's random seed (``seed``, ``--seed``, a design's ``seeds``; run file names carry it)
SEED = num(0, 0, 2**63 - 1, integer=True).metadata
