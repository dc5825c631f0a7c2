"""Where the MCAP file of a bag is: a ``.mcap`` file, or a rosbag2 bag directory."""

from __future__ import annotations

from pathlib import Path

import yaml

from slipctl.bag.container.records import BagError


def resolve_bag_path(path: Path) -> Path:
    """The ``.mcap`` file of ``path``.

    A file is itself.  A folder is a rosbag2 bag directory: the first file its
    ``metadata.yaml`` names (``relative_file_paths``), else its single ``*.mcap``.

    Raises
    ------
    BagError
        ``path`` does not exist, or is a folder without exactly one bag file.
    """
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    if not path.is_dir():
        return path
    meta = path / "metadata.yaml"
    if meta.is_file():
        try:
            doc = yaml.safe_load(meta.read_text())
            files = doc["rosbag2_bagfile_information"]["relative_file_paths"]
            cand = path / Path(files[0]).name
            if cand.is_file():
                return cand
        except (yaml.YAMLError, KeyError, TypeError, IndexError, OSError):
            pass  # an unreadable metadata.yaml: fall back to the folder's .mcap
    mcaps = sorted(path.glob("*.mcap"))
    if len(mcaps) == 1:
        return mcaps[0]
    raise BagError(f"{path}: a folder, but not a bag directory with one .mcap file "
                   f"({len(mcaps)} found)")
