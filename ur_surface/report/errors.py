"""Per-tick error measures of one follower run over its follow phase (Table III, Figs. 4-7).

- position error [mm]: ``e = p_actual - p_desired`` (TCP positions, base frame) projected into
  the plane the path moves on, ``e_inplane = (I - m m^T) e`` with ``m`` the path plane's unit
  normal; reported as ``|e_inplane|``. The out-of-plane part (the press depth, the plate's tilt)
  is not part of it, as in the paper's Fig. 5 / Fig. 7. Its along-path part ``-e_inplane . t``
  (``t`` the desired path's unit tangent) is the lag behind the path, which servoL's tracking
  delay (about ``robot.lookahead_time``) causes when no feed-forward compensates it.
- angular error [deg]: the Riemannian distance on S^2 between the estimated and the true
  outward normal, :func:`ur_surface.geometry.sphere_distance` (the paper's Fig. 6), where the
  true normal is known: the follower log's ``normal_true_*`` columns (simulation), or the plate
  robot's log (two robots, :func:`align_true_normal`). Without it the angle error is not
  available; everything else is.
- what a run on a real part shows without any ground truth: the force along the estimated
  normal ``f_n = f_ext . n_hat`` [N] against ``controller.desired_force``, the tool's tilt
  (angle of its z-axis from the start pose's, the quantity ``limits.max_tilt`` bounds), how
  fast the estimate turns [deg/s], the estimator's excitation, and how many ticks the
  controller held (no excitation) or refused the estimator's sample.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ur_surface.controller import ControllerStatus
from ur_surface.faults import lookup
from ur_surface.report.logs import (
    COLUMNS,
    LoadedLog,
    RunConfig,
    has_columns,
    run_config,
    scalar,
    vector,
)
from ur_surface.report.measures import (
    TURN_RATE_SPAN,
    along_path_lag,
    angular_error,
    in_plane_error,
    tool_tilt,
    turn_rate,
    velocity,
)
from ur_surface.report.two_robots import align_true_normal, check_overlap, plate_base_rotation

#: the measures and the two-robot helpers are re-exported: ``report.errors.turn_rate`` etc.
__all__ = [
    "ESTIMATE_HELD",
    "ESTIMATE_REFUSED",
    "TURN_RATE_SPAN",
    "RunErrors",
    "TableRow",
    "align_true_normal",
    "along_path_lag",
    "angular_error",
    "check_overlap",
    "in_plane_error",
    "plate_base_rotation",
    "run_errors",
    "tool_tilt",
    "turn_rate",
    "velocity",
]

#: ``controller_status`` codes of a held estimate and a refused sample.
ESTIMATE_HELD = int(ControllerStatus.ESTIMATE_HELD)
ESTIMATE_REFUSED = int(ControllerStatus.ESTIMATE_REFUSED)


@dataclass(frozen=True)
class TableRow:
    """One row of Table III (and of the contact table); None: not available in the log."""

    estimator: str
    position_mean_mm: float  #: [mm]
    position_std_mm: float  #: [mm]
    angle_mean_deg: float | None  #: [deg]; None: no true normal in the log
    angle_std_deg: float | None  #: [deg]
    n_ticks: int
    run: str = ""  #: the log's stem
    force_mean_n: float | None = None  #: force along n_hat in follow [N]
    force_std_n: float | None = None  #: [N]
    desired_force_n: float | None = None  #: controller.desired_force [N]
    tilt_end_deg: float | None = None  #: tool tilt from the start pose's z at the end [deg]
    tilt_max_deg: float | None = None  #: its maximum in follow [deg]
    turn_rate_mean_deg_s: float | None = None  #: mean turn rate of the estimate [deg/s]
    held_ticks: int = 0  #: ticks the estimate was held (no excitation)
    refused_ticks: int = 0  #: ticks the estimator refused the sample
    normal_end_base: tuple[float, float, float] | None = None  #: n_hat at the end, base
    estimate_moved_deg: float | None = None  #: its angle from the initial guess [deg]
    ended: str | None = None  #: how a run that stopped on a fault ended (the log's message)
    follow_s: float = 0.0  #: seconds of following the row covers [s]


@dataclass(frozen=True)
class RunErrors:
    """Per-tick errors of one run over its follow phase (what the tables and figures show)."""

    label: str  #: estimator name
    t: np.ndarray  #: (N,) time since the follow phase started [s]
    position_error_mm: np.ndarray  #: (N,) in-plane position error [mm]
    angular_error_deg: np.ndarray | None  #: (N,) estimate to true normal [deg]; None: unknown
    tcp_position_base: np.ndarray  #: (N, 3) actual TCP position, base [m]
    desired_position_base: np.ndarray  #: (N, 3) desired TCP position, base [m]
    plane_normal_base: np.ndarray  #: (3,) unit normal of the path's plane, base
    plane_origin_base: np.ndarray  #: (3,) centre of the desired path, base [m]
    stem: str = ""  #: the log's file stem (names the figures)
    normal_est_base: np.ndarray | None = None  #: (N, 3) estimated normal, base
    normal_true_base: np.ndarray | None = None  #: (N, 3) true normal, base (None: unknown)
    initial_normal_base: np.ndarray | None = None  #: (3,) the estimator's initial guess
    truth: str | None = None  #: where the true normal came from ("log", "plate log")
    along_path_lag_mm: np.ndarray | None = None  #: (N,) in-plane error behind the path [mm]
    path_speed: float = float("nan")  #: median speed of the desired path [m/s]
    normal_force_n: np.ndarray | None = None  #: (N,) force along n_hat [N]
    tilt_deg: np.ndarray | None = None  #: (N,) tool z from the start pose's z [deg]
    turn_rate_deg_s: np.ndarray | None = None  #: (N,) how fast n_hat turns [deg/s]
    excitation: np.ndarray | None = None  #: (N,) the estimator's excitation measure
    held: np.ndarray | None = None  #: (N,) bool, estimate held (no excitation)
    refused_ticks: int = 0  #: ticks the estimator refused the sample
    config: RunConfig | None = None  #: what the run's config says
    ended: str | None = None  #: how a run that stopped on a fault ended (None: no fault)
    fault_name: str | None = None  #: that fault's name, e.g. "TILT"

    def row(self) -> TableRow:
        """The run's row of Table III."""
        ang = self.angular_error_deg
        return TableRow(
            estimator=self.label,
            position_mean_mm=float(np.mean(self.position_error_mm)),
            position_std_mm=float(np.std(self.position_error_mm)),
            angle_mean_deg=None if ang is None else float(np.mean(ang)),
            angle_std_deg=None if ang is None else float(np.std(ang)),
            n_ticks=int(self.t.size),
            run=self.stem,
            force_mean_n=_stat(self.normal_force_n, np.mean),
            force_std_n=_stat(self.normal_force_n, np.std),
            desired_force_n=self.config.desired_force if self.config else None,
            tilt_end_deg=None if self.tilt_deg is None else float(self.tilt_deg[-1]),
            tilt_max_deg=_stat(self.tilt_deg, np.max),
            turn_rate_mean_deg_s=_stat(self.turn_rate_deg_s, np.mean),
            held_ticks=int(np.sum(self.held)) if self.held is not None else 0,
            refused_ticks=self.refused_ticks,
            ended=self.ended,
            follow_s=float(self.t[-1]) if self.t.size else 0.0,
            **self._estimate_end(),
        )

    def _estimate_end(self) -> dict:
        """The estimate at the end of following and its angle from the initial guess."""
        if self.normal_est_base is None or not self.t.size:
            return {}
        n = self.normal_est_base[-1] / np.linalg.norm(self.normal_est_base[-1])
        out: dict = {"normal_end_base": tuple(float(v) for v in n)}
        if self.initial_normal_base is not None:
            c = float(np.clip(n @ self.initial_normal_base, -1.0, 1.0))
            out["estimate_moved_deg"] = float(np.degrees(np.arccos(c)))
        return out


def _stat(x: np.ndarray | None, fn) -> float | None:
    if x is None:
        return None
    x = x[np.isfinite(x)]
    return float(fn(x)) if x.size else None


def run_errors(
    log: LoadedLog,
    plate: LoadedLog | None = None,
    plate_base_pose_follower: Sequence[float] | None = None,
) -> RunErrors:
    """Errors of one follower log over its follow phase; ``plate``: the plate robot's log.

    With ``plate``, the true normal is the plate log's (plate robot base frame), interpolated at
    the follower's host times and rotated into the follower's base frame
    (:func:`plate_base_rotation`); follow ticks outside the plate log's span are left out, and
    a plate log that does not overlap the follow phase at all is a ValueError giving both
    spans. Without ``plate`` and without a true normal in the log, ``angular_error_deg`` is
    None. Raises ValueError if no follow-phase tick remains.
    """
    ticks = log.ticks
    mask = _follow_mask(log)
    tcp6 = vector(ticks, COLUMNS["tcp_pose"], 6, "TCP pose")
    tcp = tcp6[:, :3]
    desired = vector(ticks, COLUMNS["desired_pose"], 6, "desired pose")[:, :3]
    n_est = vector(ticks, COLUMNS["normal_est"], 3, "estimated normal")
    _keep(mask, log, "a finite pose and estimate", np.all(np.isfinite(n_est), axis=1)
          & np.all(np.isfinite(tcp6), axis=1) & np.all(np.isfinite(desired), axis=1))
    n_true, truth = _true_normal(log, mask, plate, plate_base_pose_follower)
    if n_true is not None:
        _keep(mask, log, "a known true normal", np.all(np.isfinite(n_true), axis=1))
    plane = _plane_normal(ticks, desired, mask)
    t = scalar(ticks, COLUMNS["time"], "time")[mask]
    t = t - t[0]
    tcp_m, des_m, n_m = tcp[mask], desired[mask], n_est[mask]
    return RunErrors(
        label=log.label,
        t=t,
        position_error_mm=in_plane_error(tcp_m, des_m, plane) * 1e3,
        angular_error_deg=(None if n_true is None
                           else np.degrees(angular_error(n_m, n_true[mask]))),
        tcp_position_base=tcp_m,
        desired_position_base=des_m,
        plane_normal_base=plane,
        plane_origin_base=np.mean(des_m, axis=0),
        stem=log.stem,
        normal_est_base=n_m,
        normal_true_base=None if n_true is None else n_true[mask],
        initial_normal_base=_initial_normal(n_est, mask),
        truth=truth,
        along_path_lag_mm=along_path_lag(tcp_m, des_m, plane, t) * 1e3,
        path_speed=_median(np.linalg.norm(velocity(des_m, t), axis=1)),
        config=run_config(log, plate_moved=plate is not None or _sim_experiment(log)),
        **_fault(log),
        **_contact_measures(log, mask, t, n_est, tcp6),
    )


def _fault(log: LoadedLog) -> dict[str, str]:
    """``ended`` (the log's closing message) and ``fault_name`` if the run stopped on a fault."""
    fault, message = log.meta.get("fault"), log.meta.get("message")
    if not isinstance(fault, int) or fault == 0:
        return {}
    try:
        name = lookup(fault).name
    except (KeyError, ValueError):
        name = f"fault {fault}"
    return {"ended": message if isinstance(message, str) and message else name,
            "fault_name": name}


def _follow_mask(log: LoadedLog) -> np.ndarray:
    """The follow-phase ticks (every tick of a log without phases); ValueError if none."""
    ticks = log.ticks
    mask = np.ones(ticks.shape[0], dtype=bool)
    if log.follow_phase is not None:
        mask &= np.asarray(ticks["phase"]) == log.follow_phase
        if not np.any(mask):
            why = log.meta.get("message")
            raise ValueError(f"{log.stem}: the run never reached the follow phase"
                             + (f" ({why})" if isinstance(why, str) and why else ""))
    return mask


def _keep(mask: np.ndarray, log: LoadedLog, what: str, rows_ok: np.ndarray) -> None:
    """``mask &= rows_ok`` in place; ValueError naming ``what`` if no tick remains."""
    mask &= rows_ok
    if not np.any(mask):
        raise ValueError(f"{log.stem}: no follow-phase tick with {what}")


def _contact_measures(log: LoadedLog, mask: np.ndarray, t: np.ndarray, n_est: np.ndarray,
                      tcp6: np.ndarray) -> dict:
    """The measures that need no ground truth (RunErrors fields), over the ``mask`` ticks."""
    ticks = log.ticks
    status = _optional(ticks, "controller_status")
    excitation = _optional(ticks, "excitation")
    return {
        "normal_force_n": _normal_force(ticks, n_est, mask),
        "tilt_deg": np.degrees(tool_tilt(tcp6[mask], _start_pose(log, tcp6))),
        "turn_rate_deg_s": turn_rate(t, n_est[mask]),
        "excitation": None if excitation is None else excitation[mask],
        "held": None if status is None else status[mask] == ESTIMATE_HELD,
        "refused_ticks": 0 if status is None else int(np.sum(status[mask] == ESTIMATE_REFUSED)),
    }


def _median(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def _sim_experiment(log: LoadedLog) -> bool:
    """The log is from ``ur-surface sim`` (the plate robot tilted the plate)."""
    return log.meta.get("world") in ("ur_surface_sim.experiment", "sim.experiment")


def _optional(ticks: np.ndarray, key: str) -> np.ndarray | None:
    return scalar(ticks, COLUMNS[key], key) if has_columns(ticks, key) else None


def _true_normal(log: LoadedLog, mask: np.ndarray, plate: LoadedLog | None,
                 base_pose: Sequence[float] | None) -> tuple[np.ndarray | None, str | None]:
    """The true normal (N, 3) in the follower's base frame and its source, or (None, None)."""
    ticks = log.ticks
    if plate is not None:
        host = scalar(ticks, COLUMNS["host_time"], "host time")
        p_host = scalar(plate.ticks, COLUMNS["host_time"], "host time (plate log)")
        check_overlap(log, host[mask], plate, p_host)
        p_normal = vector(plate.ticks, COLUMNS["normal_true"], 3, "true normal (plate log)")
        R_plate = plate_base_rotation(plate, base_pose)
        return align_true_normal(host, p_host, p_normal) @ R_plate.T, "plate log"
    if not has_columns(ticks, "normal_true", 3):
        return None, None
    n_true = vector(ticks, COLUMNS["normal_true"], 3, "true normal")
    if not np.any(np.all(np.isfinite(n_true[mask]), axis=1)):
        return None, None
    return n_true, "log"


def _initial_normal(n_est: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The estimator's initial guess: the first finite estimate of the log up to following."""
    first_follow = int(np.argmax(mask))
    finite = np.flatnonzero(np.all(np.isfinite(n_est[: first_follow + 1]), axis=1))
    n0 = n_est[finite[0]] if finite.size else n_est[first_follow]
    return n0 / np.linalg.norm(n0)


def _normal_force(ticks: np.ndarray, n_est: np.ndarray, mask: np.ndarray) -> np.ndarray | None:
    """``f_ext . n_hat`` [N] in follow (pressing into the surface: positive), None if unlogged."""
    if not has_columns(ticks, "wrench", 6):
        return None
    w = vector(ticks, COLUMNS["wrench"], 6, "wrench")[mask, :3]
    return np.einsum("ij,ij->i", w, n_est[mask])


def _start_pose(log: LoadedLog, tcp6: np.ndarray) -> np.ndarray:
    """The start pose (6,): the config's task.start_pose_base, else the first finite TCP pose."""
    task = log.config.get("task") if isinstance(log.config, dict) else None
    pose = task.get("start_pose_base") if isinstance(task, dict) else None
    try:
        p = np.asarray(pose, dtype=float)
        if p.shape == (6,) and np.all(np.isfinite(p)):
            return p
    except (TypeError, ValueError):
        pass
    finite = np.flatnonzero(np.all(np.isfinite(tcp6), axis=1))
    return tcp6[finite[0]]


def _plane_normal(ticks: np.ndarray, desired: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The path plane's normal: the logged one, else the best-fit plane of the desired path."""
    if has_columns(ticks, "plane_normal", 3):
        m = vector(ticks, COLUMNS["plane_normal"], 3, "path plane normal")[mask]
        m = m[np.all(np.isfinite(m), axis=1)]
        if m.size:
            v = np.mean(m, axis=0)
            return v / np.linalg.norm(v)
    pts = desired[mask]
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.shape[0] < 3:
        raise ValueError("cannot find the path plane: fewer than 3 desired positions")
    _, s, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
    if s[1] < 1e-9:
        raise ValueError("cannot find the path plane: the desired path is a line or a point")
    return vt[2] / np.linalg.norm(vt[2])
