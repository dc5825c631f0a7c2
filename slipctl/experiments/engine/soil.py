"""A run on another soil: the config folder the run's nodes see, with that soil in it.

The simulated rover takes its soil from ``config/eldorado2.yaml`` (``rover.soil``).
A run with ``soil`` set builds its graph while ``SLIPCTL_CONFIG_DIR`` points at a
temporary folder that links every file of the config folder except
``eldorado2.yaml``, which is a copy naming the run's soil.  Nothing in the checkout
changes; the variable is restored afterwards.

A run of a rover file (``RunSpec.rover``) takes its soil from that file instead:
:func:`run_config` then writes a copy of the rover file naming the run's soil (its
URDF by absolute path) into a temporary folder and gives the nodes that copy.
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

#: libyaml's safe loader where PyYAML has it (the same documents, ~10x faster:
#: config files are read at every run's start), else PyYAML's own.
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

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
    data = yaml.load((source / ROVER_FILE).read_text(), Loader=_YAML_LOADER)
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


@contextmanager
def run_config(soil: str | None, rover: str | None) -> Iterator[tuple[Path, str | None]]:
    """The config folder and the rover file (absolute path; None: El-Dorado II's preset)
    of a run on ``soil`` (None: the rover's own) with ``rover`` (a rover file or a
    shipped rover's name, :mod:`slipctl.experiments.engine.rover`).

    Raises ParameterError for an unknown soil, RoverFileError for a bad rover file.
    """
    from slipctl.experiments.engine.rover import rover_model, rover_path

    if rover is None:
        with soil_config(soil) as folder:
            yield folder, None
        return
    rover_model(rover)                      # refuses a bad rover file, naming it
    path = rover_path(rover)
    if soil is None:
        yield config_dir(), str(path)
        return
    soil_preset(soil)
    data = yaml.load(path.read_text(), Loader=_YAML_LOADER)
    body = data["rover"]
    body["soil"] = soil
    body["urdf"] = str((path.parent / str(body["urdf"])).resolve())
    with tempfile.TemporaryDirectory(prefix="slipctl-rover-") as tmp:
        copy = Path(tmp) / path.name
        copy.write_text(f"# {path} with soil {soil} (slipctl experiment run)\n"
                        + yaml.safe_dump(data, sort_keys=False))
        yield config_dir(), str(copy)
