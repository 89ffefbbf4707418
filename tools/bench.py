"""Microseconds per call of the per-tick code: median and p99 over ``--calls`` calls per case.

    python tools/bench.py                      # every case, 100 000 calls each
    python tools/bench.py --only tick          # the whole servo-loop tick only
    python tools/bench.py --only tick --repeat 5   # the tick target (see below)
    python tools/bench.py --only tick --repeat 5 --estimator fusion
    python tools/bench.py --only estimator,admittance.step --calls 200000
    python tools/bench.py --only tick,live.tick --repeat 5   # --live's cost, back to back
    python tools/bench.py --only tick,live.tick --repeat 5 --paced --calls 15000  # at 500 Hz
    python tools/bench.py --list

Cases live in one registry (:data:`CASES`, see ``--list``); ``--only`` takes case names or
group prefixes (``geometry``, ``estimator``, ``controller``, ...), comma-separated:

- ``geometry.*``: the hot-path functions of :mod:`ur_surface.geometry` (eq. 2-3, the sphere,
  Algorithms 1-2, rotation conversions), each writing into a preallocated ``out``;
- ``scipy.*``: the ``scipy.spatial.transform.Rotation`` equivalents of the conversions;
  ``scipy.rotvec->matrix`` is the run's baseline and is always measured: every case is also
  printed as a multiple of it (``x scipy``), a figure that carries across machines better than
  microseconds on this shared 2-core box;
- ``estimator.<name>``: one :meth:`Estimator.update` of every registered estimator (Table I
  gains) on a circle in a tilted plane at 500 Hz;
- ``admittance.step``: one :meth:`Admittance.step` with Table II gains aligned to a normal
  (full matrices), ``admittance.step_aligned`` the same from the 12 gains and the normal;
- ``controller.*``: :class:`AdaptiveAdmittanceController`'s named steps and its whole ``step``;
- ``live.tick``: the same tick with the live view on (:mod:`ur_surface.live`: server on
  127.0.0.1, its thread publishing at 50 Hz, a Foxglove client subscribed in a child process);
  with ``tick`` selected too, each tick run is paired with a live.tick run (in alternating
  order) and the live view's cost is the median of the paired differences (issue 13 target:
  < 2 us on the median); the live thread's own CPU time per second is printed too;
- ``tick``: the whole servo-loop tick of the FOLLOW phase (``ur_surface.loop``: read, guard,
  eq. 2, force limits, estimate, path, Alg. 1-2, admittance, limits, servo_l, watchdog, log
  commit, period bookkeeping), run through :func:`ur_surface.loop.run_session` on an unpaced
  in-process driver (``BenchDriver``: the arm tracks every servoL target exactly, a flat surface
  pushes back with 5 kN/m) with the log writer thread running. The time between two calls of
  the loop's ``on_tick`` hook is one tick; ``driver.bench`` gives the share of the stand-in
  driver's own calls. Checked against the target (median <= 50 us, p99 <= 150 us).

``--paced`` runs the tick cases at 500 Hz, as on a robot (the drivers' sleep-then-spin wait for
the next period): a tick is then the time from the start of its period to its log commit, and
the log's period (median, max) and deadline misses are printed too. Back to back (the default)
is the worst case for ``live.tick``: the loop never sleeps, so the live thread can only run by
taking the interpreter from the loop; paced, it runs while the loop waits for its period.

``--repeat R`` measures every case R times, each time right after the baseline, and keeps the
run with the lowest median (the least disturbed by the other tenants of this machine, as
``timeit`` keeps its best repeat); for the tick every run is printed (median, p99, the loop's
own ``compute_us`` and the baseline measured just before it), with how many of the R runs met
the target, and the target is judged on the kept run.

Each call is timed alone with ``time.perf_counter_ns`` (its own cost is printed as
``timer overhead``, included in every figure); inputs cycle through a prepared pool so that
values vary but nothing is built per call. The garbage collector is frozen and disabled while a
case runs, as the servo loop does while following.
"""

from __future__ import annotations

import argparse
import gc
import math
import platform
import sys
import time

import numpy as np
import scipy

# bench_cases and bench_tick are beside this script (its folder is first on sys.path)
from bench_cases import BASELINE, CASES, Call, Case
from bench_tick import (  # noqa: F401  (time_tick: for tools/instructions.py)
    PACED,
    TICK_ESTIMATOR,
    TICK_EXTRA,
    TICK_TARGET_US,
    time_tick,
)

from ur_surface.estimators import ESTIMATORS

# --- running --------------------------------------------------------------------------------


def time_calls(fn: Call, calls: int) -> np.ndarray:
    """ns per call of ``fn(i)``, each call timed alone (after a short warm-up)."""
    for i in range(min(2000, calls)):
        fn(i)
    out = np.empty(calls, dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(calls):
        t0 = clock()
        fn(i)
        out[i] = clock() - t0
    return out


def measure(c: Case, calls: int) -> np.ndarray:
    """us per call of case ``c``, with the GC frozen and disabled."""
    fn = None if c.timer is not None else c.setup(calls)
    gc.collect()
    gc.freeze()
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        ns = c.timer(calls) if c.timer is not None else time_calls(fn, calls)
    finally:
        if was_enabled:
            gc.enable()
        gc.unfreeze()
    return ns * 1e-3


def select(only: str | None) -> list[str]:
    if not only:
        return list(CASES)
    names: list[str] = []
    for token in (t.strip() for t in only.split(",")):
        if not token:
            continue
        hits = [n for n in CASES if n == token or n.startswith(token + ".")]
        if not hits:
            raise SystemExit(f"bench: unknown case {token!r} (see --list)")
        names += [n for n in hits if n not in names]
    return names


def _parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma-separated case names or group prefixes")
    ap.add_argument("--calls", type=int, default=100_000, help="calls per case (default 1e5)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="measure each case this many times, keep the least disturbed run "
                    "(lowest median); every tick run is printed (default 1)")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    ap.add_argument("--estimator", choices=list(ESTIMATORS),
                    help="estimator of the tick case (default: config/paper.yaml's)")
    ap.add_argument("--paced", action="store_true",
                    help="run the tick cases at 500 Hz as on a robot (a tick: period start to "
                    "its log commit) instead of back to back")
    args = ap.parse_args(argv)
    if args.calls < 100:
        raise SystemExit("bench: --calls must be >= 100")
    if args.repeat < 1:
        raise SystemExit("bench: --repeat must be >= 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    TICK_ESTIMATOR[0] = args.estimator
    PACED[0] = args.paced
    if args.list:
        for c in CASES.values():
            print(f"{c.name:34s} {c.doc}")
        return 0
    names = select(args.only)
    # the baseline and the scipy equivalents of the selected cases are measured as well
    extra = [BASELINE] + [CASES[n].scipy_equivalent for n in names if CASES[n].scipy_equivalent]
    names += [n for n in dict.fromkeys(extra) if n not in names]
    print(f"ur_surface bench: {args.calls} calls per case, python {platform.python_version()}, "
          f"numpy {np.__version__}, scipy {scipy.__version__}, {platform.machine()}; "
          "GC frozen+disabled per case")
    overhead = measure(Case("timer", lambda calls: (lambda i: None), ""), args.calls)
    print(f"timer overhead (empty call, included in every figure): median "
          f"{np.median(overhead):.2f} us, p99 {np.percentile(overhead, 99):.2f} us")
    results, tick_runs, live_runs = run_cases(names, args.calls, args.repeat)
    _print_table(names, results)
    if "tick" in results:
        _print_tick(results["tick"], tick_runs, args)
    if live_runs:
        _print_live(tick_runs, live_runs)
    return 0


def run_cases(names: list[str], calls: int, repeat: int):
    """Measure every case ``repeat`` times: (best run per case, tick runs, live.tick runs).

    A run is (median us, p99 us) and, for the tick cases, (ticks, compute median, compute p99,
    baseline us, period median, period max, deadline misses). With both ``tick`` and
    ``live.tick`` selected, each tick run is followed by a live.tick run (alternating order:
    a drift of the machine's speed during a pair does not always favour the same one).
    """
    results: dict[str, tuple[float, ...]] = {}
    runs: dict[str, list[tuple[float, ...]]] = {"tick": [], "live.tick": []}
    paired = "tick" in names and "live.tick" in names
    for n in names:
        if paired and n == "live.tick":
            continue
        for k in range(repeat):
            order = ("tick", "live.tick") if k % 2 == 0 else ("live.tick", "tick")
            for case_name in order if paired and n == "tick" else (n,):
                # the baseline just before each run: how fast the machine was at that moment
                baseline = float(np.median(measure(CASES[BASELINE], calls)))
                us = measure(CASES[case_name], calls)
                run = (float(np.median(us)), float(np.percentile(us, 99)))
                if case_name in runs:
                    run += (len(us), *TICK_EXTRA["compute_us"], baseline,
                            *TICK_EXTRA["period_us"])
                    runs[case_name].append(run)
                if results.get(case_name) is None or run[0] < results[case_name][0]:
                    results[case_name] = run
    return results, runs["tick"], runs["live.tick"]


def _print_table(names: list[str], results: dict[str, tuple[float, ...]]) -> None:
    base = results[BASELINE][0]
    print(f"\n{'case':34s} {'median us':>10s} {'p99 us':>9s} {'x scipy':>8s} {'vs scipy eq.':>13s}")
    for n in names:
        med, p99 = results[n][:2]
        eq = CASES[n].scipy_equivalent
        speedup = f"{results[eq][0] / med:10.1f} x" if eq else ""
        print(f"{n:34s} {med:10.2f} {p99:9.2f} {med / base:8.2f} {speedup:>13s}")
    print(f"(x scipy: median / median of {BASELINE}; vs scipy eq.: how many times faster than "
          "the scipy call doing the same)")


def _print_tick(best: tuple[float, ...], tick_runs: list[tuple[float, ...]],
                args: argparse.Namespace) -> None:
    lim_med, lim_p99 = TICK_TARGET_US
    med, p99, n_ticks = best[:3]
    pacing = ("paced at 500 Hz (a tick: period start to log commit)" if args.paced
              else "unpaced (back to back)")
    print(f"\ntick ({args.estimator or 'rgd, the config'}), {pacing}: {n_ticks} FOLLOW ticks per "
          f"run; log rows {TICK_EXTRA['rows']}, dropped {TICK_EXTRA['dropped_rows']}; "
          f"realtime {TICK_EXTRA['realtime']}")
    print(f"{'run':>4s} {'median us':>10s} {'p99 us':>9s} {'compute med':>12s} "
          f"{'compute p99':>12s} {'baseline us':>12s}" + _PERIOD_HEAD * args.paced + "  target")
    passed = 0
    for k, run in enumerate(tick_runs, 1):
        ok = run[0] <= lim_med and run[1] <= lim_p99
        passed += ok
        print(f"{k:4d} {run[0]:10.2f} {run[1]:9.2f} {run[3]:12.1f} {run[4]:12.1f} "
              f"{run[5]:12.2f}" + _period(run) * args.paced + f"  {'PASS' if ok else 'FAIL'}")
    print("(compute: the loop's own compute_us, read -> servo_l; baseline: the median of "
          f"{BASELINE} measured just before the run"
          + ("; period: the log's period_us, misses: its deadline_miss flags)" if args.paced
             else ")"))
    ok = med <= lim_med and p99 <= lim_p99
    kept = "" if len(tick_runs) == 1 else (
        f" (the least disturbed of {len(tick_runs)} runs; {passed} of them met it)")
    print(f"TARGET whole tick: median {med:.1f} us <= {lim_med:.0f} us, p99 {p99:.1f} us <= "
          f"{lim_p99:.0f} us{kept}: {'PASS' if ok else 'FAIL'}")


_PERIOD_HEAD = f" {'period med':>11s} {'period max':>11s} {'misses':>7s}"


def _period(run: tuple[float, ...]) -> str:
    """Period columns of a paced tick run: median and max period_us, deadline misses."""
    return f" {run[6]:11.1f} {run[7]:11.1f} {run[8]:7d}"


def _print_live(tick_runs: list[tuple[float, ...]], live_runs: list[tuple[float, ...]]) -> None:
    """The live view's cost on the tick: each live.tick run against the tick run paired with it."""
    published, received = TICK_EXTRA.get("live", (0, 0))
    paced = PACED[0]
    print(f"\nlive.tick: the tick with --live on (server on 127.0.0.1, 50 Hz publishing, one "
          f"client subscribed; last run: {published} rows published, {received} /tcp_pose "
          f"messages received by the client); {'paced' if paced else 'unpaced'}")
    print(f"{'run':>4s} {'median us':>10s} {'p99 us':>9s} {'compute med':>12s} "
          f"{'off: median':>12s} {'on - off':>9s} {'off: p99':>9s}"
          + _PERIOD_HEAD * paced)
    deltas = []
    for k, run in enumerate(live_runs):
        off = tick_runs[k] if k < len(tick_runs) else (math.nan,) * len(run)
        deltas.append(run[0] - off[0])
        print(f"{k + 1:4d} {run[0]:10.2f} {run[1]:9.2f} {run[3]:12.1f} {off[0]:12.2f} "
              f"{deltas[-1]:9.2f} {off[1]:9.2f}" + _period(run) * paced)
    cpu = TICK_EXTRA.get("live_cpu", [])
    if cpu:
        wall = [c[1] for c in cpu]
        for what, k in (("feeding thread (the loop's process)", 0), ("server process", 3)):
            per_s = [c[k] / w * 1e3 for c, w in zip(cpu, wall, strict=True) if w > 0]
            per_row = [c[k] / c[2] * 1e6 for c in cpu if c[2] > 0]
            print(f"live view {what}: {np.median(per_s):.1f} ms of CPU per second of run, "
                  f"{np.median(per_row):.0f} us per published row (median of {len(per_s)} runs)")
        print(f"rows skipped (server behind): {sum(c[4] for c in cpu)} in {len(cpu)} runs")
    if tick_runs:
        on, off = min(r[0] for r in live_runs), min(r[0] for r in tick_runs)
        d = float(np.median(deltas))
        print(f"TARGET live view cost on the tick median: {d:+.2f} us (median of the "
              f"{len(deltas)} paired differences; best runs on {on:.2f} / off {off:.2f} us)"
              f" < 2 us: {'PASS' if d < 2.0 else 'FAIL'}")


if __name__ == "__main__":
    sys.exit(main())
