"""A speed the rover cannot reach is refused before anything starts (issue 26, item 9):
the experiment commands exit 2 with one line, ``run_closed_loop`` raises, and the path
follower refuses its ``speed`` parameter, against the rover's top speed (wheel velocity
limit x r_s, slipctl.core.rover.top_speed)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from rclpy.parameter import Parameter

from slipctl.cli.main import main as cli
from slipctl.core.rover.limits import DEFAULT_WHEEL_VELOCITY
from slipctl.core.rover.rover_file import default_rover, load_rover_file
from slipctl.core.rover.top_speed import SpeedError, top_speed, unreachable
from slipctl.experiments.engine.rover import refuse_unreachable
from slipctl.experiments.engine.runner import RunError, run_closed_loop
from slipctl.experiments.engine.spec import RunSpec
from slipctl.nodes.path_follower import PathFollowerNode
from slipctl.ros.paramspec import NodeParameterError
from test.rosutil import ros_context
from test.support.axle_rovers import write_rover

#: the slow rover's top speed: 1 rad/s wheels x r_s = r + lambda_s h = 0.1 + 0.5 * 0.015
#: (Wh11's lugs on the URDF's 0.1 m wheels) = 0.1075 m/s
TOP = 1.0 * (0.1 + 0.5 * 0.015)
LINE = re.compile(r"v_d 0\.2 m/s is above this rover's top speed 0\.10[78] m/s "
                  r"\(skid_y: wheel velocity limit 1 rad/s x r_s 0\.1075 m\); use --v-d")


@pytest.fixture
def slow(tmp_path: Path) -> Path:
    """The plain test rover with 1 rad/s wheel joints."""
    path = write_rover(tmp_path, "y")
    urdf = path.with_suffix(".urdf")
    urdf.write_text(urdf.read_text().replace('velocity="6"', 'velocity="1"'))
    return path


def test_top_speed_is_the_wheel_limit_times_r_s(slow: Path) -> None:
    top, omega, r_s = top_speed(load_rover_file(slow))
    assert (omega, r_s) == (1.0, pytest.approx(0.1075)) and top == pytest.approx(TOP)
    assert unreachable([0.1], load_rover_file(slow)) is None
    # El-Dorado II: 3 rad/s x r_s 0.097 m = 0.291 m/s, above the experiments' 0.2 m/s
    rv = default_rover()
    assert top_speed(rv) == pytest.approx((3.0 * 0.097, 3.0, 0.097))
    assert unreachable([0.2], rv) is None and unreachable([0.3], rv) is not None


def test_a_rover_without_wheel_limits_has_the_default_top_speed(tmp_path: Path) -> None:
    # a continuous joint without <limit> is valid URDF: the rover model gives it the
    # controller's omega_max (slipctl.core.rover.limits.DEFAULT_WHEEL_VELOCITY, 3 rad/s),
    # so the top speed is 3 rad/s x r_s
    path = write_rover(tmp_path, "y")
    urdf = path.with_suffix(".urdf")
    urdf.write_text(urdf.read_text().replace('<limit effort="20" velocity="6"/>', ""))
    model = load_rover_file(path)
    top, omega, r_s = top_speed(model)
    assert omega == DEFAULT_WHEEL_VELOCITY and top == pytest.approx(omega * r_s)
    assert unreachable([0.9 * top], model) is None and unreachable([1.1 * top], model)


def test_the_engine_refuses_before_the_run(slow: Path) -> None:
    with pytest.raises(SpeedError, match=LINE):
        refuse_unreachable([(0.1, str(slow)), (0.2, str(slow))])
    refuse_unreachable([(0.1, str(slow)), (0.2, None)])      # El-Dorado II reaches 0.2
    with pytest.raises(RunError, match=LINE):
        run_closed_loop(RunSpec(terrain="flat", method="M3", rover=str(slow)))


@pytest.mark.parametrize("command", [
    ["run", "--terrain", "flat", "--method", "M3"],
    ["compare", "--terrain", "flat"],
    ["table3", "--seeds", "1"],
    ["sweep", "--terrain", "flat", "--method", "M1,M3"],
    ["severity"],
])
def test_the_experiment_commands_exit_2_with_one_line(
        slow: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        command: list[str]) -> None:
    out = ["--out", str(tmp_path / "out")] if command[0] != "run" else []
    assert cli(["experiment", *command, "--rover", str(slow), *out]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and LINE.search(err[0]), err
    assert not (tmp_path / "out").exists()                    # nothing ran


def test_experiment_rovers_names_the_slow_rover(slow: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    assert cli(["experiment", "rovers", "--rovers", f"skid4,{slow}"]) == 2
    assert LINE.search(capsys.readouterr().err)


def test_the_path_follower_refuses_a_speed_its_rover_cannot_reach(slow: Path) -> None:
    with ros_context() as ctx:
        with pytest.raises(NodeParameterError, match=r"path_follower: parameter 'speed' = "
                           r"0\.2 is not allowed: speed 0\.2 m/s is above this rover's "
                           r"top speed 0\.10[78] m/s"):
            PathFollowerNode(context=ctx, parameter_overrides=[
                Parameter("rover", value=str(slow)), Parameter("speed", value=0.2)])
        node = PathFollowerNode(context=ctx, parameter_overrides=[
            Parameter("rover", value=str(slow)), Parameter("speed", value=0.1)])
        try:
            bad = node.set_parameters([Parameter("speed", value=0.15)])[0]
            assert not bad.successful and "top speed" in bad.reason
            assert node.set_parameters([Parameter("speed", value=0.105)])[0].successful
        finally:
            node.destroy_node()
        # without a rover the follower does not know one: its own bounds only
        node = PathFollowerNode(context=ctx, parameter_overrides=[
            Parameter("speed", value=0.2)])
        node.destroy_node()
