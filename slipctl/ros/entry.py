"""Process entry for the rclpy executables: executors, the spin loop, signals, exit codes.

A clean stop (docs/safety.md): rclpy's own signal handler shuts the context down
the instant SIGINT or SIGTERM arrives, so a callback still running (or the next one
the executor dispatches) publishes into a dead context and ends with ``Failed to
publish: publisher's context is invalid`` and a traceback.  :func:`run_nodes`
installs its own handlers instead (:class:`StopRequest`): a signal only asks for
the stop, the spin loop ends between two callbacks, and the nodes and the context
are shut down after it, in that order.  A second signal forces the stop at once.
SIGUSR1 writes every thread's Python stack to stderr (``faulthandler``): for a process
that does not stop, ``kill -USR1 PID`` shows where it is.
"""

from __future__ import annotations

import contextlib
import faulthandler
import gc
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import rclpy
import yaml
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from slipctl.core.validation import ParameterError
from slipctl.ros.dds_profile import apply_profile, apply_publication_mode
from slipctl.ros.inprocess import InProcessBus
from slipctl.ros.paramspec import NodeParameterError
from slipctl.ros.sim_clock import share_sim_clock


@contextmanager
def settled_heap() -> Iterator[None]:
    """Keep the objects alive now out of the garbage collector's scans while the body
    runs (``gc.freeze``); ``gc.unfreeze`` after.

    A built graph holds ~140,000 objects (rclpy, numpy, numba, pybullet, the nodes).
    Without the freeze the collector's full (generation 2) pass walks all of them
    about once per thousand periods: 80-90 ms in one go here, which shows as a stalled
    period and a latency outlier of the controller.  No collection first (it would
    cost as much once per run): the frozen objects are still freed by reference
    counting, and cycles among them are collected after the unfreeze.
    """
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def make_executor(kind: str = "events", context: Any = None) -> Executor:
    """An executor by name: ``events`` (rclpy.experimental.EventsExecutor) or ``single``.

    Raises ValueError for another name.
    """
    k = kind.lower()
    if k == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if k == "single":
        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor {kind!r} is not one of: events, single")


@contextmanager
def local_graph(domain_id: int | None = None) -> Iterator[tuple[Context, Executor, list[Node]]]:
    """A fresh context (on ``domain_id``, default the environment's), an EventsExecutor
    and a list for the nodes made on them: every node in the list is removed and
    destroyed, in reverse, then the executor and the context are shut down, also when
    the body raises.  Add each node to the executor yourself."""
    ctx = Context()
    if domain_id is None:
        rclpy.init(context=ctx)
    else:
        rclpy.init(context=ctx, domain_id=domain_id)
    ex = make_executor("events", context=ctx)
    nodes: list[Node] = []
    try:
        yield ctx, ex, nodes
    finally:
        for n in reversed(nodes):
            ex.remove_node(n)
            n.destroy_node()
        ex.shutdown()
        rclpy.shutdown(context=ctx)


def spin_until_shutdown(executor: Executor, context: Any = None, period: float = 0.1,
                        stop: Callable[[], bool] | None = None,
                        each_callback: bool = True,
                        wake: Callable[[], Future] | None = None) -> None:
    """Spin until the context shuts down or ``stop()`` is true.

    ``EventsExecutor.spin()`` in these wheels never returns to Python, so a signal
    would go unnoticed; bounded spins end the loop between two callbacks.
    ``each_callback``: ``stop()`` is asked after every callback (``spin_once``);
    else the executor runs callbacks without a return to this loop (which saves the
    loop's ~10 us per callback: for a ``stop`` that only a signal sets) until the
    future ``wake()`` (a new one per spin: :meth:`StopRequest.spin_future`, done once
    a stop is asked) completes, or for ``period`` [s] once it is idle.  The
    EventsExecutor heeds the timeout only when its queue runs empty: a process behind
    its inputs (a loaded machine, a flood) never returned on the timeout alone, and a
    signal went unnoticed (test/faults/test_shutdown.py: a controller killed after
    120 s); a stop request completes the future from another thread, and the spin
    returns after the callback it is in.
    """
    while rclpy.ok(context=context) and not (stop is not None and stop()):
        if each_callback:
            executor.spin_once(timeout_sec=period)
        else:
            executor.spin_until_future_complete(Future() if wake is None else wake(),
                                                timeout_sec=period)


class StopRequest:
    """SIGINT and SIGTERM ask for a stop instead of shutting the context down.

    :meth:`install` in the main thread (elsewhere signals cannot be caught and
    rclpy's handling stays); :attr:`requested` is then set by the first signal, and a
    timer (:meth:`attach`) shuts the context down from inside the executor,
    between two callbacks, for spin loops that watch only the context (the
    sim bridge's).  A second signal raises KeyboardInterrupt at once.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested = threading.Event()
        self._timer: Any = None
        self._future: Future | None = None
        self._lock = threading.RLock()        # request() may run inside spin_future()
        self._previous: dict[int, Any] = {}

    def install(self) -> bool:
        """Take over SIGINT and SIGTERM; whether it could (main thread only)."""
        if threading.current_thread() is not threading.main_thread():
            return False
        for sig in self.SIGNALS:
            self._previous[sig] = signal.signal(sig, self._on_signal)
        return True

    def restore(self) -> None:
        """Give the signals back to the handlers they had before :meth:`install`."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def attach(self, node: Node, period: float = 0.05) -> None:
        """Shut the context of ``node`` down from its executor, between two callbacks,
        within ``period`` [s] (steady clock) of a stop request: a timer (the
        EventsExecutor takes no guard conditions)."""
        self._timer = node.create_timer(period, self._poll,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def request(self) -> None:
        """Ask for the stop (from any thread, a signal handler included).

        The spin's future is completed from a thread of its own: the signal handler
        may run inside that future's own methods (holding its lock) in this thread."""
        self.requested.set()
        self.wake()

    def wake(self) -> None:
        """End the spin in progress (:meth:`spin_future`'s future) without asking for
        the stop: from any thread, e.g. when nodes wait to be added."""
        with self._lock:
            future = self._future
        if future is not None and not future.done():
            threading.Thread(target=future.set_result, args=(None,), daemon=True).start()

    def spin_future(self) -> Future:
        """A new future for the next spin (:func:`spin_until_shutdown`); done at once if
        a stop was asked, else by :meth:`request`."""
        future = Future()
        with self._lock:
            self._future = future
        if self.requested.is_set():
            future.set_result(None)
        return future

    def _poll(self) -> None:
        if self.requested.is_set():
            rclpy.try_shutdown()

    def _on_signal(self, signum: int, _frame: Any) -> None:
        if self.requested.is_set():
            raise KeyboardInterrupt
        self.request()


class LaterNodes:
    """Nodes built in a thread of their own while the first ones already spin.

    ``load()`` (the imports of their modules: the controller's numba and kernels, 1-3
    s) returns the node factories; each node is then built here, in order, until
    :meth:`abandon`.  :attr:`finished` is set (and ``stop.wake()`` ends the spin in
    progress) once all are built, the load or a factory raised (:attr:`error`), or it
    gave up.  The spinning thread adds the nodes to its executor
    (:func:`run_nodes`): no node is added from this thread.
    """

    def __init__(self, load: Callable[[], Sequence[Callable[[], Node]]],
                 stop: StopRequest) -> None:
        self.nodes: list[Node] = []
        self.error: BaseException | None = None
        self.finished = threading.Event()
        self._abandoned = threading.Event()
        self._load, self._stop = load, stop
        self._thread = threading.Thread(target=self._run, name="later-nodes", daemon=True)

    def start(self) -> None:
        """Begin loading and building (returns at once)."""
        self._thread.start()

    def abandon(self, wait: float = 30.0) -> None:
        """Build no more nodes; wait up to ``wait`` [s] for the step in progress (an
        import, a node's construction) to end.  A second signal ends the wait."""
        self._abandoned.set()
        if self._thread.ident is None:        # never started: the first nodes refused
            return
        with contextlib.suppress(KeyboardInterrupt):
            self._thread.join(wait)

    def _run(self) -> None:
        try:
            factories = () if self._abandoned.is_set() else self._load()
            for factory in factories:
                if self._abandoned.is_set() or self._stop.requested.is_set():
                    break
                self.nodes.append(factory())
        except BaseException as exc:
            self.error = exc
        finally:
            self.finished.set()
            self._stop.wake()


def _spin_while_starting(executor: Executor, nodes: list[Node], later: LaterNodes,
                         stop: StopRequest) -> bool:
    """Spin ``nodes`` while ``later`` loads and builds the rest, then add those to
    ``executor`` (raise ``later``'s error if it failed), their clocks shared with the
    spinning ones', the heap frozen again (:func:`settled_heap`); false if stopped
    first."""
    later.start()
    spin_until_shutdown(executor, stop=lambda: stop.requested.is_set()
                        or later.finished.is_set(), each_callback=False,
                        wake=stop.spin_future)
    if stop.requested.is_set() or not rclpy.ok():
        return False
    if later.error is not None:
        raise later.error
    share_sim_clock([*nodes, *later.nodes])
    for node in later.nodes:
        executor.add_node(node)
    gc.freeze()
    return True


def _wind_down(executor: Executor, nodes: list[Node], later: LaterNodes | None) -> None:
    """Shut ``executor`` down, destroy every node (``later``'s, once the one it is
    building is built, then ``nodes``), shut the context down."""
    if later is not None:
        later.abandon()
    executor.shutdown()
    for node in [*(later.nodes if later is not None else ()), *nodes]:
        node.destroy_node()
    rclpy.try_shutdown()


def _join(bus: InProcessBus | None, executor: Executor) -> contextlib.ExitStack:
    """The nodes built until the stack closes join ``bus`` (none: nothing), its later
    deliveries held on ``executor`` if it is an EventsExecutor: that one runs its tasks
    in turn with the events; the SingleThreadedExecutor runs tasks first, and a wait set
    each (measured: 7 ms p50, backlogs), so there they run as they come."""
    stack = contextlib.ExitStack()
    if bus is not None:
        stack.enter_context(bus.joining())
        if not isinstance(executor, SingleThreadedExecutor):
            bus.executor = executor
    return stack


def _program(args: Sequence[str]) -> str:
    return Path(args[0]).name if args else "slipctl"


def check_ros_arguments(args: Sequence[str]) -> str | None:
    """The first problem with the ``--params-file`` files of ``args``, or None.

    rcl refuses a missing or malformed params file with an RCLError whose text
    points into rcl's own sources; this names the file and the YAML problem instead.
    """
    files = [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--params-file"]
    for f in files:
        path = Path(f)
        if not path.is_file():
            return f"params file {f} does not exist"
        try:
            data = yaml.safe_load(path.read_text())
        except (OSError, UnicodeDecodeError) as exc:
            return f"cannot read params file {f}: {exc}"
        except yaml.YAMLError as exc:
            return f"params file {f} is not valid YAML: {' '.join(str(exc).split())}"
        if data is not None and not isinstance(data, dict):
            return (f"params file {f} must map node names to 'ros__parameters:', "
                    f"got {type(data).__name__}")
    return None


def run_nodes(factories: Sequence[Callable[[], Node]], args: Sequence[str] | None = None,
              executor_kind: str | None = None,
              spin: Callable[[Executor, list[Node]], object] | None = None,
              until: Callable[[list[Node]], bool] | None = None,
              later: Callable[[], Sequence[Callable[[], Node]]] | None = None,
              bus: InProcessBus | None = None, publication: str | None = None) -> int:
    """Entry-point body: init rclpy, build the nodes, spin them on one executor.

    ``spin(executor, nodes)`` replaces the default spin-until-shutdown loop (the sim
    bridge drives its own loop, which ends when the context shuts down);
    ``until(nodes)`` ends the default loop when true (the player at the end of its
    bag).  ``later()`` (default loop only) gives more node factories, imported and
    built in a thread of their own (:class:`LaterNodes`) while the nodes of
    ``factories`` already spin, and added to the executor once all are built (the
    controller: its mux commands before the slip estimator's numba is imported).
    ``bus``: every node built during the run (``later``'s too) is on this in-process
    shortcut (:mod:`slipctl.ros.inprocess`), its later deliveries held on the
    EventsExecutor.  ``publication``: Fast DDS's publication mode for the process
    (:func:`~slipctl.ros.dds_profile.apply_publication_mode`; the user's own setting
    wins).  SIGINT and SIGTERM stop the process cleanly (:class:`StopRequest`),
    during the later nodes' start too.
    Returns the process exit code: 0 on a signal / shutdown or when ``spin``
    returns, 2 on bad arguments, a bad params file or a refused parameter (printed
    as one line naming the problem, no traceback).
    """
    argv = list(args) if args is not None else list(sys.argv)
    prog = _program(argv)
    problem = check_ros_arguments(argv)
    if problem is not None:
        print(f"{prog}: error: {problem}", file=sys.stderr)
        return 2
    stop = StopRequest()
    own_signals = stop.install()
    if own_signals:
        faulthandler.register(signal.SIGUSR1, all_threads=True)
    apply_profile()                               # before the participant exists
    if publication is not None:
        apply_publication_mode(publication)
    try:
        rclpy.init(args=argv, signal_handler_options=(
            SignalHandlerOptions.NO if own_signals else SignalHandlerOptions.ALL))
    except RCLError as exc:
        stop.restore()
        text = str(exc).split(", at ")[0]
        print(f"{prog}: error: {text}", file=sys.stderr)
        return 2
    nodes: list[Node] = []
    rest = LaterNodes(later, stop) if later is not None else None
    executor = make_executor(executor_kind or os.environ.get("SLIPCTL_EXECUTOR", "events"))
    joining = _join(bus, executor)                # until the wind-down: later's too
    try:
        for factory in factories:
            if stop.requested.is_set():
                return 0                    # stopped while starting: nothing to spin
            nodes.append(factory())
        share_sim_clock(nodes)
        for node in nodes:
            executor.add_node(node)
        with settled_heap():
            if spin is None:
                if rest is not None and not _spin_while_starting(executor, nodes, rest,
                                                                 stop):
                    return 0
                spin_until_shutdown(executor, stop=lambda: stop.requested.is_set()
                                    or (until is not None and until(nodes)),
                                    each_callback=until is not None,
                                    wake=stop.spin_future)
            elif not stop.requested.is_set():
                if nodes:
                    stop.attach(nodes[0])
                spin(executor, nodes)
    except (NodeParameterError, ParameterError) as exc:
        print(f"error: {exc}", file=sys.stderr)          # the message names the node
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        _wind_down(executor, nodes, rest)
        joining.close()
        stop.restore()
    return 0
