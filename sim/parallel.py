"""Many runs of the experiment in worker processes, with a progress bar on stderr."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import queue
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from ur_surface_sim.job import Job, JobResult, RunsInterruptedError, run_job

__all__ = ["ProgressBar", "default_jobs", "run_jobs"]

_QUEUE: Any = None
_STOP: Any = None


def _init_worker(q: Any, stop_event: Any) -> None:
    global _QUEUE, _STOP
    _QUEUE, _STOP = q, stop_event
    # the parent handles Ctrl-C and SIGTERM: it sets the stop event, which the sessions poll
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _queue_progress(index: int, done: float, total: float) -> None:
    with contextlib.suppress(Exception):
        _QUEUE.put_nowait((index, done, total))


def _run_job_in_worker(job: Job) -> JobResult | None:
    if _STOP is not None and _STOP.is_set():
        return None  # interrupted before it started
    return run_job(job, _queue_progress, _STOP)


class ProgressBar:
    """One line per job on a terminal (redrawn in place), or a line per 25 % otherwise."""

    def __init__(self, labels: Sequence[str], stream: Any = None) -> None:
        self.labels = list(labels)
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.frac = [0.0] * len(labels)
        self._printed_quarter = [-1] * len(labels)
        self._drawn = False
        self._t0 = time.perf_counter()
        self._lock = threading.Lock()

    def update(self, index: int, done: float, total: float) -> None:
        with self._lock:
            self.frac[index] = min(1.0, done / total) if total > 0 else 1.0
            if self.tty:
                self._draw()
            else:
                quarter = int(self.frac[index] * 4)
                if quarter > self._printed_quarter[index]:
                    self._printed_quarter[index] = quarter
                    print(f"  {self.labels[index]:<16} {25 * quarter:3d} %", file=self.stream,
                          flush=True)

    def _draw(self) -> None:
        width = 30
        lines = []
        for label, f in zip(self.labels, self.frac, strict=True):
            n = round(f * width)
            lines.append(f"  {label:<16} [{'#' * n}{'.' * (width - n)}] {100 * f:5.1f} %")
        elapsed = time.perf_counter() - self._t0
        lines.append(f"  elapsed {elapsed:6.1f} s")
        if self._drawn:
            self.stream.write(f"\x1b[{len(lines)}F")
        self.stream.write("\n".join(f"{line}\x1b[K" for line in lines) + "\n")
        self.stream.flush()
        self._drawn = True


def run_jobs(jobs: Sequence[Job], n_procs: int, show_progress: bool = True,
             on_start: Callable[[Any], None] | None = None) -> list[JobResult]:
    """Run the jobs, ``n_procs`` at a time (1: in this process); results in job order.

    ``on_start`` (in-process runs only, ``n_procs`` = 1): :func:`run_job`'s hook.

    Raises :class:`RunsInterruptedError` after SIGINT or SIGTERM. ``n_procs`` = 1: the signal
    stops the running session. Otherwise the parent's KeyboardInterrupt (or the caller's
    RunsInterruptedError, e.g. from a SIGTERM handler) sets the event every running session
    polls; queued runs are cancelled. The logs written so far stay complete.
    """
    labels = [f"{j.scenario}/{j.estimator}" for j in jobs]
    bar = ProgressBar(labels) if show_progress else None
    if n_procs <= 1:
        return _run_in_process(jobs, bar, on_start)
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    stop_runs = ctx.Event()
    stop = threading.Event()
    thread = threading.Thread(target=_pump, args=(q, bar, stop), name="progress", daemon=True)
    thread.start()
    try:
        return _run_in_pool(jobs, n_procs, ctx, q, stop_runs)
    finally:
        stop.set()
        thread.join(timeout=1.0)
        _drain(q, bar)


def _pump(q: Any, bar: ProgressBar | None, stop: threading.Event) -> None:
    """Show the workers' progress updates until ``stop`` is set (the progress thread)."""
    while not stop.is_set():
        try:
            item = q.get(timeout=0.1)
        except queue.Empty:
            continue
        except (EOFError, OSError):
            return
        if bar is not None:
            bar.update(*item)


def _run_in_pool(jobs: Sequence[Job], n_procs: int, ctx: Any, q: Any, stop_runs: Any
                 ) -> list[JobResult]:
    """:func:`run_jobs` on ``n_procs`` worker processes; any way out stops and cancels them."""
    with ProcessPoolExecutor(n_procs, mp_context=ctx, initializer=_init_worker,
                             initargs=(q, stop_runs)) as pool:
        futures = [pool.submit(_run_job_in_worker, job) for job in jobs]
        try:
            return [f.result() for f in futures]
        except KeyboardInterrupt:
            _cancel(futures, stop_runs)
            raise RunsInterruptedError(130) from None
        except BaseException:
            _cancel(futures, stop_runs)
            raise


def _cancel(futures: list[Any], stop_runs: Any) -> None:
    """Stop the running sessions (within STOP_POLL_TICKS ticks) and cancel the queued ones."""
    stop_runs.set()
    for f in futures:
        f.cancel()


def _run_in_process(jobs: Sequence[Job], bar: ProgressBar | None,
                    on_start: Callable[[Any], None] | None) -> list[JobResult]:
    """:func:`run_jobs` with one process: one job after the other, signals stop the session."""
    results = []
    main = threading.current_thread() is threading.main_thread()
    for job in jobs:
        r = run_job(job, bar.update if bar else None, handle_signals=main,
                    on_start=on_start)
        if r.exit_code in (130, 143):
            raise RunsInterruptedError(r.exit_code)
        results.append(r)
    return results


def _drain(q: Any, bar: ProgressBar | None) -> None:
    """Show the progress updates still in the queue."""
    while True:
        try:
            item = q.get_nowait()
        except (queue.Empty, EOFError, OSError):
            break
        if bar is not None:
            bar.update(*item)


def default_jobs() -> int:
    """Worker processes: the CPUs this process may use (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)
