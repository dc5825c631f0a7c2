"""A rover description from a file of any of its forms: a URDF, the documented YAML, a
rover file.  Kept apart from :mod:`slipctl.core.offline.description` (the records) and
:mod:`slipctl.core.offline.urdf_wheels` (the URDF walk), which it joins."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import yaml

from slipctl.core.offline.description import (
    DescriptionError,
    RoverDescription,
    description_from_mapping,
)
from slipctl.core.offline.urdf_wheels import description_from_urdf, rover_description
from slipctl.core.rover.rover_file import load_rover_file


def load_description_file(path: str | Path, wheel_joints: Sequence[str] | None = None
                          ) -> RoverDescription:
    """A description from a file: a URDF (``.urdf``/``.xml``), the documented YAML
    (``rover_description:``) or a rover file (``rover:`` with ``urdf:``, docs/rovers.md).

    ``wheel_joints`` picks the wheels of a URDF (default: every continuous joint
    whose child link has a cylinder).  Raises DescriptionError.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise DescriptionError(f"rover description {p}: {exc.strerror or exc}") from None
    if p.suffix.lower() in (".urdf", ".xml") or text.lstrip().startswith("<"):
        return description_from_urdf(text, wheel_joints=wheel_joints, source=f"URDF {p}")
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise DescriptionError(f"rover description {p}: not valid YAML ({exc})") from None
    if isinstance(doc, dict) and "rover_description" in doc:
        return description_from_mapping(doc["rover_description"], source=str(p))
    if isinstance(doc, dict) and isinstance(doc.get("rover"), dict):
        if "urdf" in doc["rover"]:  # a rover file (docs/rovers.md)
            return rover_description(load_rover_file(p))
        raise DescriptionError(f"rover description {p}: 'rover:' without 'urdf:' (the old "
                               "rover preset form, no longer read): give a rover file "
                               "(docs/rovers.md) or a 'rover_description:' (docs/bags.md)")
    raise DescriptionError(f"rover description {p}: expected a 'rover_description:' mapping "
                           "(see docs/bags.md), a rover file ('rover:' with 'urdf:') or a URDF")
