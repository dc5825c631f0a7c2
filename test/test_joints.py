"""Joint states merged by name with per-joint stamps (slipctl.core.inputs.joints)."""

from __future__ import annotations

import math

import pytest

from slipctl.core.inputs.joints import JointHistory, JointStateError

NAN = math.nan


def test_split_messages_merge_by_name_in_any_order() -> None:
    h = JointHistory()
    h.update(("w1", "w2", "extra"), [], [1.0, 2.0, 9.0], [], 1.00)   # wheels only
    h.update(("s2", "s1"), [0.2, 0.1], [], [], 1.01)                  # steering, other order
    assert h.pick(("w2", "w1"), "velocity").values == (2.0, 1.0)
    pick = h.pick(("s1", "s2"), "position")
    assert pick.values == (0.1, 0.2) and pick.stamps == (1.01, 1.01)
    # velocity of the steering joints was not sent: not available, not zero
    assert h.pick(("s1",), "velocity").unavailable(("s1",)) == ("s1",)
    assert h.newest(("w1", "s1")) == pytest.approx(1.00)     # the older of the two newest


def test_nearest_sample_within_tolerance() -> None:
    h = JointHistory()
    for k in range(10):                     # 50 Hz encoders
        h.update(("w",), [], [float(k)], [], 0.02 * k)
    # odometry stamped 0.081 s: nearest encoder sample is 0.08 (value 4)
    assert h.pick(("w",), "velocity", at=0.081, tolerance=0.011).values == (4.0,)
    miss = h.pick(("w",), "velocity", at=0.5, tolerance=0.01)
    assert miss.missing == ("w",) and not miss.complete


@pytest.mark.parametrize(("names", "pos", "match"), [
    (("a", "a"), [0.0, 0.0], "repeat"),
    (("a", "b"), [0.0], "1 values for 2"),
])
def test_malformed_messages_are_refused_whole(names: tuple[str, ...], pos: list[float],
                                              match: str) -> None:
    h = JointHistory()
    with pytest.raises(JointStateError, match=match):
        h.update(names, pos, [], [], 0.0)
    assert h.newest(("a",)) is None


def test_nan_entries_are_kept_as_unavailable_and_restart_clears() -> None:
    h = JointHistory()
    h.update(("r1", "r2"), [0.1, 0.2], [NAN, 0.5], [], 2.0)
    pick = h.pick(("r1", "r2"), "velocity")
    assert pick.unavailable(("r1", "r2")) == ("r1",)
    assert h.pick(("r1", "r2"), "position").complete
    h.update(("r1", "r2"), [0.3, 0.4], [0.0, 0.0], [], 0.5)   # stamps back: restart
    assert h.pick(("r1",), "position", at=2.0, tolerance=0.1).missing == ("r1",)


def test_old_samples_leave_the_horizon() -> None:
    h = JointHistory(horizon=0.1)
    h.update(("a",), [1.0], [], [], 0.0)
    h.update(("a",), [2.0], [], [], 0.5)
    assert h.pick(("a",), "position", at=0.0, tolerance=0.05).missing == ("a",)
