"""Where a rover file is: a path, or the name of a shipped rover of config/rovers/."""

from __future__ import annotations

from pathlib import Path

from slipctl.paths import config_dir


def rover_file_path(spec: str) -> Path:
    """The rover file ``spec`` names: a path, or the name of a shipped rover of
    config/rovers/ (``rocker_bogie6``)."""
    p = Path(spec)
    shipped = config_dir() / "rovers" / f"{spec}.yaml"
    if not p.exists() and p.suffix == "" and len(p.parts) == 1 and shipped.exists():
        return shipped
    return p


#: The shipped rover every node and tool drives unless told otherwise: El-Dorado II, the
#: paper's rover (config/rovers/eldorado2.yaml).
DEFAULT_ROVER = "eldorado2"


def default_rover_path() -> Path:
    """The rover file of :data:`DEFAULT_ROVER`."""
    return config_dir() / "rovers" / f"{DEFAULT_ROVER}.yaml"
