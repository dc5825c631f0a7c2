"""Rovers described as others describe them (issue 26): the corpus of
test/support/rover_corpus.py, each written by the test.

For every corpus rover:

* ``slipctl rover check --json`` understands it as intended: its wheels, steered wheels,
  passive and held joints, differential, base link and mass (the URDF's own sum), with
  the warnings the pattern calls for;
* in the closed loop (the sim bridge in lockstep with the rover file, the controller
  nodes with the same file, the path follower and the recorder), M1 and M3 run on flat
  and on bumped ground at a v_d the rover can reach; M3 holds v_d within 5 % and is
  faster than M1.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path

import pytest

from slipctl.cli.main import main
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.runner import run_closed_loop
from slipctl.experiments.engine.spec import RunSpec
from test.support.rover_corpus import CORPUS, PATTERNS, CorpusRover, corpus_rover

NAMES = [c.name for c in CORPUS]
TERRAINS = ("flat", "bumped_unsymmetrical")
#: Short runs as in test_rovers_closed_loop: 3.5 s of run-up at 0.15 m/s before the window
#: (the compensator's filters and the rate limiter settle), then the window over the
#: bumped terrain's first two bumps (x = 1.9 and 2.7 m).
STRAIGHT = {"start_x": 0.8, "x_end": 3.0, "x_from": 1.5, "x_to": 2.9, "t_limit": 45.0}


def test_the_corpus_covers_every_pattern() -> None:
    covered = {p for c in CORPUS for p in c.patterns}
    assert covered == set(PATTERNS)
    assert len(CORPUS) >= 8 and len(set(NAMES)) == len(NAMES)


@pytest.fixture(scope="module")
def corpus_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("corpus")


def _check(c: CorpusRover, folder: Path, capsys: pytest.CaptureFixture[str]) -> dict:
    path = c.write(folder)
    capsys.readouterr()
    assert main(["rover", "check", str(path), "--json"]) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("name", NAMES)
def test_rover_check_understands_it(name: str, corpus_dir: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    c = corpus_rover(name)
    got, want = _check(c, corpus_dir, capsys), c.expect
    assert got["base_link"] == want.base_link
    assert len(got["wheels"]) == want.wheels
    assert len(got["steering_joints"]) == want.steered
    assert sorted(got["passive_joints"]) == sorted(want.passive)
    assert sorted(got["held_joints"]) == sorted(want.held)
    diff = got["differential"]
    assert (None if diff is None else tuple(diff)) == want.differential
    # the URDF's own masses: a link without <inertial> weighs nothing (URDF spec)
    assert got["mass"] == pytest.approx(want.mass, rel=1e-9)
    for w in got["wheels"]:
        assert w["radius"] == pytest.approx(0.1, rel=1e-9)
        # every wheel rolls on the ground plane: centre below the body
        assert w["position"][2] < 0.0
    for text in want.warnings:
        assert any(text in line for line in got["warnings"]), (text, got["warnings"])
    assert got["rigid"] == want.rigid
    if want.fixed:
        assert set(want.fixed) <= set(got["fixed_on_chains"])


def test_rover_check_says_fixed_rockers_make_a_rigid_rover(
        corpus_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = corpus_rover("fixed_rockers4").write(corpus_dir)
    capsys.readouterr()
    assert main(["rover", "check", str(path)]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if "suspension" in ln)
    assert "rigid rover" in line and "rocker_left_joint" in line and "rocker_right_joint" in line


@pytest.fixture(scope="module")
def runs(corpus_dir: Path) -> Callable[[str, str], dict[str, RunResult]]:
    """(rover, terrain) -> method -> result; each pair run once, when a test first asks."""
    done: dict[tuple[str, str], dict[str, RunResult]] = {}
    bags = corpus_dir / "bags"

    def get(name: str, terrain: str) -> dict[str, RunResult]:
        if (name, terrain) not in done:
            c = corpus_rover(name)
            path = c.write(corpus_dir)
            out = {}
            for m in ("M1", "M3"):
                spec = RunSpec(method=m, rover=str(path), terrain=terrain, v_d=c.v_d,
                               domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                               **STRAIGHT)  # type: ignore[arg-type]
                out[m] = run_closed_loop(spec.placed(bag=str(bags / f"{name}_{spec.label}.mcap")))
                assert out[m].ok, (name, terrain, m, out[m].status, out[m].error,
                                   out[m].final_x)
            done[(name, terrain)] = out
        return done[(name, terrain)]
    return get


@pytest.mark.slow
@pytest.mark.parametrize("terrain", TERRAINS)
@pytest.mark.parametrize("name", NAMES)
def test_m3_holds_v_d_and_beats_m1(name: str, terrain: str,
                                   runs: Callable[[str, str], dict[str, RunResult]]) -> None:
    by = runs(name, terrain)
    v_d = corpus_rover(name).v_d
    m1, m3 = by["M1"].metrics, by["M3"].metrics
    assert m1.mean_speed is not None and m3.mean_speed is not None
    # Fig. 8's PID compensates the slip: the window's mean speed within 5 % of v_d
    assert m3.mean_speed == pytest.approx(v_d, rel=0.05), (name, terrain, m3)
    # M1 turns the wheels at v_d / r_s and loses its slip, v_d (1 - s) with s > 0 on this
    # soil: M3 is the faster over the same window
    assert m1.mean_speed < m3.mean_speed, (name, terrain, m1, m3)
    t1, t3 = m1.time, m3.time
    assert t1 is not None and t3 is not None and t3 < t1


def _broken(folder: Path, what: str) -> Path:
    """A corpus rover file broken as ``what`` says."""
    if what == "missing mesh":
        path = corpus_rover("mesh4").write(folder)
        (path.parent / "src" / "corpus_mesh4" / "meshes" / "body.stl").unlink()
    elif what == "missing package":
        path = corpus_rover("rocker_skid4").write(folder)
        path.write_text(path.read_text().replace("corpus_skid: src/corpus_skid",
                                                 "corpus_other: src/corpus_skid"))
    elif what == "cycle":
        path = corpus_rover("neg_y4").write(folder)
        urdf = path.parent / "rover.urdf"
        urdf.write_text(urdf.read_text().replace(
            "</robot>", '  <joint name="loop_joint" type="fixed"><parent link="fl_wheel_link"/>'
            '<child link="base_link"/></joint>\n</robot>'))
    else:   # a wheel whose axle is undefined: its cylinder lies across its joint axis
        path = corpus_rover("mesh4").write(folder)
        urdf = path.parent / "rover.urdf"
        text = urdf.read_text()
        i = text.index('<joint name="fl_wheel_joint"')
        urdf.write_text(text[:i] + text[i:].replace('<axis xyz="0 1 0"/>', '<axis xyz="0 0 1"/>',
                                                    1))
    return path


BROKEN = {"missing mesh": "body.stl", "missing package": "corpus_skid",
          "cycle": "loop", "undefined axle": "fl_wheel_joint"}


@pytest.mark.parametrize("what", sorted(BROKEN))
def test_a_broken_description_is_one_line_and_no_node_starts(
        what: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rclpy.parameter import Parameter

    from sim_bridge.node import SimBridgeNode
    from slipctl.nodes.controller import CONTROLLER_NODES
    from slipctl.ros.paramspec import NodeParameterError
    from test.rosutil import ros_context

    path = _broken(tmp_path, what)
    capsys.readouterr()
    assert main(["rover", "check", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # one line, naming the element (no traceback)
    assert len(err) == 1 and BROKEN[what] in err[0] and "Traceback" not in err[0], err
    with ros_context() as ctx:
        for cls in (*CONTROLLER_NODES, SimBridgeNode):
            if cls.__name__.startswith("Velocity"):
                continue            # the compensator reads no rover
            with pytest.raises(NodeParameterError, match=BROKEN[what]):
                cls(context=ctx, parameter_overrides=[Parameter("rover", value=str(path))])
