"""Desired CLRV paths (Sec. 4.1, Fig. 4-7): built-in paths 1-4, stress paths, user paths from CSV, figures.

>>> from lgcf.paths import load_path
>>> path = load_path("3", seed=1)          # or load_path("figure8"), load_path("my_path.csv")
>>> x, y, vx, vy = path.at([0.0, 0.005])   # sampled at control, scale or vision instants
"""

from .builtin import STRESS_PATHS, builtin_path
from .core import DesiredPath, PathWarning
from .io import load_path, load_path_csv, save_path_csv
from .plot import plot_path

__all__ = ["STRESS_PATHS", "DesiredPath", "PathWarning", "builtin_path", "load_path", "load_path_csv",
           "plot_path", "save_path_csv"]
