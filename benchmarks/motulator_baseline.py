"""motulator baseline for bench_drive.py: its PMSM current-vector control with the crane motor of Table 1.

Run with an interpreter that has motulator 0.18 (Python >= 3.12, a separate venv, never a dependency of
lgcf): ``python motulator_baseline.py {average,switching} T_STOP``. Prints JSON with the wall time, the
simulated time and the final speed. One motor, speed sensored, 10 kHz sampling (T_s = 1e-4 s), the axis
inertia reflected to the shaft (1.4026 kg m^2), alpha_c = 2 pi 300 rad/s, alpha_s = 2 pi 10 rad/s,
speed reference 100 rad/s; "switching" enables motulator's carrier-comparison PWM model.
"""

import json
import math
import sys
import time

import motulator.drive.control.sm as control
from motulator.drive import model


def main(mode: str, t_stop: float) -> dict:
    par = model.SynchronousMachinePars(n_p=1, R_s=0.376, L_d=0.0083, L_q=0.0083, psi_f=0.972)
    machine = model.SynchronousMachine(par)
    mechanics = model.MechanicalSystem(J=1.4026, B_L=0.00464)
    converter = model.VoltageSourceConverter(u_dc=380.0)
    mdl = model.Drive(machine, mechanics, converter, pwm=(mode == "switching"))
    cfg = control.CurrentVectorControllerCfg(i_s_max=math.sqrt(2) * 63.0, alpha_c=2 * math.pi * 300,
                                             sensorless=False, T_s=1e-4)
    vector_ctrl = control.CurrentVectorController(par, cfg)
    speed_ctrl = control.SpeedController(J=1.4026, alpha_s=2 * math.pi * 10)
    ctrl = control.VectorControlSystem(vector_ctrl, speed_ctrl)
    ctrl.set_speed_ref(lambda t: 100.0 if t > 0.01 else 0.0)
    sim = model.Simulation(mdl, ctrl, show_progress=False)
    start = time.perf_counter()
    res = sim.simulate(t_stop=t_stop)
    wall = time.perf_counter() - start
    w_m = res.mdl.mechanics.w_M[-1] if hasattr(res.mdl, "mechanics") else float("nan")
    return {"mode": mode, "simulated_s": t_stop, "wall_s": wall, "final_speed_radps": float(w_m)}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1], float(sys.argv[2]))))
