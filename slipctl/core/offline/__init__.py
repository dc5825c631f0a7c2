"""Offline analysis of recordings: body motion from poses or twists, per-wheel slip of a whole
run, rover descriptions.
"""
