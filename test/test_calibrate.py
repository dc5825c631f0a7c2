"""The calibrated soil preset is what the calibration gives."""

from __future__ import annotations

import pytest

from slipctl.core.quasistatic.from_rover import default_planar
from slipctl.experiments.studies.calibrate import (
    PAPER_EQUAL_SLIP_9DEG,
    calibrate_c3,
    equal_slip_on_slope,
)


def test_preset_c3_reproduces_the_calibration() -> None:
    rover = default_planar().planar
    assert rover.soil.name == "lunar_regolith_sim_ishigami2007_fig7cal"
    assert calibrate_c3(rover) == pytest.approx(rover.soil.c3, abs=0.005)
    assert equal_slip_on_slope(rover, rover.soil.c3) == pytest.approx(PAPER_EQUAL_SLIP_9DEG,
                                                                     abs=0.005)


def test_calibration_on_the_rover_files_model() -> None:
    # The planar model is the rover file's (its URDF puts the steering brackets' mass
    # 0.1 m below their joints: COM 0.18 m above the wheel line, where the deleted
    # preset had 0.19 m).  Measured when the preset went: the calibrated c3 moved from
    # 0.61015 to 0.61036 (+0.0002, inside brentq's xtol 1e-4 twice over), the equal-slip
    # ratio on 9 deg at the soil's c3 = 0.61 from 0.29509 to 0.29523.  The soil preset
    # keeps c3 = 0.61 (the simulated rover, Table 3, is not moved).
    rover = default_planar().planar
    assert rover.com[1] == pytest.approx(0.18, abs=1e-12)
    assert calibrate_c3(rover) == pytest.approx(0.61036, abs=3e-4)
    assert equal_slip_on_slope(rover, 0.61) == pytest.approx(0.29523, abs=5e-5)


def test_unreachable_target_is_reported() -> None:
    with pytest.raises(ValueError, match="not reached"):
        calibrate_c3(default_planar().planar, target=0.99)
