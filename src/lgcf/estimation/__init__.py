"""Estimation: the rover's state at the control instant from delayed, noisy vision (beyond the paper)."""
