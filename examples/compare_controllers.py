"""Max and RMS tracking error of each position controller on the paper's four paths (kinematic fidelity).

Run: python examples/compare_controllers.py [--controllers pi lqi ...] [--seed N]
"""

import argparse

from lgcf.position.registry import CONTROLLERS
from lgcf.sim.api import simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", nargs="+", choices=list(CONTROLLERS), default=["pi", "lqi"])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(f"{'path':>4} {'controller':>10} {'max dP (m)':>11} {'RMS dP (m)':>11} {'eps_h':>7} {'violations':>10}")
    for path in (1, 2, 3, 4):
        for name in args.controllers:
            m = simulate(path, name, seed=args.seed).metrics
            print(f"{path:>4} {name:>10} {m['max_error_m']:11.4f} {m['rms_error_m']:11.4f} {m['eps_h']:7.4f} "
                  f"{m['constraint_violations']:10d}")


if __name__ == "__main__":
    main()
