"""``velocity_compensator``: the feedforward + feedback PID of Fig. 8.

``v_c = v_d + PID(v_d - v)`` on body speed, from ``/cmd_vel`` (v_d, yaw rate) and
``/odom`` (v = twist.linear.x in base_link), published on ``/cmd_vel_compensated``
(geometry_msgs/TwistStamped stamped with the odometry sample it stepped on, the yaw
rate passed through).  It runs once per odometry message (``trigger: odom``) or
once per new ``/cmd_vel`` (``trigger: cmd_vel``, a strict chain for lockstep runs).
``enabled: false`` is the passthrough of method M2.  ``keep_curvature: true`` scales the
yaw rate by ``v_c / v_d`` (:func:`slipctl.core.control.pid.curvature_yaw_rate`), so a
turn keeps its commanded radius under slip.  The PID advances by the time
between odometry stamps (:class:`slipctl.core.inputs.timing.SampleClock`): a stamp that
goes back or a pause longer than ``restart_gap`` restarts it; a ``/cmd_vel`` older than
``input_timeout`` (the stop rule's age) counts as v_d = 0.  The motion on /odom is
``motion_type``'s (Odometry, a motion-capture PoseStamped, a visual-odometry
TwistStamped: :mod:`slipctl.ros.motion`).  Fail-safe rules: docs/safety.md.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import Twist, TwistStamped

from slipctl.core.control.pid import PidParams, VelocityCompensator, curvature_yaw_rate
from slipctl.core.errors import DomainError
from slipctl.core.inputs.odometry import OdomSample
from slipctl.core.inputs.timing import SampleClock, StepKind
from slipctl.ros import topics
from slipctl.ros.convert import handed_twist_stamped, twist_stamped_bytes, twist_values
from slipctl.ros.entry import run_nodes
from slipctl.ros.freshness import Freshness
from slipctl.ros.logs import ProblemLog, ros_seconds
from slipctl.ros.managed import ManagedNode
from slipctl.ros.motion import motion_intake, motion_specs, subscribe_motion
from slipctl.ros.paramspec import ParamSpec, declare_parameters
from slipctl.ros.rover_params import limit_specs, limits_from
from slipctl.ros.timeouts import input_timeout_spec, restart_gap_spec

LIMITS = ("max_body_speed", "max_body_rate", "max_position", "max_stamp_lead")
#: ROS parameter -> PidParams field.
PID_FIELDS = {"kp": "kp", "ki": "ki", "kd": "kd", "derivative_filter": "tau_d",
              "measurement_filter": "tau_m", "v_min": "v_min", "v_max": "v_max",
              "ramp_rate": "ramp_rate"}


def param_specs() -> list[ParamSpec]:
    """The node's parameters (the PID's from :class:`PidParams`)."""
    return [
        ParamSpec("enabled", True, "false: passthrough v_c = v_d (method M2)"),
        *(ParamSpec.from_field(PidParams, f, name) for name, f in PID_FIELDS.items()),
        ParamSpec("filter_reference", True, "true: the P and I terms compare v_d through "
                  "the measurement filter with the filtered speed (a start without a "
                  "lurch); false: the raw v_d, the law before issue 28"),
        ParamSpec("keep_curvature", False, "scale the yaw rate by v_c / v_d, so a turn "
                  "keeps its commanded radius under slip (false: the yaw rate passes "
                  "through, as in the paper's straight runs)"),
        ParamSpec("trigger", "odom", "what runs one PID step", choices=("odom", "cmd_vel")),
        input_timeout_spec(what="/cmd_vel (then v_d = 0)"),
        restart_gap_spec("the PID (between odometry stamps)"),
        *motion_specs(),
        *limit_specs(*LIMITS),
    ]


class VelocityCompensatorNode(ManagedNode):
    """Thin shell over :class:`VelocityCompensator` (managed: :mod:`slipctl.ros.managed`)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("velocity_compensator", **kwargs)

    def configure(self) -> None:
        self._params = declare_parameters(self, param_specs(), on_change=self._on_change)
        self._pid = VelocityCompensator(self._pid_params())
        self._limits = limits_from(self._params)
        self._stamps = SampleClock(float(self._params["restart_gap"]))
        self._intake = motion_intake(str(self._params["motion_type"]),
                                     float(self._params["pose_window"]), self._limits)
        self._log = ProblemLog(self)
        self._v_d = 0.0
        self._yaw_rate = 0.0
        self._cmd_rx = Freshness(self, bool(self.get_parameter("use_sim_time").value))
        self._odom: OdomSample | None = None
        self._pub = self.create_publisher(TwistStamped, topics.CMD_VEL_COMPENSATED, 10)
        # trigger odom: the newest /cmd_vel taken per step; cmd_vel: a step per message
        self._cmd = self.create_intake(Twist, topics.CMD_VEL, self._on_cmd)
        self._cmd_sub: Any = None
        self._follow_trigger(str(self._params["trigger"]))
        subscribe_motion(self, str(self._params["motion_type"]), self._on_odom)

    def _follow_trigger(self, trigger: str) -> None:
        if trigger == "cmd_vel" and self._cmd_sub is None:
            self._cmd_sub = self.create_subscription(Twist, topics.CMD_VEL, self._on_cmd,
                                                     10, raw=True)
        elif trigger != "cmd_vel" and self._cmd_sub is not None:
            self.destroy_subscription(self._cmd_sub)
            self._cmd_sub = None

    def activate(self) -> None:                  # from rest: no integral carried over
        self._pid.reset()

    def deactivate(self) -> None:                # v_c = 0 at the last odometry sample
        if self._odom is not None:
            self._pub.publish(twist_stamped_bytes(0.0, 0.0, self._odom.stamp_ns))

    def _pid_params(self, p: dict[str, Any] | None = None) -> PidParams:
        p = self._params if p is None else p
        return PidParams(kp=float(p["kp"]), ki=float(p["ki"]), kd=float(p["kd"]),
                         tau_d=float(p["derivative_filter"]),
                         tau_m=float(p["measurement_filter"]), v_min=float(p["v_min"]),
                         v_max=float(p["v_max"]), ramp_rate=float(p["ramp_rate"]),
                         filter_reference=bool(p["filter_reference"]))

    def _on_change(self, changed: dict[str, Any]) -> None:
        new = {**self._params, **changed}
        pid = VelocityCompensator(self._pid_params(new))   # raises on e.g. v_min >= v_max
        limits = limits_from(new)
        self._params, self._pid, self._limits = new, pid, limits
        self._intake.limits = limits
        self._stamps = SampleClock(float(new["restart_gap"]))
        self._follow_trigger(str(new["trigger"]))

    def _on_cmd(self, msg: Twist | bytes) -> None:
        try:
            self._v_d, self._yaw_rate = twist_values(msg, self._limits)
        except DomainError as exc:
            self._log.warn("cmd_vel", f"/cmd_vel dropped: {exc}")
            return
        self._cmd_rx.mark()
        if self._params["trigger"] == "cmd_vel" and self._odom is not None:
            self._step(self._odom)

    def _on_odom(self, msg: bytes) -> None:
        got = self._intake.take(msg, ros_seconds(self))
        if got.sample is None:
            self._log.report(got.problem)
            return
        self._odom = got.sample
        if self._params["trigger"] == "odom":
            self._step(got.sample)

    def _step(self, odom: OdomSample) -> None:
        """One PID step on odometry sample ``odom``; feedforward only without a new one."""
        if self._cmd_sub is None:
            self._cmd.poll(float(self._params["input_timeout"]))
        stale = self._cmd_rx.stale(float(self._params["input_timeout"]))
        v_d, yaw_rate = (0.0, 0.0) if stale else (self._v_d, self._yaw_rate)
        step = self._stamps.advance(odom.stamp)
        if step.kind in (StepKind.BACK, StepKind.GAP):
            self._log.warn(f"restart-{step.kind.value}", "odometry stamp "
                           + ("went back" if step.kind is StepKind.BACK else
                              f"jumped ahead by more than {self._stamps.max_gap:g} s")
                           + f" (now {odom.stamp:.6f} s): PID restarted")
        if step.restart:
            self._pid.reset()
        if step.kind is StepKind.STEP:
            v_c = self._pid.update(v_d, odom.v_body[0], step.dt,
                                   enabled=bool(self._params["enabled"])).v_c
        else:
            v_c = self._pid.feedforward(v_d, odom.v_body[0])
        if self._params["keep_curvature"]:
            yaw_rate = curvature_yaw_rate(yaw_rate, v_d, v_c)
        # in process: the values to the IK, whose callback runs the command path, first
        self._pub.publish(handed_twist_stamped(self._pub, v_c, yaw_rate, odom.stamp_ns))


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl velocity_compensator``."""
    return run_nodes([VelocityCompensatorNode], args)
