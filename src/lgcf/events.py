"""The time-stamped events of a run: one declared list of kinds, each with the details it carries.

Inside lgcf an event is an :class:`Event` record whose kind is an :class:`EventKind`; an unknown kind
cannot be constructed. Outside (a run's ``metrics["events"]``, ``--json``, results and sweep files) it is
the dict of :meth:`Event.as_dict`, ``{"t_s": 6.1, "event": "trip", "axis": "crane", "reason": ...}``: the
kind's text under ``"event"`` and its details after it; :func:`read_events` turns such dicts back into
records, so studies match on the kinds, never on their text.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from .errors import LgcfError

DETAILS = ("axis", "steps", "reason", "fault")  # every detail an event may carry, in the order its dict lists them


class EventKind(Enum):
    """What happened; the value is the kind's text in the event dicts, ``details`` the details it carries."""

    SKEW_WARNING = "skew warning", (), "the measured bridge skew passed supervisor.skew_warning_m (once)"
    TRIP = "trip", ("axis", "reason"), "the supervisor tripped a controlled stop: the axis and why"
    STANDSTILL = "standstill", (), "every axis's command reached zero after a trip"
    FAULT = "fault", ("fault",), "a drive fault started (its label)"
    FAULT_CLEARED = "fault cleared", ("fault",), "a drive fault with a window ended (its label)"
    LAW_OUTSIDE = ("explicit law outside its feasible set: safe law", ("axis", "steps"),
                   "an axis's explicit law left its feasible set: the first step's time and the count")
    QP_OUTSIDE = ("online QP outside its feasible set: safe law", ("axis", "steps"),
                  "an axis's online MPC left its feasible set: the first step's time and the count")
    SENSOR_EXCLUDED = "sensor excluded", ("reason",), "the fusion estimator excluded a sensor: which, axis, why"

    def __new__(cls, text: str, details: tuple, meaning: str):
        member = object.__new__(cls)
        member._value_ = text
        member.details = details
        member.meaning = meaning
        return member


@dataclass(frozen=True)
class Event:
    """One event at ``t_s`` (s) of a declared ``kind``, with details among those the kind carries (a run's
    events carry all of them)."""

    t_s: float
    kind: EventKind
    axis: str | None = None
    steps: int | None = None
    reason: str | None = None
    fault: str | None = None

    def __post_init__(self):
        if not isinstance(self.kind, EventKind):
            raise TypeError(f"event kind {self.kind!r}: must be an EventKind")
        foreign = [d for d in DETAILS if getattr(self, d) is not None and d not in self.kind.details]
        if foreign:
            raise ValueError(f"a {self.kind.value!r} event carries {', '.join(self.kind.details) or 'no details'}, "
                             f"not {foreign[0]}")
        object.__setattr__(self, "t_s", float(self.t_s))

    def as_dict(self) -> dict:
        """The event as runs report it: ``t_s``, ``event`` (the kind's text), then its details."""
        return {"t_s": self.t_s, "event": self.kind.value,
                **{d: getattr(self, d) for d in DETAILS if getattr(self, d) is not None}}

    @classmethod
    def from_dict(cls, data: dict, where: str = "event") -> Event:
        """The record of an event dict of :meth:`as_dict`'s form; errors name ``where``."""
        kinds = {k.value: k for k in EventKind}
        text = data.get("event") if isinstance(data, dict) else data
        if not isinstance(text, str) or text not in kinds:
            raise LgcfError(f"{where}.event = {text!r}: must be one of {', '.join(map(repr, kinds))}")
        kind = kinds[text]
        t_s = data.get("t_s")
        if isinstance(t_s, bool) or not isinstance(t_s, int | float):
            raise LgcfError(f"{where}.t_s = {t_s!r}: must be a number (s)")
        extra = sorted(set(data) - {"t_s", "event", *kind.details})
        if extra:
            raise LgcfError(f"{where}.{extra[0]}: unknown key for a {kind.value!r} event "
                            f"(allowed: t_s, event{''.join(', ' + d for d in kind.details)})")
        return cls(t_s, kind, **{d: data.get(d) for d in kind.details})


def read_events(items) -> list[Event]:
    """The records of a run's event dicts (``metrics["events"]``, a results or run file's)."""
    return [Event.from_dict(e, f"events[{i}]") for i, e in enumerate(items)]
