"""CDR decoding of ROS 2 messages from their ros2msg schema text, and the installed message
definitions.
"""
