"""What the controller does to its inputs before the laws: plausibility bounds, joint-state
merging, stamp steps, recorded wheel speeds to rad/s.
"""
