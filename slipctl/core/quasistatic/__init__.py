"""The quasi-static planar rover (Sec. III, Eq. 7-13): geometry, equilibrium, the energy-
optimal and equal slip.
"""
