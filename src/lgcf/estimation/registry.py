"""The rover estimators of the controller unit by name (:class:`lgcf.estimation.base.EstimatorSpec`): a new
estimator is its module and one record here."""

from __future__ import annotations

import numpy as np

from ..choices import Registry
from .base import EstimatorSpec, hold_step, table_parameters, table_step
from .rover import frames_rejected, vision_estimator

ESTIMATORS: Registry = Registry("estimator")
register = ESTIMATORS.register

register(EstimatorSpec("hold", lambda params, start_m, table: (hold_step, np.zeros(0), np.zeros(0))))
register(EstimatorSpec("vision", vision_estimator, rejected=frames_rejected))
register(EstimatorSpec("table", lambda params, start_m, table: (table_step, table_parameters(*table), np.zeros(1))))
