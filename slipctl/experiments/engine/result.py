"""What a run produced: :class:`RunMetrics` and :class:`RunResult`, and their table row.

Results flow through the reports as these dataclasses.  They are serialised only
where they cross a process boundary: the ``experiment run --json`` output (read back
by the engine from the run's subprocess), a sweep's result table and the ``--json``
output of the commands.  The one serial form is the flat row of
:meth:`RunResult.to_row` (every spec field, every metric, status, error, bag, host,
wall time); :meth:`RunResult.from_row` reads it back.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from slipctl.core.terrain.family import parse_terrain
from slipctl.experiments.engine.spec import RunSpec, RunSpecError

#: Statuses of a run that ended by itself (its metrics are what the run is worth).
FINISHED = ("ok", "stuck", "time_limit")
#: Statuses of a run that did not: a refused spec or crash, a killed process or worker,
#: the engine's wall-time limit, a stopped sweep.
FAILED = ("error", "killed", "timeout", "interrupted")
STATUSES = FINISHED + FAILED
#: Per-wheel columns every row has (El-Dorado II's four); a rover with more wheels adds
#: its own (``slip_mean_w5`` ...).
WHEELS = 4


@dataclass(frozen=True)
class RunMetrics:
    """The paper's metrics over the window x0 = x_from..x_to (None: not measured).

    Attributes
    ----------
    effective_work : integral of the wheels' T*omega from the bag [J]
    time : traverse time of the window [s]
    mean_speed : window length over traverse time [m/s]
    slip_mean : estimated slip (the controller's), mean over wheels and time [-]
    slip_mean_per_wheel : the same per wheel, in the rover's wheel order [-]
    slip_spread : mean over time of max - min of the estimated slips [-]
    slip_mae : mean |estimated - true| slip [-]
    true_slip_mean : the simulator's slip, mean over wheels and control periods [-]
    sim_effective_work : the simulator's own effective work over the window [J]
    omega_limit_fraction : share of the window's periods in which a wheel turned at
        98 % of omega_max or more [-]
    torque_limit_fraction : share in which a wheel motor gave 98 % of t_max or more [-]
    command_step_rms : chatter: RMS of the wheel command's change from one control
        period to the next, the largest over the wheels [rad/s]
    effort_step_rms : chatter: RMS of the wheel effort's change between joint-state
        samples, the largest over the wheels [N*m]
    """

    effective_work: float | None = None
    time: float | None = None
    mean_speed: float | None = None
    slip_mean: float | None = None
    slip_mean_per_wheel: tuple[float, ...] | None = None
    slip_spread: float | None = None
    slip_mae: float | None = None
    true_slip_mean: float | None = None
    sim_effective_work: float | None = None
    omega_limit_fraction: float | None = None
    torque_limit_fraction: float | None = None
    command_step_rms: float | None = None
    effort_step_rms: float | None = None

    @classmethod
    def from_summary(cls, summ: Mapping[str, Any], **tracked: float | None) -> RunMetrics:
        """From :func:`~slipctl.bag.analysis.inspect.summary`'s mapping and the tracked values."""
        slip = summ.get("slip") or {}
        per = slip.get("mean_per_wheel") or {}
        per_t = tuple(float(v) for v in per.values()) if per else None
        chatter = summ.get("chatter") or {}
        return cls(command_step_rms=_num(chatter.get("command_step_rms")),
                   effort_step_rms=_num(chatter.get("effort_step_rms")),
                   effective_work=_num(summ.get("effective_work_J")),
                   time=_num(summ.get("traverse_time_s")),
                   mean_speed=_num(summ.get("mean_speed_mps")),
                   slip_mean=(sum(per_t) / len(per_t)) if per_t else None,
                   slip_mean_per_wheel=per_t, slip_spread=_num(slip.get("spread_mean")),
                   sim_effective_work=_num(summ.get("sim_effective_work_J")),
                   **tracked)


@dataclass(frozen=True)
class RunResult:
    """A run's outcome: status, the reason when it failed, timing and metrics."""

    spec: RunSpec
    status: str                      # one of STATUSES
    error: str | None = None         # why it failed or what went wrong measuring it
    metrics: RunMetrics = field(default_factory=RunMetrics)
    sim_time: float = 0.0            # [s]
    wall_time: float = 0.0           # [s], the run alone
    final_x: float | None = None     # [m]
    bag: str | None = None
    host: str | None = None          # where it ran (its bag is on that host)
    lockstep_timeouts: int = 0
    periods: int = 0                 # control periods the bridge stepped (= /odom published)

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise RunSpecError(f"status {self.status!r} is not one of {', '.join(STATUSES)}")

    @property
    def ok(self) -> bool:
        """The run reached x_end."""
        return self.status == "ok"

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second."""
        return self.sim_time / max(self.wall_time, 1e-9)

    @classmethod
    def failed(cls, spec: RunSpec, status: str, error: str, **kw: Any) -> RunResult:
        """A run that produced no metrics, with its reason."""
        return cls(spec=spec, status=status, error=error, bag=spec.bag, **kw)

    def to_row(self) -> dict[str, Any]:
        """The flat, JSON-ready row: spec fields, derived terrain columns, metrics, run."""
        row: dict[str, Any] = {"key": self.spec.key, "label": self.spec.label,
                               **self.spec.to_dict()}
        req = parse_terrain(self.spec.terrain)
        row["terrain_preset"] = req.preset
        for name, number in req.params:
            row[f"terrain.{name}"] = number
        for name, value in self.spec.overrides:
            row[f"param.{name}"] = list(value) if isinstance(value, tuple) else value
        row.update({"status": self.status, "error": self.error})
        m = asdict(self.metrics)
        per = m.pop("slip_mean_per_wheel")
        row.update(m)
        for i in range(max(WHEELS, len(per or ()))):
            row[f"slip_mean_w{i + 1}"] = per[i] if per and i < len(per) else None
        row.update({"sim_time": self.sim_time, "wall_time": self.wall_time,
                    "real_time_factor": self.real_time_factor if self.wall_time else None,
                    "final_x": self.final_x, "bag": self.bag, "host": self.host,
                    "lockstep_timeouts": self.lockstep_timeouts, "periods": self.periods})
        return {k: _plain(v) for k, v in row.items()}

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> RunResult:
        """The result of :meth:`to_row`'s mapping (derived columns are ignored)."""
        spec_names = {f.name for f in fields(RunSpec)}
        spec = RunSpec.from_dict({k: v for k, v in row.items() if k in spec_names
                                  and not (k == "bag" and v is None)})
        names = {f.name for f in fields(RunMetrics)} - {"slip_mean_per_wheel"}
        metrics = RunMetrics(**{k: _num(row.get(k)) for k in names},
                             slip_mean_per_wheel=_per_wheel(row))
        return cls(spec=spec, status=str(row["status"]), error=row.get("error"),
                   metrics=metrics, sim_time=float(row.get("sim_time") or 0.0),
                   wall_time=float(row.get("wall_time") or 0.0),
                   final_x=_num(row.get("final_x")), bag=row.get("bag"),
                   host=row.get("host"),
                   lockstep_timeouts=int(row.get("lockstep_timeouts") or 0),
                   periods=int(row.get("periods") or 0))



def _per_wheel(row: Mapping[str, Any]) -> tuple[float, ...] | None:
    """``slip_mean_w1``, ``w2`` ... of a row: every wheel's, or None when one is missing
    (columns past the rover's wheels, which a table of several rovers has, are empty)."""
    per: list[float | None] = []
    while f"slip_mean_w{len(per) + 1}" in row:
        per.append(_num(row[f"slip_mean_w{len(per) + 1}"]))
    n = next((i for i, v in enumerate(per) if v is None), len(per))
    if n == 0 or any(v is not None for v in per[n:]):
        return None
    return tuple(v for v in per[:n] if v is not None)


def _num(v: Any) -> float | None:
    """A finite float, or None (missing, NaN, inf, not a number)."""
    if v is None or isinstance(v, bool):
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _plain(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, tuple):
        return list(v)
    return v
