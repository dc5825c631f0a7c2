"""Analyses of recorded runs: signals, the paper's metrics, per-wheel slip, inspection and plots."""
