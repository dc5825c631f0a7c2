"""Managed (lifecycle) bring-up of a node: :class:`ManagedNode` over rclpy's LifecycleNode.

A subclass supplies what the node builds and does, and the base keeps the standard
state machine (unconfigured, inactive, active, finalized) and its services
(``/NODE/change_state``, ``get_state``, ``get_available_states``,
``get_available_transitions``, ``get_transition_graph``):

* :meth:`ManagedNode.configure` checks the rover and the parameters and builds the
  core objects, the publishers, subscriptions, timers and services.  A refusal is a
  :class:`~slipctl.core.errors.DomainError` (a
  :class:`~slipctl.ros.paramspec.NodeParameterError`, a rover file's error): the
  transition returns FAILURE, the reason is logged in one line and the node is left
  unconfigured, everything the attempt made undone (it may be configured again).
* activate: the publishers made in configure are lifecycle publishers, on from here
  (:meth:`ManagedNode.activate` may do more); the timers and the subscriptions
  configure made run from here on (inactive, a message is dropped on arrival: the
  node neither computes nor logs; a subscription made with ``when_inactive=True``,
  the rover's ``/robot_description``, is always taken).
* :meth:`ManagedNode.deactivate` sends what stops the rover (the mux: zero wheel
  speeds) while the publishers are still on; they, the timers and the subscriptions
  are off after it.
* cleanup and shutdown destroy what configure made (:meth:`ManagedNode.cleanup` drops
  the rest); shutdown from active deactivates first.

The parameter ``managed`` (default false) chooses the bring-up: false, the node
configures and activates itself in its constructor (``ros2 run slipctl controller``
as before; a refusal is raised, as a constructor's was, and the program exits 2);
true, it waits in unconfigured for a lifecycle manager.  A transition asked out of
order (activate while unconfigured) is refused, success false, with one line saying
the state the node is in and the transitions it has.  Parameters declared by
configure stay declared through cleanup (a second configure reads their values then),
so a refused value can be corrected with ``ros2 param set`` and configure asked again.

The node's lifecycle state is a status on ``/diagnostics`` (``NODE: lifecycle``,
:mod:`slipctl.ros.diagnostics`), published in every state; configured, the node's other
concerns too (:class:`slipctl.ros.node_health.NodeHealth`: the inputs' freshness,
problems, stop reasons, saturation, the rover in force, the clock), from what the base
sees of the subscriptions, publishers and logs configure made and from the
``health_statuses()`` of the objects the node holds.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lifecycle_msgs.msg import State
from lifecycle_msgs.srv import ChangeState
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter

from slipctl.core.errors import DomainError
from slipctl.core.health import Level
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.rover.driven import DrivenRover
from slipctl.ros import shared_intake
from slipctl.ros.diagnostics import DiagnosticsPublisher
from slipctl.ros.inprocess import InProcessBus, Reader, joined, shared_qos
from slipctl.ros.intake import LatestIntake, drop_copies
from slipctl.ros.node_health import NodeHealth
from slipctl.ros.paramspec import ParamSpec, declare_parameters
from slipctl.ros.rover_source import FOLLOW, DescriptionWatch, driven_rover_param
from slipctl.ros.sensor_guard import GuardedSensor

SUCCESS, FAILURE, ERROR = (TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE,
                           TransitionCallbackReturn.ERROR)

#: The bring-up parameter every managed node has.
MANAGED = ParamSpec("managed", False, "true: wait for the lifecycle services (configure, "
                    "activate, ...); false: configure and activate at start", read_only=True)

#: What each entity kind made in configure is destroyed with.
_DESTROY = {"publisher": "destroy_lifecycle_publisher", "subscription": "destroy_subscription",
            "timer": "destroy_timer", "service": "destroy_service", "client": "destroy_client",
            "intake": "destroy_intake"}


class ManagedNode(LifecycleNode):
    """A lifecycle node whose subclass builds in :meth:`configure` (see the module
    docstring).  A subclass's ``__init__`` calls ``super().__init__(name, **kwargs)``
    and nothing else: unmanaged, the base configures and activates it there."""

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        self._building = False          # from configure to cleanup: made entities are its
        self._made: list[tuple[str, Any]] = []
        self._param_callbacks: list[Callable[..., Any]] = []
        self._active = False                        # the subscriptions' gate
        #: the in-process shortcut this node is on (slipctl.ros.inprocess), or None
        self.bus: InProcessBus | None = joined()
        self._readers: dict[Any, Reader] = {}
        #: the node's shares of the process's sensor readers (/diagnostics: their drops)
        self.sensor_intake = shared_intake.SensorTaps()
        super().__init__(node_name, **kwargs)
        #: the reason of the last refused configure (None: none refused)
        self.refusal: BaseException | None = None
        self.managed = False
        self.managed = bool(declare_parameters(self, [MANAGED])["managed"])
        self.diagnostics = DiagnosticsPublisher(self, refresh=self._lifecycle_status)
        self.health = NodeHealth(self, self.diagnostics.board)
        # the standard service, with out-of-order requests refused in one line
        self._standard_change = self._service_change_state.callback
        self._service_change_state.callback = self._on_change_state
        if not self.managed:
            if self.trigger_configure() is not SUCCESS:
                assert self.refusal is not None
                raise self.refusal
            self.trigger_activate()

    # --------------------------------------------------------------- subclass hooks
    def configure(self) -> None:
        """Check the parameters and the rover, build the core objects and the ROS
        entities; raise a DomainError to refuse."""

    def activate(self) -> None:
        """Start commanding (the lifecycle publishers are on already)."""

    def deactivate(self) -> None:
        """Stop the rover (publish the zero command now: the publishers are still on)."""

    def cleanup(self) -> None:
        """Drop the core objects (the ROS entities configure made are destroyed after)."""

    def rover_in_force(self, spec: str, on_rover: Callable[[DrivenRover], None],
                       current: Callable[[], DrivenRover],
                       joints: Callable[[], JointHistory] | None = None,
                       warm_up: bool = True) -> DrivenRover:
        """The rover of parameter ``rover`` = ``spec``
        (:func:`~slipctl.ros.rover_source.driven_rover_param`: a bad file refuses
        configure); without one the default rover, and from here the driver's
        ``/robot_description`` watched (:class:`~slipctl.ros.rover_source.DescriptionWatch`,
        also while inactive; ``follow_robot_description``): ``on_rover(rover)`` for a
        new rover, ``current()`` the rover driven now, ``joints()`` the node's joint
        samples (whether the rover is at rest, and the joint-state check; without: the
        watch's own); the mux's StopLog (``health.stop_log``) says whether it commands;
        ``warm_up``: the rovers' kernels loaded at once (the mux: never, it calls none)."""
        follow = bool(declare_parameters(self, [FOLLOW])[FOLLOW.name])

        def commanding() -> bool:                 # the mux's wheels not at zero
            stops = self.health.stop_log
            return stops is not None and not stops.stopped

        rover = driven_rover_param(self.get_name(), spec, warm_up)
        self.health.rover = (rover.name, f"rover:={spec}" if spec else
                             "the default rover until /robot_description describes another")
        self.description: DescriptionWatch | None = None
        if not spec:
            self.description = DescriptionWatch(
                self, on_rover, current, always=True, follow=follow,
                active=self._is_active, commanding=commanding, joints=joints)
            self.description.warm_up = warm_up
        return rover

    # ---------------------------------------------------------------- the state
    @property
    def state(self) -> str:
        """The lifecycle state's label (``unconfigured``, ``inactive``, ``active``, ...)."""
        return str(self._state_machine.current_state[1])

    def transitions(self) -> dict[str, int]:
        """The transitions available now: label -> id."""
        return {label: tid for tid, label, *_ in self._state_machine.available_transitions}

    def _lifecycle_status(self) -> None:
        name, state = self.get_name(), self.state
        if state == "active":
            level, text = Level.OK, "active: commanding"
        elif state == "inactive":
            level, text = Level.WARN, (f"inactive: not commanding; activate it (ros2 "
                                       f"lifecycle set /{name} activate)")
        elif state == "unconfigured" and self.refusal is not None:
            level, text = Level.ERROR, (f"unconfigured, configure refused: {self.refusal}; "
                                        "correct it and configure again")
        elif state == "unconfigured":
            level, text = Level.WARN, (f"unconfigured: configure it (ros2 lifecycle set "
                                       f"/{name} configure)")
        else:
            level, text = Level.WARN, f"{state}: not commanding"
        self.diagnostics.board.set("lifecycle", level, text, state=state,
                                   managed=self.managed)
        if state in ("inactive", "active"):
            watch = getattr(self, "description", None)
            if watch is not None:
                watch.poll()                          # a description waiting for a stop
            self.health.refresh(self._health_sources())

    def _health_sources(self) -> list[Any]:
        """The node and the objects it holds that report ``health_statuses()``."""
        found = [v for v in vars(self).values() if hasattr(v, "health_statuses")]
        return [self, *found] if hasattr(self, "health_statuses") else found

    def _on_change_state(self, request: ChangeState.Request,
                         response: ChangeState.Response) -> ChangeState.Response:
        have = self.transitions()
        asked = request.transition.label or next(
            (label for label, tid in have.items() if tid == request.transition.id),
            str(request.transition.id))
        if asked not in have or (request.transition.label == "" and
                                 have[asked] != request.transition.id):
            self.get_logger().warning(
                f"transition {asked!r} refused: the node is {self.state} (it can: "
                f"{', '.join(sorted(have)) or 'nothing'})")
            response.success = False
            return response
        response = self._standard_change(request, response)
        self._lifecycle_status()
        return response

    # --------------------------------------------------------------- transitions
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._building = True
        try:
            self.configure()
        except DomainError as exc:
            self._release()
            self.refusal = exc
            if self.managed:                      # unmanaged, the program says it
                self.get_logger().error(f"configure refused: {exc}")
            return FAILURE
        except Exception as exc:                  # a defect: shown, and the node unconfigured
            self._release()
            self.refusal = exc
            self.get_logger().error(f"configure failed: {type(exc).__name__}: {exc}")
            return ERROR
        self.refusal = None
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        done = super().on_activate(state)               # the publishers on
        self.activate()
        for timer in self._made_timers():
            timer.reset()
        self._active = True
        return done

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.deactivate()
        self._active = False
        for timer in self._made_timers():
            timer.cancel()
        return super().on_deactivate(state)              # the publishers off

    def _made_timers(self) -> list[Any]:
        return [entity for kind, entity in self._made if kind == "timer"]

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.cleanup()
        self._release()
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if state.state_id == State.PRIMARY_STATE_ACTIVE:
            self.on_deactivate(state)
        if state.state_id in (State.PRIMARY_STATE_ACTIVE, State.PRIMARY_STATE_INACTIVE):
            self.cleanup()
        self._release()
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return SUCCESS                                   # back to unconfigured

    def _release(self) -> None:
        """Destroy what configure made, last made first; remove its parameter callbacks."""
        self._building = False
        self.health.forget()
        made, self._made = self._made, []
        for kind, entity in reversed(made):
            getattr(self, _DESTROY[kind])(entity)
        for callback in self._param_callbacks:
            self.remove_on_set_parameters_callback(callback)
        self._param_callbacks.clear()

    # ------------------------------------- what configure makes is configure's
    def _own(self, kind: str, entity: Any) -> Any:
        if self._building:
            self._made.append((kind, entity))
            if kind == "timer" and not self._active:
                entity.cancel()                       # runs from activate on
        return entity

    def _is_active(self) -> bool:
        return self._active

    def create_publisher(self, *args: Any, **kwargs: Any) -> Any:
        if getattr(self, "_building", False):
            publisher = self.health.count(self.create_lifecycle_publisher(*args, **kwargs))
            return self._own("publisher", publisher if self.bus is None
                             else self.bus.share(publisher))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, msg_type: Any, topic: str,
                            callback: Callable[[Any], None], qos_profile: Any, *,
                            when_inactive: bool = False, **kwargs: Any) -> Any:
        """As rclpy's; made in configure, its callback runs only while active unless
        ``when_inactive``.  A raw, reliable one of a node on a bus joins it
        (:mod:`slipctl.ros.inprocess`; ``values``: the callback takes a handed message's
        values too)."""
        values = bool(kwargs.pop("values", False))
        if getattr(self, "_building", False) and not when_inactive:
            callback = self.health.track(topic, callback, self._is_active)
        if shared_intake.enabled():                   # the sensor news that came first
            callback = shared_intake.after_news(self, callback)
        bus = getattr(self, "bus", None)
        if bus is None or not kwargs.get("raw", False) or not shared_qos(qos_profile):
            return self._own("subscription", super().create_subscription(
                msg_type, topic, callback, qos_profile, **kwargs))
        reader = bus.reader(self.get_name(), msg_type, callback, values)
        subscription = super().create_subscription(msg_type, topic, reader.on_dds,
                                                   qos_profile, **kwargs)
        bus.attach(reader, subscription.topic_name)
        self._readers[subscription] = reader
        return self._own("subscription", subscription)

    def create_sensor_subscription(self, msg_type: Any, topic: str,
                                   callback: Callable[[Any], None], depth: int,
                                   tracked: bool = True) -> Any:
        """``callback`` (raw bytes) for each message of a sensor stream that is news
        (exact copies of recent messages dropped before any decoding: a stuck relay), its
        arrival marked for /diagnostics, ``callback`` run only while active (``tracked``
        false: neither, the callback always runs): the node's
        share of the process's one reader of ``topic``
        (:func:`~slipctl.ros.shared_intake.tap_sensor`: no executor event per copy, the
        news handed to the node in its executor's thread; on a bus, the ``later`` nodes
        after the others), woken by a doorbell of the node's own while the topic is
        quiet and by the hub's thread while copies flood it
        (:class:`~slipctl.ros.sensor_guard.GuardedSensor`); ``SLIPCTL_SHARED_INTAKE``
        (:func:`~slipctl.ros.shared_intake.mode`): ``always`` the hub's thread only,
        ``0`` a subscription of its own (:func:`~slipctl.ros.intake.drop_copies`)."""
        take = self.health.track(topic, callback, self._is_active) if tracked else callback
        how = shared_intake.mode()
        if how == "off":
            return self.create_subscription(msg_type, topic, drop_copies(take), depth,
                                            raw=True, when_inactive=True)  # tracked here
        later = self.bus is not None and self.get_name() in self.bus.later
        if how == "always":
            tap: Any = shared_intake.tap_sensor(self, msg_type, topic, take, depth, later)
        else:
            tap = GuardedSensor(self, msg_type, topic, take, depth, later, lambda ring: (
                Node.create_subscription(self, msg_type, topic, ring, 1, raw=True)),
                self.destroy_subscription)    # a doorbell: no bus, no wrapper, depth 1
        self.sensor_intake.taps.append(tap)
        return self._own("intake", tap)

    def create_intake(self, msg_type: Any, topic: str, callback: Callable[[bytes], None],
                      every: float | None = None,
                      max_age: Callable[[], float] | None = None) -> LatestIntake:
        """The newest message of ``topic`` taken per period, not per message
        (:class:`~slipctl.ros.intake.LatestIntake`: ``poll(max_age)`` runs ``callback``
        on it, only while active; its arrival counts for /diagnostics).  ``every`` [s]:
        also polled by a steady timer that often (a message older than ``max_age()``
        [s] when taken is not news)."""
        take = self.health.track(topic, callback, self._is_active)
        intake = self._own("intake", LatestIntake(self, msg_type, topic, take))
        if every is not None:
            self.create_steady_timer(every, lambda: intake.poll(
                None if max_age is None else float(max_age())))
        return intake

    def destroy_intake(self, intake: LatestIntake | shared_intake.SensorTap | GuardedSensor
                       ) -> None:
        intake.destroy()
        if intake in self.sensor_intake.taps:
            self.sensor_intake.taps.remove(intake)

    def destroy_node(self) -> None:
        """As rclpy's, and what rclpy's LifecycleNode leaves: the intakes (their
        subscriptions are not rclpy's to destroy) and the lifecycle state machine.  Both
        hold the node's handle: undestroyed, the node and its DDS participant outlived
        ``destroy_node`` and the context's shutdown (measured: a destroyed node still in
        a later context's graph), and a process that made many (the tests) met their
        stale services and topics in discovery."""
        for kind, entity in self._made:
            if kind == "intake":
                entity.destroy()
        for reader in self._readers.values():
            if self.bus is not None:
                self.bus.detach(reader)
        self._readers.clear()
        machine = getattr(self, "_state_machine", None)
        super().destroy_node()
        if machine is not None:
            machine.destroy_when_not_in_use()

    def destroy_subscription(self, subscription: Any) -> bool:
        """As rclpy's; one made in configure is no longer configure's to destroy."""
        self._made = [(k, e) for k, e in self._made if e is not subscription]
        reader = self._readers.pop(subscription, None)
        if reader is not None and self.bus is not None:
            self.bus.detach(reader)
        return bool(super().destroy_subscription(subscription))

    def create_steady_timer(self, period: float, callback: Callable[[], None]) -> Any:
        """A timer every ``period`` [s] of the steady clock (a watchdog's)."""
        return self.create_timer(period, callback,
                                 clock=Clock(clock_type=ClockType.STEADY_TIME))

    def create_timer(self, *args: Any, **kwargs: Any) -> Any:
        return self._own("timer", super().create_timer(*args, **kwargs))

    def create_service(self, *args: Any, **kwargs: Any) -> Any:
        return self._own("service", super().create_service(*args, **kwargs))

    def create_client(self, *args: Any, **kwargs: Any) -> Any:
        return self._own("client", super().create_client(*args, **kwargs))

    def add_on_set_parameters_callback(self, callback: Callable[..., Any]) -> None:
        super().add_on_set_parameters_callback(callback)
        if self._building:
            self._param_callbacks.append(callback)

    def declare_parameter(self, name: str, value: Any = None, descriptor: Any = None,
                          ignore_override: bool = False) -> Parameter:
        """As rclpy's; a parameter declared already (by an earlier configure) is
        returned as it is now."""
        if self.has_parameter(name):
            return self.get_parameter(name)
        return super().declare_parameter(name, value, descriptor, ignore_override)
