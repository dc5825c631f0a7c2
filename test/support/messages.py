"""Plain-value views of messages from four decoders (ours, rclpy, rosbags, mcap_ros2),
so the bag tests can compare what each decoded."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np


def plain(obj: Any) -> Any:
    """Dicts/lists/floats/ints/strs of a decoded message (ours, rclpy, rosbags, mcap_ros2)."""
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, bytes | bytearray):
        return list(obj)
    if isinstance(obj, np.ndarray):
        return [plain(x) for x in obj.tolist()]
    if isinstance(obj, list) and obj and all(isinstance(x, bytes) for x in obj):
        return list(b"".join(obj))  # rclpy byte[]: a list of 1-byte bytes
    if isinstance(obj, list | tuple) or type(obj).__name__ == "array":
        return [plain(x) for x in obj]
    if hasattr(obj, "get_fields_and_field_types"):  # rclpy message
        return {f: plain(getattr(obj, f)) for f in obj.get_fields_and_field_types()}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):  # rosbags
        return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if f.name != "__msgtype__"}
    if hasattr(obj, "__slots__") and hasattr(obj, "_type"):  # mcap_ros2 dynamic class
        return {f: plain(getattr(obj, f)) for f in obj.__slots__}
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, bool):
        return int(obj)
    return obj
