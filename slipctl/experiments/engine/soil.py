"""A run on another soil: the config folder the run's nodes see, with that soil in it.

The simulated rover takes its soil from ``config/eldorado2.yaml`` (``rover.soil``).
A run with ``soil`` set builds its graph while ``SLIPCTL_CONFIG_DIR`` points at a
temporary folder that links every file of the config folder except
``eldorado2.yaml``, which is a copy naming the run's soil.  Nothing in the checkout
changes; the variable is restored afterwards.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import yaml

from slipctl.core.rover.params import soil_preset
from slipctl.paths import config_dir

ROVER_FILE = "eldorado2.yaml"
ENV = "SLIPCTL_CONFIG_DIR"


@contextmanager
def soil_config(soil: str | None) -> Iterator[Path]:
    """The config folder of a run on ``soil`` (None: the normal one, unchanged).

    Raises ParameterError for a soil that config/soils.yaml does not know.
    """
    source = config_dir()
    if soil is None:
        yield source
        return
    soil_preset(soil)                       # refuses an unknown soil, naming the known
    data = yaml.safe_load((source / ROVER_FILE).read_text())
    data["rover"]["soil"] = soil
    old = os.environ.get(ENV)
    with tempfile.TemporaryDirectory(prefix="slipctl-config-") as tmp:
        folder = Path(tmp)
        for f in source.iterdir():
            if f.name != ROVER_FILE:
                (folder / f.name).symlink_to(f.resolve())
        (folder / ROVER_FILE).write_text(
            f"# {ROVER_FILE} of {source} with soil {soil} (slipctl experiment run)\n"
            + yaml.safe_dump(data, sort_keys=False))
        os.environ[ENV] = str(folder)
        try:
            yield folder
        finally:
            if old is None:
                os.environ.pop(ENV, None)
            else:
                os.environ[ENV] = old
