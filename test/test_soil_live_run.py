"""The soil_estimator node in a live simulated run (issue 30): the study's ``slope`` case
(El-Dorado II, RATIO 1.5, a 12 deg slope after a 0.6 m run-up, on a soil that is not a
preset) runs in lockstep through the whole graph while the node, in a context of its own
on the same ROS domain, estimates from the live ``/odom`` and ``/joint_states``."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from slipctl.core.rover.rover_file import default_rover
from slipctl.experiments.engine.runner import run_closed_loop
from slipctl.experiments.engine.spec import RunSpec
from slipctl.experiments.studies.soil_id import CASES, GOALS, truth_rover_file, truth_soil
from slipctl.nodes.soil_estimator import SoilEstimatorNode
from test.rosutil import Collector, make_executor, ros_context, spin_for

#: Simulated seconds of the climb: the node identified from 1.18 m (about 20 s) in the
#: hand-made run of docs/soil.md; 35 s leave it time for one more fit or two.
T_LIMIT = 35.0


@pytest.mark.slow
def test_the_node_identifies_the_soil_of_a_live_simulated_climb(own_domain: int,
                                                                 tmp_path: Path) -> None:
    prior = default_rover()
    case = CASES["slope"]
    truth = truth_soil(prior.soil, case)
    spec = RunSpec(terrain=case.terrain, method="RATIO", ratio=case.ratio, x_end=case.x_end,
                   t_limit=T_LIMIT, rover=str(truth_rover_file(tmp_path, truth)),
                   domain_id=own_domain)
    outcome: dict[str, Any] = {}

    def run() -> None:
        try:
            outcome["run"] = run_closed_loop(spec)
        except Exception as exc:  # reported by the assertion below
            outcome["error"] = exc

    with ros_context() as ctx:
        # the shipped rover file: its soil is the prior, the simulator's soil the truth
        node = SoilEstimatorNode(context=ctx, parameter_overrides=[
            Parameter("use_sim_time", value=True)])
        watch = Node("soil_watch", context=ctx)
        soil = Collector(watch, String, "/soil_estimator/soil")
        ex = make_executor(ctx, node, watch)
        sim = threading.Thread(target=run, name="closed_loop", daemon=True)
        try:
            sim.start()
            while sim.is_alive():
                spin_for(ex, 0.2)
            spin_for(ex, 2.5)           # the last fit under way, then a tick
        finally:
            ex.shutdown()
            node.destroy_node()
            watch.destroy_node()
    assert "error" not in outcome, outcome.get("error")
    records = [json.loads(m.data) for m in soil.msgs]
    assert records
    last = records[-1]
    assert last["status"] == "identified", last
    p = last["parameters"]
    # issue 30's goals: phi within 5 %, K within 15 %, torque within 5 % RMS (the
    # simulator's own efforts, no noise added: the hand-made run got +1.4 %, -6.7 %, 0.9 %)
    assert p["phi"]["value"] == pytest.approx(truth.phi, rel=GOALS["phi"])
    assert p["K"]["value"] == pytest.approx(truth.K, rel=GOALS["K"])
    assert last["torque_rms_relative"] < GOALS["torque"]
    first = next(r for r in records if r["status"] == "identified")
    print(f"identified from {first['distance_m']:.2f} m; at the end ({last['distance_m']:.2f}"
          f" m, {last['instants']} instants): phi {p['phi']['value']:.4f} "
          f"({p['phi']['value'] / truth.phi - 1:+.1%}), K {p['K']['value']:.5f} "
          f"({p['K']['value'] / truth.K - 1:+.1%}), torque RMS "
          f"{last['torque_rms_relative']:.1%}")
