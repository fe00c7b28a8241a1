"""Baseline controllers to compare the paper's with: input shaping (ZV, ZVD), LQR, PID."""
