"""Steps between sample stamps (slipctl.core.inputs.timing.SampleClock)."""

from __future__ import annotations

import pytest

from slipctl.core.inputs.timing import SampleClock, StepKind


def test_kinds() -> None:
    c = SampleClock(max_gap=0.5)
    assert c.advance(1.0).kind is StepKind.START and c.advance(1.0).restart is False
    s = c.advance(1.01)
    assert s.kind is StepKind.STEP and s.dt == pytest.approx(0.01)
    assert c.advance(1.01).kind is StepKind.REPEAT
    back = c.advance(0.2)                     # a restarted source
    assert back.kind is StepKind.BACK and back.restart and back.dt == 0.0
    assert c.advance(0.21).kind is StepKind.STEP    # counts from the new stamp
    gap = c.advance(5.0)
    assert gap.kind is StepKind.GAP and gap.restart
    c.reset()
    assert c.advance(6.0).kind is StepKind.START


def test_refuses_bad_input() -> None:
    with pytest.raises(ValueError, match="max_gap"):
        SampleClock(0.0)
    with pytest.raises(ValueError, match="not finite"):
        SampleClock(1.0).advance(float("nan"))
