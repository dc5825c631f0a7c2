"""The calibrated soil preset is what the calibration gives."""

from __future__ import annotations

import pytest

from slipctl.core.rover.preset import load_rover
from slipctl.experiments.studies.calibrate import (
    PAPER_EQUAL_SLIP_9DEG,
    calibrate_c3,
    equal_slip_on_slope,
)


def test_preset_c3_reproduces_the_calibration() -> None:
    rover = load_rover()
    assert rover.soil.name == "lunar_regolith_sim_ishigami2007_fig7cal"
    assert calibrate_c3(rover) == pytest.approx(rover.soil.c3, abs=0.005)
    assert equal_slip_on_slope(rover, rover.soil.c3) == pytest.approx(PAPER_EQUAL_SLIP_9DEG,
                                                                     abs=0.005)


def test_unreachable_target_is_reported() -> None:
    with pytest.raises(ValueError, match="not reached"):
        calibrate_c3(load_rover(), target=0.99)
