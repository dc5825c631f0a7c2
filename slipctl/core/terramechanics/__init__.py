"""Terramechanics: the wheel-soil model (Eq. 1-4), the slip ratio and power (Eq. 3, 5, 6),
single-wheel performance.
"""
