"""The WARN/ERROR/STALE periods of a recorded /diagnostics: the pure rule
(core.offline.health_periods) and `slipctl bag summary` on a bag that has them."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from slipctl.bag.analysis.health import health_report
from slipctl.bag.container.reader import BagReader
from slipctl.cli.main import main
from slipctl.core.errors import DomainError
from slipctl.core.health import Level
from slipctl.core.offline.health_periods import HealthSample, health_periods
from test.support.synthetic import SynthRun, SynthTopic, topic_set, write_bag

ODOM = "velocity_compensator: odometry"


def _samples(name: str, rows: list[tuple[float, Level, str]]) -> list[HealthSample]:
    return [HealthSample(t, name, int(level), msg) for t, level, msg in rows]


def test_a_period_runs_from_its_first_sample_to_the_change() -> None:
    rows = [(0.0, Level.OK, "fresh"), (1.0, Level.OK, "fresh"),
            (2.0, Level.ERROR, "odometry is 0.8 s old"), (3.0, Level.ERROR, "1.8 s old"),
            (4.0, Level.ERROR, "2.8 s old"), (4.5, Level.OK, "fresh"),
            (5.5, Level.WARN, "no odometry yet"), (6.5, Level.ERROR, "x s old")]
    got = health_periods(_samples(ODOM, rows))
    assert [(p.level, p.start, p.end) for p in got] == [
        ("ERROR", 2.0, 4.5),       # ended by the OK at 4.5 s
        ("WARN", 5.5, 6.5),        # ended by the level change at 6.5 s
        ("ERROR", 6.5, 6.5)]       # still in force at the last sample
    first = got[0]
    assert first.message == "odometry is 0.8 s old" and first.other_messages == 2
    assert first.duration == pytest.approx(2.5)
    assert not first.ongoing and got[-1].ongoing


def test_statuses_are_apart_and_a_gap_cuts_a_period() -> None:
    a = _samples("mux: stop reasons", [(0.0, Level.WARN, "wheels stopped: estop"),
                                       (1.0, Level.WARN, "wheels stopped: estop"),
                                       (9.0, Level.WARN, "wheels stopped: estop")])
    b = _samples(ODOM, [(0.5, Level.ERROR, "old"), (1.5, Level.OK, "fresh")])
    got = health_periods(list(reversed(a + b)), max_gap=5.0)     # any order in
    # the 8 s silence after 1.0 s ends the first WARN there (cut), a new one from 9.0 s
    assert [(p.name, p.start, p.end, p.cut, p.ongoing) for p in got] == [
        ("mux: stop reasons", 0.0, 1.0, True, False),
        (ODOM, 0.5, 1.5, False, False),
        ("mux: stop reasons", 9.0, 9.0, False, True)]


def test_all_ok_has_no_period_and_bad_input_is_refused() -> None:
    assert health_periods(_samples(ODOM, [(0.0, Level.OK, "fresh"),
                                          (1.0, Level.OK, "fresh")])) == []
    # a non-finite time is no sample
    assert health_periods(_samples(ODOM, [(float("nan"), Level.ERROR, "old")])) == []
    with pytest.raises(DomainError, match="max_gap"):
        health_periods([], max_gap=0.0)


@dataclass(frozen=True)
class DiagRun(SynthRun):
    """The synthetic run with /diagnostics at 1 Hz: odometry stale from 3 s to 6 s."""

    def message(self, topic: str, t: float) -> Any:
        if topic != "/diagnostics":
            return super().message(topic, t)
        from builtin_interfaces.msg import Time
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

        from slipctl.core import stamps

        sec, nanosec = stamps.from_seconds(t)
        msg = DiagnosticArray()
        msg.header.stamp = Time(sec=sec, nanosec=nanosec)
        bad = 3.0 <= t < 6.0
        msg.status = [
            DiagnosticStatus(level=DiagnosticStatus.ERROR if bad else DiagnosticStatus.OK,
                             name=ODOM, message=(f"odometry is {t - 2.9:.1f} s old" if bad
                                                 else "odometry fresh")),
            DiagnosticStatus(level=DiagnosticStatus.OK, name="mux: stop reasons",
                             message="commanding")]
        return msg


@pytest.fixture(scope="module")
def diag_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("h") / "run.mcap"
    topics = [*topic_set(clock_hz=100.0, control_hz=20.0),
              SynthTopic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", 1.0)]
    write_bag(str(p), duration=10.0, run=DiagRun(), topics=topics)
    return p


def test_bag_summary_lists_the_periods(diag_bag: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    with BagReader(diag_bag) as r:
        report = health_report(r)
    assert report is not None and report["statuses"] == 2
    # samples at 0, 1, ..., 9 s: ERROR at 3, 4, 5 s, OK again at 6 s
    assert [(p["name"], p["level"], p["start_s"], p["end_s"]) for p in report["periods"]] == [
        (ODOM, "ERROR", pytest.approx(3.0), pytest.approx(6.0))]
    assert main(["bag", "summary", str(diag_bag)]) == 0
    text = capsys.readouterr().out
    assert "diagnostics:         /diagnostics: 2 statuses, 1 WARN/ERROR/STALE periods" in text
    line = next(x for x in text.splitlines() if "ERROR velocity_compensator" in x)
    assert "3.000 ..     6.000 s" in line and "odometry is 0.1 s old" in line
    assert "(+2 other messages)" in line
    assert main(["bag", "summary", str(diag_bag), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["diagnostics"]["periods"][0]["message"] == "odometry is 0.1 s old"


def test_a_bag_without_diagnostics_says_nothing_of_them(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    p = tmp_path / "plain.mcap"
    write_bag(str(p), duration=2.0, topics=topic_set(clock_hz=100.0, control_hz=20.0))
    assert main(["bag", "summary", str(p)]) == 0
    assert "diagnostics:" not in capsys.readouterr().out
