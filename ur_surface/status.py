"""The live status line and the end-of-run summary of ``ur-surface run``.

:class:`StatusLine` runs in its own thread and reads the newest committed log row
(:meth:`ur_surface.log.LogWriter.latest`), so the servo loop never formats or writes text. At
most ``rate`` updates a second (default 4) on a terminal (one line rewritten with a carriage
return); on
a pipe or file one line a second. Shown: phase, time since the run's first tick [s] (robot
time; not the raw controller clock, which on a real UR counts from the controller's boot),
contact force along ``n_hat`` [N], how fast the estimate turns [deg/s], the angle to the true
normal when the driver knows it [deg], loop rate [Hz] and deadline misses.

:func:`summarize` computes the summary from a finished log: duration, mean and std of the
normal force in the follow phase, the final angle error (when the truth is known), deadline
misses, compute-time percentiles, the estimate's held ticks and refused samples, the sensor
guard's held samples, dropped rows and the log path. What a log can not give is said, with
why, instead of a NaN.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from ur_surface.controller import ControllerStatus
from ur_surface.log import LogWriter, RunLog
from ur_surface.phases import PHASE_LABELS, Phase

__all__ = ["RunSummary", "StatusLine", "summarize"]

_PHASES = PHASE_LABELS
PHASE_FOLLOW = Phase.FOLLOW  #: the old name of ``ur_surface.phases.Phase.FOLLOW``
_ESTIMATE_HELD = int(ControllerStatus.ESTIMATE_HELD)
_ESTIMATE_REFUSED = int(ControllerStatus.ESTIMATE_REFUSED)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = float(np.clip(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0))
    return math.degrees(math.acos(c))


class StatusLine:
    """A background thread printing one status line from the log's newest row.

    ``misses`` returns the loop's deadline-miss count (an int read across threads).
    """

    def __init__(
        self,
        writer: LogWriter,
        stream: TextIO,
        *,
        misses: Callable[[], int] = lambda: 0,
        rate: float = 4.0,
    ) -> None:
        self._writer = writer
        self._stream = stream
        self._misses = misses
        self._tty = bool(getattr(stream, "isatty", lambda: False)())
        self._interval = 1.0 / rate if self._tty else 1.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ur_surface-status", daemon=True)
        idx = writer.index
        self._i_phase, self._i_t = idx("phase"), idx("t")
        self._i_ctrl, self._i_backoff = idx("controller_status"), idx("backoff")
        self._s_w = writer.where("wrench_ext_base")
        self._s_n = writer.where("normal_est")
        self._s_true = writer.where("normal_true")
        self._last: tuple[float, int, float, np.ndarray] | None = None  # (wall, rows, t, n)
        self._t0: float | None = None  # controller time of the run's first tick [s]
        self.lines = 0

    def start(self) -> StatusLine:
        """Start the status thread; returns self."""
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the status thread and end the line."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        if self._tty and self.lines:
            self._stream.write("\n")
            self._stream.flush()

    def _run(self) -> None:
        while not self._stop.wait(self._interval):
            line = self.format()
            if line is None:
                continue
            end = "\r" if self._tty else "\n"
            try:
                self._stream.write(("\r\033[K" if self._tty else "") + line + end)
                self._stream.flush()
            except (OSError, ValueError):
                return
            self.lines += 1

    def format(self) -> str | None:
        """The status line for the newest row (None before the first row)."""
        row = self._writer.latest()
        if row is None:
            return None
        now, rows = time.monotonic(), self._writer.rows
        phase = _PHASES.get(int(row[self._i_phase]), "?")
        if self._t0 is None:
            first = self._writer.first()
            self._t0 = float((first if first is not None else row)[self._i_t])
        n = row[self._s_n]
        force = float(np.dot(row[self._s_w][:3], n)) if np.all(np.isfinite(n)) else math.nan
        if not math.isfinite(force):
            force = float(np.linalg.norm(row[self._s_w][:3]))
        parts = [f"{phase:>8}", f"t {row[self._i_t] - self._t0:7.2f} s", f"F {force:6.2f} N"]
        if self._last is not None and np.all(np.isfinite(n)) and np.all(np.isfinite(self._last[3])):
            dt_robot = row[self._i_t] - self._last[2]
            if dt_robot > 0:
                parts.append(f"dn {_angle_deg(n, self._last[3]) / dt_robot:6.2f} deg/s")
        n_true = row[self._s_true]
        if np.all(np.isfinite(n_true)) and np.all(np.isfinite(n)):
            parts.append(f"err {_angle_deg(n, n_true):5.2f} deg")
        if self._last is not None and now > self._last[0]:
            parts.append(f"{(rows - self._last[1]) / (now - self._last[0]):6.0f} Hz")
        parts.append(f"misses {self._misses()}")
        if int(row[self._i_ctrl]) == _ESTIMATE_HELD:
            parts.append("estimate held (no excitation)")
        if row[self._i_backoff] > 0:
            parts.append("backing off (force soft limit)")
        self._last = (now, rows, float(row[self._i_t]), n.copy())
        return " | ".join(parts)


@dataclass
class RunSummary:
    """Figures of one run, from its log (NaN: not available; :meth:`lines` says why)."""

    duration: float  #: robot time from the first to the last row [s]
    follow_duration: float  #: robot time in FOLLOW [s]
    force_mean: float  #: mean force along n_hat in FOLLOW [N] (NaN without follow rows)
    force_std: float  #: its standard deviation [N]
    final_angle_error_deg: float  #: angle between n_hat and the true normal at the end [deg]
    mean_angle_error_deg: float  #: mean angle error in FOLLOW [deg]
    deadline_misses: int
    compute_us_p50: float
    compute_us_p99: float
    rows: int
    dropped_rows: int
    log_path: Path
    follow_rows: int = 0  #: rows in FOLLOW
    truth_known: bool = False  #: the driver logged a true normal (the mock, the simulation)
    estimate_held: int = 0  #: FOLLOW ticks the estimate was held (too little excitation)
    estimate_refused: int = 0  #: FOLLOW ticks the estimator refused the sample
    samples_held: int = 0  #: sensor samples the guard replaced by the last valid one

    def lines(self) -> list[str]:
        """The summary as printable lines (no NaN: what is not known is said, with why)."""
        if not self.rows:
            return ["duration             n/a (no tick was logged: the run stopped before "
                    "the servo loop)", *self._end_lines()]
        out = [f"duration        {self.duration:8.2f} s robot time "
               f"({self.follow_duration:.2f} s following)"]
        if self.follow_rows:
            out.append(f"normal force    {self.force_mean:8.2f} +- {self.force_std:.2f} N "
                       "in follow")
        else:
            out.append("normal force         n/a (the run never reached the follow phase)")
        out.append(self._angle_line())
        out.extend(self._held_lines())
        out.append(f"deadline misses {self.deadline_misses:8d}")
        if math.isfinite(self.compute_us_p50):
            out.append(f"compute time    {self.compute_us_p50:8.1f} us median, "
                       f"{self.compute_us_p99:.1f} us p99")
        else:
            out.append("compute time         n/a (no servo tick computed a command)")
        return [*out, *self._end_lines()]

    def _angle_line(self) -> str:
        if math.isfinite(self.final_angle_error_deg):
            return (f"angle error     {self.final_angle_error_deg:8.2f} deg at the end "
                    f"(mean {self.mean_angle_error_deg:.2f} deg in follow)")
        if not self.follow_rows:
            return "angle error          n/a (the run never reached the follow phase)"
        if self.truth_known:
            return "angle error          n/a (no follow tick with both normals finite)"
        return ("angle error          n/a (the driver does not know the true normal, as on a "
                "real robot; ur-surface report --plate takes it from a plate robot's log)")

    def _held_lines(self) -> list[str]:
        out = []
        if self.follow_rows:
            share = 100.0 * self.estimate_held / self.follow_rows
            out.append(f"estimate held   {self.estimate_held:8d} ticks in follow ({share:.1f} %:"
                       " too little excitation, the last estimate kept)")
            out.append(f"estimate refused {self.estimate_refused:7d} samples in follow (the "
                       "estimator refused the contact velocity; estimate kept)")
        out.append(f"samples held    {self.samples_held:8d} (the sensor guard replaced a spike "
                   "or NaN by the last valid sample)")
        return out

    def _end_lines(self) -> list[str]:
        out = []
        if self.dropped_rows:
            out.append(f"log rows lost   {self.dropped_rows:8d} (the writer could not keep up)")
        out.append(f"log             {self.log_path} ({self.rows} rows)")
        return out


def summarize(log: RunLog) -> RunSummary:
    """Compute the :class:`RunSummary` of a log."""
    ticks = log.ticks
    rows = int(ticks.shape[0])
    nan = math.nan
    t = ticks["t"] if rows else np.zeros(0)
    follow = ticks["phase"] == Phase.FOLLOW if rows else np.zeros(0, bool)
    duration = float(t[-1] - t[0]) if rows > 1 else 0.0
    n_true_all = log.vector("normal_true") if rows else np.zeros((0, 3))
    truth_known = bool(np.any(np.all(np.isfinite(n_true_all), axis=1)))
    force_mean = force_std = final_err = mean_err = nan
    follow_duration = 0.0
    status = ticks["controller_status"][follow] if rows else np.zeros(0, int)
    if np.any(follow):
        w = log.vector("wrench_ext_base")[follow, :3]
        n = log.vector("normal_est")[follow]
        f_n = np.einsum("ij,ij->i", w, n)
        force_mean, force_std = float(np.mean(f_n)), float(np.std(f_n))
        tf = t[follow]
        follow_duration = float(tf[-1] - tf[0])
        final_err, mean_err = _angle_errors(n, n_true_all[follow])
    compute = ticks["compute_us"][np.isfinite(ticks["compute_us"])] if rows else np.zeros(0)
    p50, p99 = (
        (float(np.percentile(compute, 50)), float(np.percentile(compute, 99)))
        if compute.size
        else (nan, nan)
    )
    return RunSummary(
        duration=duration,
        follow_duration=follow_duration,
        force_mean=force_mean,
        force_std=force_std,
        final_angle_error_deg=final_err,
        mean_angle_error_deg=mean_err,
        deadline_misses=int(np.sum(ticks["deadline_miss"])) if rows else 0,
        compute_us_p50=p50,
        compute_us_p99=p99,
        rows=rows,
        dropped_rows=int(log.meta.get("dropped_rows", 0)),
        log_path=log.path,
        follow_rows=int(np.sum(follow)),
        truth_known=truth_known,
        estimate_held=int(np.sum(status == _ESTIMATE_HELD)),
        estimate_refused=int(np.sum(status == _ESTIMATE_REFUSED)),
        samples_held=int(log.meta.get("held_samples", 0)),
    )


def _angle_errors(n_est: np.ndarray, n_true: np.ndarray) -> tuple[float, float]:
    """(final, mean) angle [deg] between estimated and true normal.

    Over the rows where both are finite; NaN, NaN where none is.
    """
    known = np.all(np.isfinite(n_true), axis=1) & np.all(np.isfinite(n_est), axis=1)
    if not np.any(known):
        return math.nan, math.nan
    c = np.clip(np.einsum("ij,ij->i", n_est[known], n_true[known]), -1.0, 1.0)
    err = np.degrees(np.arccos(c))
    return float(err[-1]), float(np.mean(err))
