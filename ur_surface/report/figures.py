"""The paper's Figs. 4-7 from :class:`ur_surface.report.errors.RunErrors`.

- Fig. 4, ``<prefix>fig4_path_3d.png``: the TCP path in the base frame over the first
  ``path_window`` s of following, equal scale on all three axes (the press depth and the
  plate's tilt at their true size); the desired path lifted along the path plane's normal to
  the measured contact's height, so that what separates it from the actual path is the
  in-plane error the table reports (on a tilting plate it tilts with the plate);
- Fig. 5, ``<prefix>fig5_path_in_plane.png``: the same projected into the path plane;
- Fig. 6, ``<prefix>fig6_angular_error.png``: the angle between estimated and true normal, with
  the "no adaptation" reference (the angle between the estimator's initial guess and the true
  normal: what a controller that never adapts would show); only when a run knows the truth;
- Fig. 7, ``<prefix>fig7_position_error.png``: the in-plane position error; where
  feed-forward is off, the servoL lag ``v * robot.lookahead_time`` is drawn and the measured
  along-path share of each run's error written beside the curves.

Means are in the legends, the legends right of the axes; every title says the window drawn,
the subtitle the path speed, plate motion and gains (:func:`ur_surface.report.plotting.subtitle`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ur_surface.report import plotting as pl
from ur_surface.report.errors import RunErrors, angular_error


def plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two orthonormal in-plane axes (u, v) with u x v = normal; u from base x (or y)."""
    m = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    ref = np.array([1.0, 0.0, 0.0]) if abs(m[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = ref - (ref @ m) * m
    u /= np.linalg.norm(u)
    return u, np.cross(m, u)


def window_text(runs: Sequence[RunErrors], window: float) -> str:
    """``first 10 s of following`` or, for a shorter run, ``all 5.0 s of following``."""
    span = pl.follow_span(runs)
    if span <= window:
        return f"all {span:.1f} s of following"
    return f"first {window:g} s of following"


def desired_on_surface(run: RunErrors) -> np.ndarray:
    """The desired positions (N, 3) lifted along the path plane's normal to the contact's height.

    ``d + ((p - d) . m) m`` [m] with ``m`` that normal (on a tilting plate: on the plate).
    """
    m = run.plane_normal_base
    d, p = run.desired_position_base, run.tcp_position_base
    return d + ((p - d) @ m)[:, None] * m


def _markers(ax, points: Sequence[np.ndarray], end_s: float, labelled: bool) -> None:
    """Green dot at the start, red cross at the end of the window; labelled once."""
    ax.scatter(*points[0], color="green", marker="o", s=30, zorder=5,
               label="start of following" if labelled else None)
    ax.scatter(*points[1], color="red", marker="x", s=45, zorder=5,
               label=f"position at {end_s:.1f} s" if labelled else None)


def _equal_scale(ax, points: Sequence[np.ndarray], min_share: float = 0.15) -> None:
    """One scale on all three axes [mm].

    An axis whose span is below ``min_share`` of the largest is padded to it (empty space,
    same scale), so its tick labels do not collide.
    """
    from matplotlib.ticker import MaxNLocator

    pts = np.vstack(points)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.maximum(hi - lo, 1e-3)
    span = np.maximum(span, min_share * span.max())
    mid = (lo + hi) / 2
    ax.set_xlim(mid[0] - span[0] / 2, mid[0] + span[0] / 2)
    ax.set_ylim(mid[1] - span[1] / 2, mid[1] + span[1] / 2)
    ax.set_zlim(mid[2] - span[2] / 2, mid[2] + span[2] / 2)
    ax.set_box_aspect(tuple(span))
    ax.zaxis.set_major_locator(MaxNLocator(3))


def fig4(runs: Sequence[RunErrors], path: Path, window: float, caption: str) -> Path:
    """Fig. 4: 3-D TCP path, equal scale on every axis."""
    plt = pl.pyplot()
    fig = plt.figure(figsize=(8.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    ends = []
    for r in runs:
        w = r.t <= window
        p = r.tcp_position_base[w] * 1e3
        ax.plot(p[:, 0], p[:, 1], p[:, 2], label=pl.name(r, runs), **pl.style(r, runs))
        ends.append(((p[0], p[-1]), float(r.t[w][-1])))
    for i, (points, end_s) in enumerate(ends):  # after the runs: the legend lists them first
        _markers(ax, points, end_s, labelled=i == 0)
    if runs:
        r = runs[0]
        d = desired_on_surface(r)[r.t <= window] * 1e3
        ax.plot(d[:, 0], d[:, 1], d[:, 2], "k--", lw=0.8,
                label="desired, at the contact's height")
    _equal_scale(ax, [r.tcp_position_base[r.t <= window] * 1e3 for r in runs])
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    pl.set_titles(fig, ax, f"Fig. 4: TCP position, base frame (equal scale), "
                  f"{window_text(runs, window)}", runs, caption)
    pl.legend_outside(ax)
    return pl.save(fig, path)


def fig5(runs: Sequence[RunErrors], path: Path, window: float, caption: str) -> Path:
    """Fig. 5: the TCP path in the path plane."""
    plt = pl.pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 6))
    ends = []
    for r in runs:
        w = r.t <= window
        u, v = plane_basis(r.plane_normal_base)
        rel = r.tcp_position_base[w] - r.plane_origin_base
        a, b = rel @ u * 1e3, rel @ v * 1e3
        ax.plot(a, b, label=pl.name(r, runs), **pl.style(r, runs))
        ends.append((((a[0], b[0]), (a[-1], b[-1])), float(r.t[w][-1])))
    for i, (points, end_s) in enumerate(ends):
        _markers(ax, points, end_s, labelled=i == 0)
    if runs:
        r = runs[0]
        u, v = plane_basis(r.plane_normal_base)
        rel = r.desired_position_base[r.t <= window] - r.plane_origin_base
        ax.plot(rel @ u * 1e3, rel @ v * 1e3, "k--", lw=0.8, label="desired")
    ax.set_xlabel("in-plane u [mm]")
    ax.set_ylabel("in-plane v [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    pl.set_titles(fig, ax, f"Fig. 5: TCP position in the path plane, {window_text(runs, window)}",
                  runs, caption)
    ax.grid(True, alpha=0.3)
    pl.legend_outside(ax)
    return pl.save(fig, path)


def no_adaptation_deg(run: RunErrors) -> np.ndarray:
    """Angle [deg] between the estimator's initial guess and the true normal, per tick (N,).

    The angular error of a controller that never adapts.
    """
    n0 = np.tile(run.initial_normal_base, (run.t.size, 1))
    return np.degrees(angular_error(n0, run.normal_true_base))


#: A run whose angle error stays this close to the no-adaptation reference on average [deg]
#: is marked in Fig. 6's legend as one whose estimate barely moved.
BARELY_MOVED_DEG = 0.5


def _barely_moved(run: RunErrors) -> str:
    gap = float(np.mean(np.abs(run.angular_error_deg - no_adaptation_deg(run))))
    return f"\n≈ no adaptation (within {gap:.2f}°)" if gap < BARELY_MOVED_DEG else ""


def fig6(runs: Sequence[RunErrors], path: Path, caption: str) -> Path:
    """Fig. 6: angular error with the no-adaptation reference (runs that know the truth)."""
    plt = pl.pyplot()
    known = [r for r in runs if r.angular_error_deg is not None]
    fig, ax = plt.subplots(figsize=(10, 4.4))
    ref = known[0]
    base = no_adaptation_deg(ref)
    for r in known:
        ax.plot(r.t, r.angular_error_deg, label=f"{pl.name(r, runs)}\nmean "
                f"{np.mean(r.angular_error_deg):.2f}°{_barely_moved(r)}", **pl.style(r, runs, 0.6))
    # on top: a curve on it is an estimate that has not moved from its initial guess
    ax.plot(ref.t, base, color="k", lw=1.1, ls=":", zorder=10,
            label=f"no adaptation: initial guess\nto true normal, mean {np.mean(base):.2f}°")
    ax.set_xlabel("time since start of following [s]")
    ax.set_ylabel("angular error [deg]")
    ax.set_ylim(bottom=0.0)
    pl.set_titles(fig, ax, f"Fig. 6: angle between estimated and true normal, "
                  f"{window_text(runs, np.inf)}", runs, caption)
    ax.grid(True, alpha=0.3)
    pl.legend_outside(ax)
    return pl.save(fig, path)


def _lag_note(runs: Sequence[RunErrors]) -> str | None:
    """Where feed-forward is off: servoL's lag and the measured along-path share of the error."""
    off = [r for r in runs if r.config is None or r.config.feedforward_time <= 0.0]
    if not off:
        return None
    lines = []
    la = off[0].config.lookahead_time if off[0].config else None
    if la is not None and np.isfinite(off[0].path_speed):
        lines.append(f"feed-forward off: servoL trails by ~lookahead_time = {la:g} s,\n"
                     f"v·τ = {1e3 * off[0].path_speed:.1f} mm/s \u00d7 {la:g} s = "
                     f"{1e3 * off[0].path_speed * la:.2f} mm (dotted)")
    else:
        lines.append("feed-forward off")
    for r in off:
        lag = float(np.nanmean(r.along_path_lag_mm))
        err = float(np.mean(r.position_error_mm))
        lines.append(f"{pl.display_name(r.label)}: along-path lag {lag:.2f} mm of "
                     f"{err:.2f} mm mean error ({100 * lag / err:.0f} %)" if err > 0 else
                     f"{pl.display_name(r.label)}: no error")
    return "\n".join(lines)


def fig7(runs: Sequence[RunErrors], path: Path, caption: str) -> Path:
    """Fig. 7: in-plane position error, the servo-lag share annotated where feed-forward is off."""
    plt = pl.pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.4))
    for r in runs:
        ax.plot(r.t, r.position_error_mm, label=f"{pl.name(r, runs)}\nmean "
                f"{np.mean(r.position_error_mm):.2f} mm", **pl.style(r, runs, 0.6))
    note = _lag_note(runs)
    r0 = runs[0]
    if note is not None and r0.config and r0.config.lookahead_time is not None:
        ax.axhline(1e3 * r0.path_speed * r0.config.lookahead_time, color="k", ls=":", lw=1.0)
    if note is not None:
        ax.text(1.01, 0.0, note, transform=ax.transAxes, fontsize=7, va="bottom", ha="left")
    ax.set_xlabel("time since start of following [s]")
    ax.set_ylabel("in-plane position error [mm]")
    ax.set_ylim(bottom=0.0)
    pl.set_titles(fig, ax, f"Fig. 7: in-plane position error, {window_text(runs, np.inf)}",
                  runs, caption)
    ax.grid(True, alpha=0.3)
    pl.legend_outside(ax)
    return pl.save(fig, path)


def paper_figures(runs: Sequence[RunErrors], out: Path, prefix: str, path_window: float,
                  caption: str) -> list[Path]:
    """Figs. 4-7 (Fig. 6 only when a run knows the true normal); returns the paths."""
    paths = [fig4(runs, out / f"{prefix}fig4_path_3d.png", path_window, caption),
             fig5(runs, out / f"{prefix}fig5_path_in_plane.png", path_window, caption)]
    if any(r.angular_error_deg is not None for r in runs):
        paths.append(fig6(runs, out / f"{prefix}fig6_angular_error.png", caption))
    paths.append(fig7(runs, out / f"{prefix}fig7_position_error.png", caption))
    return paths
