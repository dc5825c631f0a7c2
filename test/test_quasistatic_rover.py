"""The planar quasi-static model of a rover file (Eq. 7-11 on the rover's own geometry)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from slipctl.core.quasistatic.conditions import (
    BUMP_CONTACT_DEG,
    TABLE2_SLOPE_DEG,
    bump_pose,
    equal_vs_optimum,
    slope_pose,
)
from slipctl.core.quasistatic.from_rover import (
    PlanarFromRover,
    PlanarTopologyError,
    default_planar,
    planar_from_rover,
)
from slipctl.core.rover.rover_file import load_rover_file, rover_from_mapping
from slipctl.paths import config_dir

ROVERS = config_dir() / "rovers"
SHIPPED = ("eldorado2", "rocker_bogie6", "skid4")
#: Largest excess work of equal slip over the Eq. 11 optimum accepted on the standard
#: bump pose [-]. Measured (docs/rovers.md table): 0.05 % El-Dorado II, 0.26 %
#: rocker_bogie6, 0.15 % skid4; the paper's Fig. 7 gap is 0.1 % (68.94 vs 68.87 J).
#: 1 % keeps "equal slip is sub-optimal, and close" without pinning the figures.
EXCESS_MAX = 0.01


@pytest.fixture(scope="module")
def planar() -> dict[str, PlanarFromRover]:
    return {n: planar_from_rover(load_rover_file(ROVERS / f"{n}.yaml")) for n in SHIPPED}


def test_eldorado2_planar_model_is_the_urdfs(planar: dict[str, PlanarFromRover]) -> None:
    got = planar["eldorado2"].planar
    assert got.wheel_x == pytest.approx((0.25, -0.25), abs=1e-12)   # (+l, -l) of the URDF
    assert got.wheel_z == () and got.joints == ()   # one rigid link, wheels on its line
    assert got.weight == pytest.approx(40.0 * 9.81, rel=1e-12)       # 40 kg * 9.81
    assert got.t_max == 15.0                        # the URDF's wheel effort limit
    assert (got.wheel.name, got.soil.name, got.wheels_per_axle) == (
        "ElDoradoII", "lunar_regolith_sim_ishigami2007_fig7cal", 2)
    # COM above the wheel-centre line, from the URDF's inertials: body 24 kg at
    # h + 0.05, rockers 2 x 2 kg at h, steering brackets 4 x 1 kg at h - 0.1 (their
    # centre 0.1 m below the steering joint), wheels 4 x 2 kg at 0; h = 0.20 m:
    # (24 * 0.25 + 4 * 0.20 + 4 * 0.10) / 40 = 0.18 m.  (The deleted preset put the
    # brackets at their joints: 0.19 m; docs/quasistatic.md gives what that moved.)
    assert got.com == pytest.approx((0.0, (24 * 0.25 + 4 * 0.20 + 4 * 0.10) / 40), abs=1e-12)
    assert planar["eldorado2"].axles == (("wheel_1_joint", "wheel_4_joint"),
                                         ("wheel_2_joint", "wheel_3_joint"))
    assert planar["eldorado2"].rockers == ("rocker_left_joint", "rocker_right_joint")
    # the default planar model is this one, built once from the default rover
    assert default_planar() is default_planar()
    assert default_planar().planar == got


def test_rocker_bogie6_has_three_axles_two_slip_dof(
        planar: dict[str, PlanarFromRover]) -> None:
    p = planar["rocker_bogie6"]
    assert p.n_s == 3 and p.dof.slip_dof == 2 and p.dof.n_joints == 1   # Eq. 7-8
    assert p.axles == (("wheel_fl_joint", "wheel_fr_joint"),
                       ("wheel_ml_joint", "wheel_mr_joint"),
                       ("wheel_rl_joint", "wheel_rr_joint"))
    assert p.rockers == ("rocker_l_joint", "rocker_r_joint")
    assert p.bogies == (("bogie_l_joint", "bogie_r_joint"),)
    rv = p.planar
    # wheel centres (URDF): front 0.267, middle -0.09 + 0.09 = 0, rear -0.09 - 0.177
    assert rv.wheel_x == pytest.approx((0.267, 0.0, -0.267), abs=1e-12)
    (bogie,) = rv.joints
    assert bogie.wheels == (1, 2)
    # bogie pivot at z = -0.06 in base_link; the wheel line at -0.04 - 0.13 = -0.17
    assert bogie.pivot == pytest.approx((-0.09, 0.11), abs=1e-12)
    # both bogies with what hangs on them: bogie 0.35, middle wheel 0.35, rear steering
    # 0.25, rear wheel 0.35 kg, twice
    assert bogie.weight == pytest.approx(2 * 1.3 * 9.81, rel=1e-12)
    assert rv.t_max == 3.0 and rv.wheels_per_axle == 2
    assert planar["skid4"].n_s == 2 and planar["skid4"].dof.slip_dof == 1
    assert planar["skid4"].rockers == () and planar["skid4"].planar.joints == ()


@pytest.mark.parametrize("name", SHIPPED)
def test_equal_slip_is_within_a_percent_of_the_optimum_on_the_bump(
        name: str, planar: dict[str, PlanarFromRover]) -> None:
    rv = planar[name].planar
    r = equal_vs_optimum(rv, bump_pose(rv.n_s), f"bump {BUMP_CONTACT_DEG:g} deg")
    assert r.ok, r.message
    assert r.equal.state is not None and r.optimum.state is not None
    assert np.ptp(r.equal.state.slips) == pytest.approx(0.0, abs=1e-12)
    assert r.optimum.state.residual <= 1e-8           # the optimum is an equilibrium
    # the optimum uses its n_s - 1 DOF: its slips differ (front slips more, it climbs)
    assert r.optimum.state.slips[0] > r.optimum.state.slips[-1] + 1e-3
    assert r.excess is not None and 0.0 < r.excess <= EXCESS_MAX


def test_a_condition_the_rover_cannot_meet_is_a_message(
        planar: dict[str, PlanarFromRover]) -> None:
    # the 75 mm wheels on HIT-LSS1 fall short of the 12 deg slope force (measured at
    # 98 % slip: 8.7 of 22 N short); said, not raised
    r = equal_vs_optimum(planar["rocker_bogie6"].planar, slope_pose(3, TABLE2_SLOPE_DEG))
    assert not r.ok and r.ratio is None and r.excess is None
    assert "cannot climb" in r.message
    with pytest.raises(ValueError, match="slope = 75"):
        slope_pose(3, 75.0)


# --------------------------------------------------------------------- bad topology

def _variant(tmp: Path, name: str, urdf_edit: Any = None, **keys: Any) -> PlanarFromRover:
    """The shipped rover ``name`` with its URDF text edited and its file's keys replaced
    (a key given as None is dropped)."""
    data = yaml.safe_load((ROVERS / f"{name}.yaml").read_text())["rover"]
    text = (ROVERS / data["urdf"]).read_text()
    (tmp / "v.urdf").write_text(urdf_edit(text) if urdf_edit else text)
    data["urdf"] = "v.urdf"
    for k, v in keys.items():
        if v is None:
            data.pop(k, None)
        else:
            data[k] = v
    return planar_from_rover(rover_from_mapping(data, tmp))


def _joint_block(text: str, joint: str, old: str, new: str) -> str:
    start = text.index(f'<joint name="{joint}"')
    end = text.index("</joint>", start)
    block = text[start:end]
    assert old in block
    return text[:start] + block.replace(old, new) + text[end:]


def test_unplanar_topologies_are_refused_naming_the_element(tmp_path: Path) -> None:
    assert _variant(tmp_path, "rocker_bogie6").n_s == 3            # the unedited file passes
    cases = [
        # a bogie that rolls instead of pitching
        (dict(urdf_edit=lambda t: _joint_block(t, "bogie_l_joint", 'axis xyz="0 1 0"',
                                               'axis xyz="1 0 0"')),
         r"passive joint 'bogie_l_joint' turns about \(1, 0, 0\).*no planar meaning"),
        # a sliding bogie
        (dict(urdf_edit=lambda t: _joint_block(t, "bogie_l_joint", 'type="revolute"',
                                               'type="prismatic"')),
         r"passive joint 'bogie_l_joint' slides"),
        # rockers without the differential: the body pitch is free
        (dict(differential=None),
         r"passive joint 'rocker_l_joint' carries the whole side but no differential"),
        # bogies locked: three axles on one rigid rocker are statically indeterminate
        (dict(passive_joints=["rocker_l_joint", "rocker_r_joint"],
              held_joints=["bogie_l_joint", "bogie_r_joint"]),
         r"3 wheels per side \(wheel_fl_joint, wheel_ml_joint, wheel_rl_joint\) on bogie "
         r"joints \[\]: 0 joints for 3 wheels"),
        # a pivot under one wheel (the front steering joint turned into a free pitch
        # joint)
        (dict(urdf_edit=lambda t: _joint_block(
            _joint_block(t, "steering_fl_joint", 'axis xyz="0 0 1"', 'axis xyz="0 1 0"'),
            "steering_fl_joint", 'effort="5"', 'effort="0"')),
         r"passive joint 'steering_fl_joint' carries only wheel 'wheel_fl_joint'"),
    ]
    # a wheel joint without an effort limit used to be refused here (no T_max for Eq. 11);
    # the rover model now gives it the documented default (issue 26, item 3), so Eq. 11
    # reads that
    from slipctl.core.rover.limits import DEFAULT_WHEEL_EFFORT

    p = _variant(tmp_path, "rocker_bogie6", limits={"wheel_rl_joint": {"effort": 0.0}})
    assert p.planar.t_max == pytest.approx(min(3.0, DEFAULT_WHEEL_EFFORT))
    for kw, pattern in cases:
        with pytest.raises(PlanarTopologyError, match=pattern):
            _variant(tmp_path, "rocker_bogie6", **kw)
    # sides that do not mirror, and a wheel on the mid-plane (skid4)
    with pytest.raises(PlanarTopologyError,
                       match=r"left wheel 'wheel_fl_joint' .* right wheel 'wheel_fr_joint'"):
        _variant(tmp_path, "skid4", urdf_edit=lambda t: _joint_block(
            t, "wheel_fl_joint", 'xyz="0.256 0.2854', 'xyz="0.3 0.2854'))
    with pytest.raises(PlanarTopologyError,
                       match=r"wheel 'wheel_fl_joint' lies on the mid-plane"):
        _variant(tmp_path, "skid4", urdf_edit=lambda t: _joint_block(
            t, "wheel_fl_joint", 'xyz="0.256 0.2854', 'xyz="0.256 0'))
    # the middle axle 0.1 m above the front-rear wheel line (> 5 % of 0.534 m)
    with pytest.raises(PlanarTopologyError, match=r"wheel 'wheel_ml_joint' is 0.1 m off"):
        _variant(tmp_path, "rocker_bogie6", urdf_edit=lambda t: re.sub(
            r'xyz="0.09 (-?0.056) -0.11"', r'xyz="0.09 \g<1> -0.01"', t))


def test_uniform_slope_moves_every_wheel_with_the_body() -> None:
    # the planar frame is consistent: on a uniform slope every wheel-centre speed equals
    # the body's (speed ratios 1, Eq. 9), for the 6-wheel model with its real bogie pivot
    from slipctl.core.quasistatic.model import QuasiStaticModel

    rv = planar_from_rover(load_rover_file(ROVERS / "rocker_bogie6.yaml")).planar
    c = QuasiStaticModel(rv).speed_ratios(slope_pose(3, 9.0))
    np.testing.assert_allclose(c, 1.0, atol=1e-12)


def test_equal_slip_takes_the_physical_root_not_one_below_lift_off(
        planar: dict[str, PlanarFromRover]) -> None:
    # rocker_bogie6 on 4 deg: the traction residual also crosses zero at s = -0.54, where
    # the front and rear axles would need pulling loads (the continuation below lift-off);
    # the forward solve once returned that point as "no equilibrium". The physical root
    # (measured s = 0.339, every load > 0) is an equilibrium, and the optimum's
    # neighbour: the optimum's work is within 0.1 % below it (measured 0.084 %).
    rv = planar["rocker_bogie6"].planar
    r = equal_vs_optimum(rv, slope_pose(3, 4.0))
    assert r.ok, r.message
    assert r.equal.state is not None and np.all(r.equal.state.F_N > 0.0)
    assert 0.2 < r.equal.state.slips[0] < 0.5
    assert r.excess is not None and 0.0 < r.excess < 1e-3


def test_rover_table_gives_dof_and_m2_excess_per_rover(tmp_path: Path) -> None:
    from slipctl.cli.rover import quasistatic_table

    bad = tmp_path / "bad.yaml"        # rocker_bogie6 without its differential
    data = yaml.safe_load((ROVERS / "rocker_bogie6.yaml").read_text())
    del data["rover"]["differential"]
    data["rover"]["urdf"] = str(ROVERS / "rocker_bogie6.urdf")
    bad.write_text(yaml.safe_dump(data))
    text = quasistatic_table([ROVERS / "rocker_bogie6.yaml", bad])
    rows = [r for r in text.splitlines() if r.startswith("| rocker_bogie6 |")]
    assert len(rows) == 2
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert cells[1:4] == ["3", "2", "1"]               # n_s, slip DOF, bogies
    assert cells[4] == "cannot climb"                   # 12 deg, see above
    excess = float(cells[9].removesuffix(" %"))         # the bump: measured +0.26 %
    assert 0.0 < excess <= 100 * EXCESS_MAX
    assert "no planar model" in rows[1]
    assert "rocker_bogie6: no planar model: " in text and "'rocker_l_joint'" in text
