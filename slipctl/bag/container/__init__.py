"""The MCAP container: records, walking, reading (tolerant of damage) and rosbag2-compatible
writing.
"""
