"""A run on another soil: a copy of the rover file naming that soil.

The simulated rover takes its soil from its rover file (``rover.soil``; El-Dorado II's
is config/rovers/eldorado2.yaml, the default rover).  A run with ``soil`` set writes
a copy of the rover file naming the run's soil (its URDF by absolute path) into a
temporary folder and gives the simulator that copy (:func:`run_config`); nothing in
the checkout changes.  Only the simulator reads the soil: the controller nodes keep
the run's rover (:mod:`slipctl.experiments.engine.graph_params`).
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import yaml

from slipctl.core.rover.locate import default_rover_path
from slipctl.core.rover.params import soil_preset
from slipctl.paths import config_dir

#: libyaml's safe loader where PyYAML has it (the same documents, ~10x faster:
#: config files are read at every run's start), else PyYAML's own.
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@contextmanager
def run_config(soil: str | None, rover: str | None) -> Iterator[tuple[Path, str | None]]:
    """The config folder and the rover file (absolute path) of a run on ``soil`` (None:
    the rover's own) with ``rover`` (a rover file or a shipped rover's name,
    :mod:`slipctl.experiments.engine.rover`; None: the default rover, El-Dorado II).

    The rover file is None for the default rover on its own soil (the nodes' default),
    the copy naming ``soil`` when one is given.

    Raises ParameterError for an unknown soil, RoverFileError for a bad rover file.
    """
    from slipctl.experiments.engine.rover import rover_model, rover_path

    if rover is not None:
        rover_model(rover)                  # refuses a bad rover file, naming it
    if soil is None:
        yield config_dir(), None if rover is None else str(rover_path(rover))
        return
    soil_preset(soil)                       # refuses an unknown soil, naming the known
    path = default_rover_path().resolve() if rover is None else rover_path(rover)
    data = yaml.load(path.read_text(), Loader=_YAML_LOADER)
    body = data["rover"]
    body["soil"] = soil
    body["urdf"] = str((path.parent / str(body["urdf"])).resolve())
    with tempfile.TemporaryDirectory(prefix="slipctl-rover-") as tmp:
        copy = Path(tmp) / path.name
        copy.write_text(f"# {path} with soil {soil} (slipctl experiment run)\n"
                        + yaml.safe_dump(data, sort_keys=False))
        yield config_dir(), str(copy)
