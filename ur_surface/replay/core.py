"""Estimators run open loop on a follow log's samples: errors, stability figures, gain sweeps.

Open loop: the replayed estimator sees the samples the logged run measured, but its estimate
does not steer the tool (the logged estimator did). For the logged estimator with the logged
gains that is exact (:func:`replay` gives back the logged estimate); for any other estimator
or gain it answers "what would this estimator have estimated on this motion", which is what
gain selection needs as long as the tool's motion does not depend much on the estimate
(closed-loop effects: ``ur-surface tune``).

Figures per replay (:func:`summarize`), over the follow phase; angles in degrees:

- ``angle_mean/std/max`` -- angle to the log's true normal (NaN without one);
- ``vs_logged_mean/max`` -- angle to the logged estimate;
- ``turn_rate_mean/max`` -- how fast the estimate turns [deg/s] (``sphere_distance`` between
  consecutive estimates over ``dt``): a noisy or unstable gain turns fast;
- ``excitation_mean`` -- the estimator's own excitation measure (unit per estimator);
- ``fed`` -- share of the follow ticks on which the estimator was updated, ``refused`` --
  samples it refused (non-finite, out of range).
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ur_surface.estimators import Estimator, UpdateStatus, make_estimator
from ur_surface.ranges import parse_range
from ur_surface.replay.samples import LogSamples, logged_config

__all__ = ["ReplayResult", "Sweep", "build", "parse_sweep", "replay", "summarize", "sweep"]


@dataclass
class ReplayResult:
    """One estimator replayed on one log; arrays have one row per control tick."""

    name: str  #: estimator name
    params: dict[str, float]  #: its gains
    normal: np.ndarray  #: (N, 3) estimate after each tick, base frame
    excitation: np.ndarray  #: (N,) its excitation measure after each tick
    fed: np.ndarray  #: (N,) bool, updated on this tick
    refused: int  #: samples refused by the estimator
    wall_time: float  #: replay time [s]
    cpu_time: float = math.nan  #: CPU time of the replay [s] (this process)
    stats: dict[str, float] = field(default_factory=dict)  #: :func:`summarize`

    @property
    def label(self) -> str:
        """Name and the first two gains (``rgd (gamma=250)``; more are elided)."""
        items = list(self.params.items())
        gains = ", ".join(f"{k}={v:g}" for k, v in items[:2])
        return f"{self.name} ({gains}{', ...' if len(items) > 2 else ''})"


def build(samples: LogSamples, name: str, overrides: Sequence[str] = ()) -> Estimator:
    """The estimator ``name`` with the logged config's gains and ``overrides`` applied.

    Overrides look like ``estimator.gamma=10`` or ``estimator.rgd.gamma=10``; the estimator
    starts at the logged initial normal.

    Raises ``ConfigError`` (bad override) or ``ValueError`` (unknown estimator).
    """
    cfg = logged_config(samples.config_yaml, [f"estimator.name={name}", *overrides],
                        source=f"{samples.path} (logged config + --set)")
    return make_estimator(name, samples.initial_normal, **cfg.estimator.params())


def _takes_force(est: Estimator) -> bool:
    """True when ``est.update`` accepts ``force_base`` (the force-fusing interface)."""
    if hasattr(type(est), "uses_force"):  # the interface with the force: every update takes it
        return True
    try:
        return "force_base" in inspect.signature(est.update).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return False


def replay(samples: LogSamples, est: Estimator) -> ReplayResult:
    """Feed ``est`` the log's samples as the loop fed the logged estimator (gate included)."""
    t0, c0 = time.perf_counter(), time.process_time()
    standstill = bool(getattr(type(est), "runs_at_standstill", False))
    fed = samples.gate(standstill)
    n = fed.size
    normal = np.empty((n, 3))
    excitation = np.empty(n)
    v, dt, force = samples.velocity_base, samples.dt.tolist(), samples.force_base
    update = est.update
    with_force = _takes_force(est)
    refused = 0
    ok = UpdateStatus.OK
    current = est.normal
    for i, on in enumerate(fed.tolist()):
        if on:
            current = update(v[i], dt[i], force_base=force[i]) if with_force else update(
                v[i], dt[i])
            if est.status is not ok:
                refused += 1
        normal[i] = current
        excitation[i] = est.excitation
    return ReplayResult(est.name, dict(est.params), normal, excitation, fed, refused,
                        time.perf_counter() - t0, time.process_time() - c0)


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise sphere distance [deg] (``report.angular_error``: the one definition)."""
    from ur_surface.report import angular_error

    return np.degrees(angular_error(a, b))


def summarize(samples: LogSamples, result: ReplayResult) -> dict[str, float]:
    """The figures of the module docstring; also stored in ``result.stats``."""
    f = samples.follow
    out: dict[str, float] = {}
    truth = samples.normal_true
    known = f & np.all(np.isfinite(truth), axis=1)
    if np.any(known):
        ang = _angles(result.normal[known], truth[known])
        out.update(angle_mean=float(ang.mean()), angle_std=float(ang.std()),
                   angle_max=float(ang.max()))
    else:
        out.update(angle_mean=math.nan, angle_std=math.nan, angle_max=math.nan)
    logged = samples.normal_logged
    ok = f & np.all(np.isfinite(logged), axis=1)
    d = _angles(result.normal[ok], logged[ok]) if np.any(ok) else np.array([math.nan])
    out.update(vs_logged_mean=float(d.mean()), vs_logged_max=float(d.max()))
    idx = np.flatnonzero(f)
    if idx.size > 1:
        step = _angles(result.normal[idx[1:]], result.normal[idx[:-1]])
        rate = step / samples.dt[idx[1:]]
        out.update(turn_rate_mean=float(rate.mean()), turn_rate_max=float(rate.max()))
    else:
        out.update(turn_rate_mean=math.nan, turn_rate_max=math.nan)
    out["excitation_mean"] = float(np.nanmean(result.excitation[f])) if np.any(f) else math.nan
    out["fed"] = float(result.fed[f].mean()) if np.any(f) else 0.0
    out["refused"] = float(result.refused)
    result.stats = out
    return out


# --- sweeps ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Sweep:
    """``KEY=LOW:HIGH[:log|lin][:N]``: N values of one parameter (default log, 20)."""

    key: str  #: parameter (``gamma``) or dotted config key (``estimator.rgd.gamma``)
    values: tuple[float, ...]
    log: bool

    def override(self, name: str, value: float) -> str:
        """The ``--set`` override giving estimator ``name`` this value."""
        key = self.key if "." in self.key else f"estimator.{self.key}"
        return f"{key}={value!r}"


def parse_sweep(text: str) -> Sweep:
    """Parse ``gamma=0.1:1000:log:20``; raises ValueError with what is expected.

    The syntax is :func:`ur_surface.ranges.parse_range`'s (here log and 20 values unless
    given), shared with ``tune --param``.
    """
    r = parse_range(text, "--sweep", default_log=True, default_count=20,
                    example="gamma=0.1:1000:log:20")
    return Sweep(r.key, r.grid(), r.log)


def sweep(samples: LogSamples, name: str, spec: Sweep, overrides: Sequence[str] = ()
          ) -> list[dict[str, float]]:
    """Replay ``name`` at each value of ``spec``; one :func:`summarize` dict per value.

    Each dict also holds ``value``. Raises ConfigError / ValueError for a key the estimator
    does not have.
    """
    rows = []
    for value in spec.values:
        est = build(samples, name, [*overrides, spec.override(name, value)])
        stats = summarize(samples, replay(samples, est))
        rows.append({"value": value, **stats})
    return rows
