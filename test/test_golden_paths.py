"""El-Dorado II's one kinematics path against the golden data of the two paths it
replaced (test/golden/eldorado2_paths.npz, made by test/support/golden_paths.py before
the four-wheel preset path was deleted): IK targets and slip estimates over 300 random
states, equal to 1e-9."""

from __future__ import annotations

import numpy as np
import pytest

from test.support import golden_paths

INPUTS, PATHS = golden_paths.load()
NOW = golden_paths.general_path(INPUTS)


def test_golden_data_cover_the_cases() -> None:
    """The states exercise what the paths could disagree on: standstill fallbacks, the
    steering limit, wheels below the estimator's standstill speed, reverse travel."""
    ref = PATHS["preset"]
    assert len(INPUTS["R"]) == golden_paths.N_STATES
    assert (~ref["ik_moving"]).sum() >= 30               # every 10th state at standstill
    assert (np.abs(ref["ik_delta"]) >= 0.6 - 1e-12).any()   # the 0.6 rad limit reached
    assert ref["valid"].all(axis=1).sum() > 100
    assert (ref["ik_v"] < 0).any() and (ref["ik_v"] > 0).any()


@pytest.mark.parametrize("old", ["preset", "general"])
def test_remaining_path_equals_both_old_paths(old: str) -> None:
    golden = PATHS[old]
    assert set(golden) == set(NOW)
    for key, ref in golden.items():
        if ref.dtype == bool:
            np.testing.assert_array_equal(NOW[key], ref, err_msg=f"{old} {key}")
        else:
            np.testing.assert_allclose(NOW[key], ref, rtol=0, atol=1e-9,
                                       err_msg=f"{old} {key}")
