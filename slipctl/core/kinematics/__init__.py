"""Rotations, the rover's kinematic tree and wheel-terrain frames, inverse kinematics (Eq.
14-18).
"""
