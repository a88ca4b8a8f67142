"""Design studies: from a tracking specification to the drives, sensors and controller that meet it.

:mod:`.spec` validates a spec and builds its designs, :mod:`.search` evaluates them (the full grid, or the
cheapest design that meets the requirements), :mod:`.outputs` writes the tables, fronts, maps, sensitivity,
the recommended parameter file and the report; :func:`run_design` ties them together (docs/design.md).
"""

from .spec import DesignSpec, load_spec, spec_from_dict, with_search
from .study import DesignResult, run_design

__all__ = ["DesignResult", "DesignSpec", "load_spec", "run_design", "spec_from_dict", "with_search"]
