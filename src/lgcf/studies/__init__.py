"""Studies built on the simulation: the paper's reproduction and its report, robustness sweeps, the fault study."""
