"""Tables and figures of ``ur-surface replay``: Fig. 6 for the replayed estimators, the sweep.

Figures are written with matplotlib's Agg backend (no display needed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ur_surface.replay.core import ReplayResult, Sweep, _angles
from ur_surface.replay.samples import LogSamples

__all__ = ["format_summary", "format_sweep", "plot_fig6", "plot_sweep"]


def _f(x: float, fmt: str = "8.2f") -> str:
    return f"{x:{fmt}}" if math.isfinite(x) else f"{'n/a':>{fmt.split('.')[0]}}"


def format_summary(samples: LogSamples, results: Sequence[ReplayResult]) -> str:
    """One line per replayed estimator (angles in degrees)."""
    truth = samples.has_truth
    head = (f"{'estimator':<40} {'angle err [deg]':>19} {'vs logged [deg]':>16} "
            f"{'turn rate [deg/s]':>18} {'excitation':>11} {'fed':>6} {'CPU [s]':>8}")
    lines = [head, "-" * len(head)]
    for r in results:
        s = r.stats
        ang = (f"{_f(s['angle_mean'])} ± {_f(s['angle_std'], '<6.2f')}" if truth
               else f"{'n/a':>19}")
        lines.append(
            f"{r.label:<40.40} {ang:>19} {_f(s['vs_logged_mean'], '7.3f')} /"
            f"{_f(s['vs_logged_max'], '7.3f')} {_f(s['turn_rate_mean'], '8.3f')} /"
            f"{_f(s['turn_rate_max'], '8.2f')} {s['excitation_mean']:11.3g} "
            f"{100 * s['fed']:5.1f}% {r.cpu_time:8.3f}")
    if not truth:
        lines.append("angle error: n/a (no true normal in this log); 'vs logged' is the angle "
                     "to the logged estimate")
    lines.append("turn rate: mean / max over the follow phase; vs logged: mean / max; CPU: the "
                 "replay's CPU time")
    return "\n".join(lines)


def format_sweep(name: str, spec: Sweep, rows: Sequence[dict[str, float]], truth: bool) -> str:
    """The sweep as a table, the best value marked (lowest mean angle error).

    Without a true normal nothing is 'best': the figures are listed.
    """
    head = (f"{spec.key:>12} {'angle err [deg]':>19} {'vs logged [deg]':>16} "
            f"{'turn rate [deg/s]':>18}")
    lines = [f"sweep of {spec.key} for {name}", head, "-" * len(head)]
    best = (min(range(len(rows)), key=lambda i: rows[i]["angle_mean"])
            if truth and rows else None)
    for i, r in enumerate(rows):
        ang = f"{_f(r['angle_mean'])} ± {_f(r['angle_std'], '<6.2f')}" if truth else "n/a"
        mark = "  <- lowest" if i == best else ""
        lines.append(f"{r['value']:>12.4g} {ang:>19} {_f(r['vs_logged_mean'], '16.3f')} "
                     f"{_f(r['turn_rate_mean'], '18.3f')}{mark}")
    return "\n".join(lines)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    plt = _plt()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_fig6(samples: LogSamples, results: Sequence[ReplayResult], path: Path) -> Path:
    """Fig. 6 (angular error over time) of the replayed estimators.

    Without a true normal, the angle to the logged estimate. The 'no adaptation' reference is
    the initial guess.
    """
    plt = _plt()
    f = samples.follow
    t = samples.t[f]
    truth = samples.has_truth
    ref = samples.normal_true[f] if truth else samples.normal_logged[f]
    fig, ax = plt.subplots(figsize=(9, 5.4))
    if truth:
        n0 = np.broadcast_to(samples.initial_normal, ref.shape)
        none = _angles(n0, ref)
        ax.plot(t, none, color="0.6", lw=2.5, label=f"no adaptation (initial guess), mean "
                f"{np.nanmean(none):.2f}°")
    for i, r in enumerate(results):
        err = _angles(r.normal[f], ref)
        ax.plot(t, err, lw=1.1, color=f"C{i}", label=f"{r.label}, mean {np.nanmean(err):.2f}°")
    ax.set_xlabel("time since start of following [s]")
    ax.set_ylabel("angle to the true normal [deg]" if truth
                  else "angle to the logged estimate [deg]")
    what = "angular error" if truth else "distance from the logged estimate (no true normal)"
    ax.set_title(f"Fig. 6 (replayed open loop): {what}\n{samples.path.name}, logged "
                 f"estimator {samples.estimator}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8,
              frameon=False)
    return _save(fig, path)


def plot_sweep(samples: LogSamples, spec: Sweep, curves: dict[str, list[dict[str, float]]],
               path: Path) -> Path:
    """Mean angular error (± std band) against the swept value, one curve per estimator.

    Without a true normal, the distance from the logged estimate and the turn rate.
    """
    plt = _plt()
    truth = samples.has_truth
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax2 = None if truth else ax.twinx()
    for i, (name, rows) in enumerate(curves.items()):
        x = np.array([r["value"] for r in rows])
        if truth:
            m = np.array([r["angle_mean"] for r in rows])
            s = np.array([r["angle_std"] for r in rows])
            ax.plot(x, m, "o-", color=f"C{i}", ms=3, label=f"{name}: mean")
            ax.fill_between(x, m - s, m + s, color=f"C{i}", alpha=0.15, label=f"{name}: ± std")
            k = int(np.nanargmin(m))
            ax.plot(x[k], m[k], "*", color=f"C{i}", ms=12,
                    label=f"{name}: lowest {m[k]:.2f}° at {spec.key} = {x[k]:.3g}")
        else:
            ax.plot(x, [r["vs_logged_mean"] for r in rows], "o-", color=f"C{i}", ms=3,
                    label=f"{name}: vs logged estimate")
            ax2.plot(x, [r["turn_rate_mean"] for r in rows], "s--", color=f"C{i}", ms=3,
                     label=f"{name}: turn rate")
    if truth:
        f = samples.follow & np.all(np.isfinite(samples.normal_true), axis=1)
        none = _angles(np.broadcast_to(samples.initial_normal, (int(f.sum()), 3)),
                       samples.normal_true[f])
        ax.axhline(float(none.mean()), color="0.5", ls="--", lw=1.5,
                   label=f"no adaptation (initial guess): {none.mean():.2f}°")
    if spec.log:
        ax.set_xscale("log")
    ax.set_xlabel(spec.key)
    if truth:
        ax.set_ylabel("angular error over the follow phase [deg]")
    else:
        ax.set_ylabel("mean angle to the logged estimate [deg]")
        ax2.set_ylabel("mean turn rate [deg/s]")
        ax2.legend(loc="upper right", fontsize=8)
    ax.set_title(f"Replay sweep of {spec.key} (open loop)\n{samples.path.name}")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, path)
