"""Events: one declared list of kinds; records inside, the same dicts outside (results, --json, golden runs)."""

import json
from pathlib import Path

import pytest

from lgcf.errors import LgcfError
from lgcf.events import Event, EventKind, read_events

GOLDEN = Path(__file__).resolve().parent / "golden" / "runs"


def test_the_stored_runs_events_read_back_to_the_same_dicts():
    """Every event of the golden runs (written before events were records) is of a declared kind and its
    record gives back the stored dict."""
    kinds = set()
    for file in sorted(GOLDEN.glob("*.json")):
        record = json.loads(file.read_text())
        if "metrics" not in record:  # a drive-only run: no events
            continue
        events = record["metrics"]["events"]
        records = read_events(events)
        assert [e.as_dict() for e in records] == events, file.stem
        kinds.update(e.kind for e in records)
    assert {EventKind.TRIP, EventKind.STANDSTILL, EventKind.FAULT, EventKind.SENSOR_EXCLUDED} <= kinds


def test_an_event_dict_lists_time_kind_then_details():
    trip = Event(6.1, EventKind.TRIP, axis="crane", reason="tracking error beyond its limit")
    assert list(trip.as_dict()) == ["t_s", "event", "axis", "reason"] and trip.as_dict()["event"] == "trip"
    law = Event(2.0, EventKind.LAW_OUTSIDE, axis="trolley", steps=3).as_dict()
    assert law == {"t_s": 2.0, "event": "explicit law outside its feasible set: safe law", "axis": "trolley",
                   "steps": 3}
    assert Event(1.5, EventKind.FAULT, fault="bus_sag(...)").as_dict() == {"t_s": 1.5, "event": "fault",
                                                                           "fault": "bus_sag(...)"}


def test_an_unknown_kind_or_a_foreign_detail_cannot_be_made():
    with pytest.raises(TypeError, match="must be an EventKind"):
        Event(1.0, "trip", axis="crane")
    with pytest.raises(ValueError):
        EventKind("smoke")
    with pytest.raises(ValueError, match="'standstill' event carries no details, not axis"):
        Event(1.0, EventKind.STANDSTILL, axis="crane")
    with pytest.raises(LgcfError, match=r"^events\[1\]\.event = 'smoke': must be one of 'skew warning', 'trip'"):
        read_events([{"t_s": 0.0, "event": "standstill"}, {"t_s": 1.0, "event": "smoke"}])
    with pytest.raises(LgcfError, match=r"^events\[0\]\.steps: unknown key for a 'trip' event"):
        read_events([{"t_s": 1.0, "event": "trip", "axis": "crane", "steps": 2}])
    with pytest.raises(LgcfError, match=r"^events\[0\]\.t_s = None: must be a number"):
        read_events([{"event": "trip"}])
