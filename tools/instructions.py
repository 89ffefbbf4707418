"""Instructions per servo tick / per simulation step, counted by valgrind (noise-free).

    python tools/instructions.py [--what tick|sim] [--estimator NAME] [--method markers|difference]

Timings on this shared 2-core machine move by a factor of two with the other tenants; the
number of instructions executed does not. The workload runs under ``valgrind --tool=callgrind``
(about 50x slower than native):

- ``tick``: :func:`tools.bench.time_tick` (the whole FOLLOW tick of ``run_session`` on the
  bench's stand-in driver, the log writer thread running), ``--estimator`` as in
  ``tools/bench.py``. With ``--method markers`` (the default when a C compiler and valgrind's
  ``callgrind.h`` are there) a tiny helper library, compiled into a temporary directory and
  loaded with ctypes, zeroes the counters at a FOLLOW tick (after ``--warmup`` ticks) and
  dumps them ``--ticks`` ticks later, from the loop's ``on_tick`` hook: exactly the ticks,
  nothing of start-up or of closing the log. The loop's thread is the figure; the other
  threads' share (the log writer, which flushes every 0.2 s of wall time, so its share per
  tick grows when valgrind runs slower on a loaded machine) is printed apart.
  ``--live``: the same with the live view on and a client subscribed (``live.tick``); its
  server process and the client run outside valgrind.
  ``--method difference`` runs the workload twice (2000 and 6000 ticks) and divides the
  difference by the extra ticks; that also counts what grows with the run's length outside
  the ticks (closing the log compresses every row), so it reads higher;
- ``sim``: :func:`ur_surface_sim.experiment.run_job` of the ``paper`` scenario with RGD (both
  robots, the plant, the plate script, both logs), by the difference of 1 s and 3 s of follow.

Works on older checkouts too (it only needs ``tools/bench.py``'s ``time_tick`` and
``ur_surface.loop.run_session``): run it from the checkout to compare.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

TICK = """
import sys
sys.path.insert(0, {tools!r})
import bench
if {estimator!r} is not None:
    bench.TICK_ESTIMATOR[0] = {estimator!r}
bench.time_tick({n})
print("ticks", {n})
"""

TICK_MARKED = """
import ctypes, sys
sys.path.insert(0, {tools!r})
import bench
import ur_surface.loop as loop_package
from ur_surface.loop import Phase
if {estimator!r} is not None:
    bench.TICK_ESTIMATOR[0] = {estimator!r}
mark = ctypes.CDLL({lib!r})
FOLLOW, WARM, TICKS = Phase.FOLLOW, {warmup}, {ticks}
run_session = loop_package.run_session

def marked_session(config, driver, *args, on_tick=None, **kwargs):
    count = [0]

    def hook(loop):
        if on_tick is not None:
            on_tick(loop)
        if loop.phase == FOLLOW:
            k = count[0]
            count[0] = k + 1
            if k == WARM:
                mark.cg_zero()
            elif k == WARM + TICKS:
                mark.cg_dump(b"follow ticks")

    return run_session(config, driver, *args, on_tick=hook, **kwargs)

loop_package.run_session = marked_session
bench.time_tick(WARM + TICKS + 10, live={live})
print("ticks", TICKS)
"""

SIM = """
import tempfile
from ur_surface_sim import experiment as E
with tempfile.TemporaryDirectory() as tmp:
    job = E.Job({config!r}, "paper", "rgd", E.SCENARIOS["paper"].overrides, tmp, duration={n})
    r = E.run_job(job)
print("ticks", r.ticks)
"""

MARKER_C = """
#include <valgrind/callgrind.h>
void cg_zero(void) { CALLGRIND_ZERO_STATS; }
void cg_dump(const char *what) { CALLGRIND_DUMP_STATS_AT(what); }
"""


def _valgrind(code: str, out_file: str, *options: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out_file}", "--dump-instr=no",
         *options, sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
        check=False,
    )


def count(code: str) -> tuple[int, int, int]:
    """(instructions of the main thread, of the other threads, ticks) of running ``code``.

    The other threads (a log writer that flushes every 0.2 s of wall time) do more work per
    tick the slower valgrind runs, so they are counted apart.
    """
    with tempfile.TemporaryDirectory(prefix="ur_surface_instr_") as tmp:
        proc = _valgrind(code, str(Path(tmp) / "callgrind.out"), "--separate-threads=yes")
        per_thread = _per_thread(Path(tmp))
    t = re.search(r"^ticks (\d+)", proc.stdout, re.MULTILINE)
    if proc.returncode != 0 or 1 not in per_thread or t is None:
        raise SystemExit(f"instructions: the run failed:\n{proc.stderr[-2000:]}")
    main = per_thread.pop(1)
    return main, sum(per_thread.values()), int(t.group(1))


def _per_thread(directory: Path, trigger: re.Pattern | None = None) -> dict[int, int]:
    """{thread number: instructions} of the callgrind files in ``directory``.

    ``trigger``: only the files of the dump it names (the markers' client request).
    """
    per_thread: dict[int, int] = {}
    for path in directory.glob("callgrind.out*"):
        text = path.read_text(errors="replace")
        if trigger is not None and not trigger.search(text[:20000]):
            continue
        thread = re.search(r"^thread: (\d+)", text, re.MULTILINE)
        total = re.search(r"^(?:summary|totals): (\d+)", text, re.MULTILINE)
        if thread and total:
            per_thread[int(thread.group(1))] = per_thread.get(int(thread.group(1)), 0) + int(
                total.group(1))
    return per_thread


def build_marker(directory: Path) -> Path | None:
    """The helper library with the callgrind client requests (None: no compiler or header)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    src, lib = directory / "cgmark.c", directory / "cgmark.so"
    src.write_text(MARKER_C)
    proc = subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", str(lib), str(src)],
                          capture_output=True, text=True, check=False)
    return lib if proc.returncode == 0 else None


def count_marked(lib: Path, directory: Path, estimator: str | None, warmup: int,
                 ticks: int, live: bool = False) -> tuple[int, int]:
    """Instructions of ``ticks`` FOLLOW ticks between the two markers: (the loop's thread,
    the other threads).

    The other threads' share (the log writer's flushes, every ``log.flush_interval`` of wall
    time) depends on how fast valgrind ran, so it is reported apart.
    """
    code = TICK_MARKED.format(tools=str(REPO / "tools"), estimator=estimator, lib=str(lib),
                              warmup=warmup, ticks=ticks, live=live)
    proc = _valgrind(code, str(directory / "callgrind.out"), "--separate-threads=yes")
    trigger = re.compile(r"^desc: Trigger: Client Request: follow ticks$", re.MULTILINE)
    per_thread = _per_thread(directory, trigger)
    if proc.returncode != 0 or 1 not in per_thread:
        raise SystemExit(f"instructions: the run failed:\n{proc.stderr[-2000:]}")
    return per_thread[1], sum(v for k, v in per_thread.items() if k != 1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--what", choices=("tick", "sim"), default="tick")
    ap.add_argument("--estimator", help="estimator of the tick (default: config/paper.yaml's)")
    ap.add_argument("--method", choices=("markers", "difference"),
                    help="tick: count between markers (default when a C compiler is there) "
                    "or by the difference of two run lengths")
    ap.add_argument("--ticks", type=int, default=3000, help="markers: FOLLOW ticks counted")
    ap.add_argument("--warmup", type=int, default=500, help="markers: FOLLOW ticks before")
    ap.add_argument("--live", action="store_true",
                    help="markers: with the live view on and a client subscribed (bench.py's "
                    "live.tick; the server and the client run natively, untraced)")
    ap.add_argument("--small", type=float, help="difference: small size (2000 ticks / 1 s)")
    ap.add_argument("--large", type=float, help="difference: large size (6000 ticks / 3 s)")
    args = ap.parse_args(argv)
    if shutil.which("valgrind") is None:
        raise SystemExit("instructions: valgrind is not installed")
    if args.what == "tick" and args.method != "difference":
        with tempfile.TemporaryDirectory(prefix="ur_surface_instr_") as tmp:
            lib = build_marker(Path(tmp))
            if lib is None and args.method == "markers":
                raise SystemExit("instructions: cannot build the marker library (needs cc and "
                                 "valgrind's callgrind.h); use --method difference")
            if lib is not None:
                loop, others = count_marked(lib, Path(tmp), args.estimator, args.warmup,
                                            args.ticks, args.live)
                print(f"{loop / args.ticks / 1e3:.1f} k instructions per FOLLOW tick in the "
                      f"loop's thread (tools/bench.py's tick, "
                      f"{args.estimator or 'config estimator'}"
                      f"{', live view on' if args.live else ''}; {args.ticks} ticks between "
                      f"markers); other threads meanwhile {others / args.ticks / 1e3:.1f} k "
                      "per tick (the log writer, the live view's feeder: depend on valgrind's "
                      "speed)")
                return 0
        print("instructions: no C compiler: counting by the difference of two runs")
    if args.what == "tick":
        small, large = int(args.small or 2000), int(args.large or 6000)

        def make(n):
            return TICK.format(tools=str(REPO / "tools"), n=n, estimator=args.estimator)
    else:
        small, large = args.small or 1.0, args.large or 3.0

        def make(n):
            return SIM.format(config=str(REPO / "config" / "paper.yaml"), n=n)
    (i1, o1, t1), (i2, o2, t2) = count(make(small)), count(make(large))
    if t2 <= t1:
        raise SystemExit("instructions: the large run must have more ticks than the small one")
    per, others = (i2 - i1) / (t2 - t1), (o2 - o1) / (t2 - t1)
    unit = "FOLLOW tick (tools/bench.py's tick, by difference)" if args.what == "tick" else (
        "2 ms step of the paper experiment (both robots)")
    print(f"{per / 1e3:.0f} k instructions per {unit} in the main thread  "
          f"({i1 / 1e9:.2f} G for {t1} ticks, {i2 / 1e9:.2f} G for {t2} ticks); other threads "
          f"meanwhile {others / 1e3:.0f} k per {'tick' if args.what == 'tick' else 'step'} (the "
          "log writer: varies with valgrind's speed, may read below 0)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
