"""The base of every parameter table: validation on construction and nested-dict conversion.

Every field is declared with :mod:`lgcf.fields` (type, range, unit, allowed values); construction validates
type, finiteness and range and raises :class:`ParameterError` naming the field, so a bad TOML file never
yields a half-built object.
"""

from __future__ import annotations

from dataclasses import fields

from ..fields import FieldError, build, check_fields, check_keys


class ParameterError(FieldError):
    """A parameter has the wrong type, is not finite, is out of range, or is unknown."""


class Params:
    """Mixin: validation on construction, conversion to/from nested dicts with unknown-key checks."""

    def __post_init__(self):
        check_fields(self, "", ParameterError)

    def to_dict(self) -> dict:
        """The fields as a nested dict (TOML's layout); an optional field not set is left out."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is not None:  # an optional field not set (derived) is left out
                out[f.name] = v.to_dict() if isinstance(v, Params) else (list(v) if isinstance(v, tuple) else v)
        return out

    @classmethod
    def from_dict(cls, data: dict, prefix: str = "", base=None):
        """Build from a (partial) nested dict; missing keys keep the defaults of ``base`` (or the class)."""
        if not isinstance(data, dict):
            raise ParameterError(f"{prefix.rstrip('.') or 'parameters'}: must be a table, got {data!r}")
        base = base if base is not None else cls()
        known = sorted(f.name for f in fields(cls))
        check_keys(prefix, data, known, error=ParameterError)
        values = {}
        for name in known:
            current = getattr(base, name)
            if name not in data:
                values[name] = current
            elif isinstance(current, Params):
                values[name] = type(current).from_dict(data[name], f"{prefix}{name}.", current)
            else:
                values[name] = data[name]
        return build(cls, values, prefix, ParameterError)
