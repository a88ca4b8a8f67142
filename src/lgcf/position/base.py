"""The one interface every position controller implements (PI, LQI, online and explicit MPC, preview MPC).

A controller runs one axis at the position-loop rate Ts. Each step gets the measured axis position X_u(k)
(m), the previous speed command v(k-1) (m/s) and the reference row [X_ref (m), speed (m/s), acceleration
(m/s^2)] (the paper's controllers use only X_ref), and returns the new speed command v(k) = v(k-1) + u(k) Ts
(m/s, Eq. 13-14); Eq. 12 turns it into the motor speed reference.

A controller is its step kernel and three arrays: ``parameters`` (read only), ``state`` (updated by the
step) and ``law_arrays`` (explicit-law arrays, :data:`lgcf.mpqp.law.LAW_ARRAYS_TYPE`; an empty law for
controllers without one). The kernel has the signature :data:`STEP_SIGNATURE`,
``kernel(parameters, state, law, position_m, speed_prev_mps, reference) -> speed command (m/s)``; the
Python :meth:`PositionController.command` calls it, and the compiled closed loop takes it as a
first-class function (:data:`STEP_KERNEL_TYPE`), so both run the same code. A controller whose step cannot
be compiled (the online MPC calls a QP solver) has ``step_kernel = None`` and overrides ``command``.
"""

from __future__ import annotations

import numpy as np
from numba import types

from ..jit import kernel_array, kernel_number
from ..mpqp.law import LAW_ARRAYS_TYPE, empty_law
from ..params import AxisParams

_F1 = types.Array(types.float64, 1, "C")
STEP_SIGNATURE = types.float64(_F1, _F1, LAW_ARRAYS_TYPE, types.float64, types.float64, _F1)
STEP_KERNEL_TYPE = types.FunctionType(STEP_SIGNATURE)


def step_inputs(position_m, speed_prev_mps, reference, finite: bool = True) -> tuple[float, float, np.ndarray]:
    """A step's inputs as the kernels take them: two numbers and a reference row of 3 (the kernel reads the
    row unchecked), all finite (the measured position and the reference may be non-finite where ``finite``
    is False: a guarded controller takes the safe law there), else an LgcfError (a ValueError) naming the
    input."""
    allow = "" if finite else "any"
    return (float(kernel_array("position_m", [position_m], (1,), allow)[0]),
            kernel_number("speed_prev_mps", speed_prev_mps), kernel_array("reference", reference, (3,), allow))


class PositionController:
    """Per-axis position controller: ``parameters``, ``state`` (reset to ``initial_state``), ``law_arrays``.

    What a controller is (preview, explicit law, compiled step) is its record in
    :mod:`lgcf.position.registry`; ``formulation`` is the mpQP formulation (:mod:`lgcf.position.formulation`)
    an MPC is built from (None for the others).
    """

    step_kernel = None
    formulation = None
    takes_non_finite = False  # a non-finite input is refused (True: the step takes its safe law there)
    feasibility_label = ""  # subject of the outside-the-feasible-set event, for controllers that have one

    def __init__(self, axis: AxisParams, Ts: float, parameters: np.ndarray, initial_state: np.ndarray,
                 law_arrays: tuple | None = None):
        self.axis = axis
        self.Ts = Ts
        self.parameters = np.ascontiguousarray(parameters, dtype=float)
        self.initial_state = np.ascontiguousarray(initial_state, dtype=float)
        self.state = self.initial_state.copy()
        self.law_arrays = law_arrays if law_arrays is not None else empty_law()

    def reset(self) -> None:
        """Forget all internal state (call before a new run)."""
        self.state[:] = self.initial_state

    def command(self, position_m: float, speed_prev_mps: float, reference: np.ndarray) -> float:
        """Speed command v(k) (m/s) from X_u(k) (m), v(k-1) (m/s) and the reference row (m, m/s, m/s^2),
        each checked (:func:`step_inputs`)."""
        position_m, speed_prev_mps, reference = step_inputs(position_m, speed_prev_mps, reference,
                                                            not self.takes_non_finite)
        return self.step_kernel(self.parameters, self.state, self.law_arrays, position_m, speed_prev_mps, reference)

    def step(self, position_m: float, speed_prev_mps: float, reference_m: float, reference_speed_mps: float = 0.0,
             reference_accel_mps2: float = 0.0) -> float:
        """:meth:`command` with the reference given as position (m), speed (m/s), acceleration (m/s^2)."""
        reference = np.array([reference_m, reference_speed_mps, reference_accel_mps2])
        return self.command(position_m, speed_prev_mps, reference)

    def compiled_form(self):
        """(step kernel, parameters, state, law arrays) for the compiled engine, or None without a kernel."""
        if self.step_kernel is None:
            return None
        return self.step_kernel, self.parameters, self.state, self.law_arrays

    def outside_feasible(self) -> tuple[int, int]:
        """(steps outside the feasible set, first such step or -1) since the last reset."""
        return 0, -1
