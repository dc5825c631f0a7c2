"""The rover description of a bag: a shipped rover, a file, or the bag's
``/robot_description``."""

from __future__ import annotations

from pathlib import Path

from slipctl.bag.container.reader import BagReader
from slipctl.core.offline.description import DescriptionError, RoverDescription
from slipctl.core.offline.description_file import load_description_file
from slipctl.core.offline.urdf_wheels import default_description
from slipctl.paths import config_dir

ROBOT_DESCRIPTION = "/robot_description"


def robot_description_text(reader: BagReader) -> str | None:
    """The last ``/robot_description`` (std_msgs/String) URDF text in the bag, if any."""
    ch = reader.topics().get(ROBOT_DESCRIPTION)
    if ch is None or reader.type_of(ch) != "std_msgs/msg/String":
        return None
    text = None
    for _, msg in reader.decoded([ROBOT_DESCRIPTION]):
        text = str(msg.get("data", "")) or text
    return text


def resolve_description(spec: str) -> RoverDescription:
    """A description from a name or a file: a shipped rover file of config/rovers/
    (``eldorado2``, ``rocker_bogie6``), or a file (a rover file of docs/rovers.md, a
    URDF, or the YAML that
    :func:`slipctl.core.offline.description_file.load_description_file` reads)."""
    if Path(spec).suffix or "/" in spec:
        return load_description_file(spec)
    shipped = config_dir() / "rovers" / f"{spec}.yaml"
    if shipped.is_file():
        return load_description_file(shipped)
    return load_description_file(spec)


def description_for_bag(reader: BagReader, spec: str | None,
                        wheel_radius: float | None = None,
                        shearing_radius: float | None = None) -> RoverDescription:
    """Resolve ``spec`` for a bag.

    ``spec``: None (the bag's ``/robot_description`` if present, else the default
    rover's, El-Dorado II), ``bag`` (the bag's ``/robot_description``, required), or what
    :func:`resolve_description` takes.  The radii [m]
    replace the description's where given.  Raises DescriptionError.
    """
    if spec is None or spec == "bag":
        text = robot_description_text(reader)
        if text is not None:
            from slipctl.core.offline.urdf_wheels import description_from_urdf

            desc = description_from_urdf(text, source=f"{ROBOT_DESCRIPTION} in the bag")
        elif spec == "bag":
            raise DescriptionError(f"{reader.path}: no {ROBOT_DESCRIPTION} (std_msgs/String) "
                                   "in the bag")
        else:
            desc = default_description()
    else:
        desc = resolve_description(spec)
    if wheel_radius is not None or shearing_radius is not None:
        desc = desc.with_radii(wheel_radius, shearing_radius)
    return desc
