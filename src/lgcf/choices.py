"""The names an input chooses from, and the defaults the command line shows, defined once below every layer.

The command line builds its parser from them (an option's choices and default) without importing the
modules that implement what they name, and so without numpy, numba or the engine (``lgcf --help`` answers
at once); those modules import them from here. A :class:`Registry` holds the records (a controller's, a
rover sensor's) that extend such a list at run time.
"""

from .errors import LgcfError

FIDELITIES = ("kinematic", "drive")  # a simulation: the ideal speed loop, or the full three-loop servo (lgcf.sim.api)
SENSORS = ("vision", "cable-angle", "telemetry")  # the built-in rover sensors (lgcf.sim.rover_sensors)
PWM_MODES = ("average", "switching")  # the inverter: period-average voltage or switching SVPWM (lgcf.sim.drive_arrays)
SEARCHES = ("grid", "cheapest")  # a design study's searches (lgcf.studies.design)
SUMMARY_WINDOW_S = 1.0  # a drive run's summary: means over its last second, all motors of the axis (lgcf.sim.drive_run)


class Registry(dict):
    """Records by name, in registration order, each with a ``name``; :meth:`register` adds one, a name once only."""

    def __init__(self, kind: str):
        super().__init__()
        self.kind = kind

    def register(self, spec):
        """Add ``spec`` (the command line's and the studies' choices follow) and return it."""
        if spec.name in self:
            raise LgcfError(f"{self.kind} {spec.name!r}: registered already")
        self[spec.name] = spec
        return spec
