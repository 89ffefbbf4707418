"""``ur-surface sim --config config/paper.yaml``: the paper's experiment in simulation.

Runs IAL, RGD, RGD-RE, RGD-N and fusion (``--estimators``) in every selected scenario (plate
robot + follower in one simulated world, lock step), prints Table III beside the paper's values
for each scenario, writes Figs. 4-7 and prints where everything is. Every invocation writes into
a new folder ``sim_out/<UTC time>/`` unless ``--out`` names one (an existing, non-empty one only
with ``--force``).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

HELP = ("run the paper's experiment in simulation: Table III and Figs. 4-7 for IAL, RGD, RGD-RE, "
        "RGD-N and fusion")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments to ``p``."""
    from ur_surface_sim.experiment import DEFAULT_ESTIMATORS, SCENARIOS

    scen = ", ".join(f"{s.name} ({s.doc})" for s in SCENARIOS.values())
    parser.add_argument("--config", default=None, metavar="FILE", action="append",
                        help="config file (default: built-in defaults = the paper's values); "
                        "repeat to layer files (later ones override)")
    parser.add_argument("--scenario", default="all", metavar="NAME",
                        help=f"scenario to run, or 'all' (default). Known: {scen}")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="follow duration per run [s] (default: task.follow_duration, 60)")
    parser.add_argument("--estimators", default=",".join(DEFAULT_ESTIMATORS), metavar="LIST",
                        help="comma-separated estimators (default: "
                        f"{','.join(DEFAULT_ESTIMATORS)})")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="directory for logs and figures (default: a new folder "
                        "sim_out/<UTC time> per invocation)")
    parser.add_argument("--force", action="store_true",
                        help="write into --out even if it already holds files (they may be "
                        "overwritten)")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="parallel processes (default: the CPUs available; 1: in process)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a config value, e.g. "
                        "--set estimator.rgd.gamma=300 (repeatable)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    from ur_surface.live import add_live_argument

    add_live_argument(parser)  # one run: one --scenario and one --estimators


def main(args: argparse.Namespace) -> int:
    """Run the subcommand with the parsed ``args``; return the exit status."""
    from ur_surface import report
    from ur_surface_sim import experiment

    chosen = _chosen_runs(args, experiment)
    if chosen is None:
        return 2
    scenarios, estimators = chosen
    durations = _follow_durations(args, scenarios, estimators)
    live = _open_live(args, scenarios, estimators) if durations is not None else False
    out = _output_dir(args.out, args.force) if live is not False else None
    if out is None:
        if live:
            live.close()
        return 2
    from ur_surface.preflight.inputs import output_dir_problem

    problem = output_dir_problem(out, "--out")
    if problem:
        print(f"ur-surface sim: {problem}", file=sys.stderr)
        if live:
            live.close()
        return 2
    args.out = str(out)
    jobs = experiment.make_jobs(args.config, scenarios, args.out, estimators, args.overrides,
                                args.duration)
    n_procs = args.jobs if args.jobs is not None else experiment.default_jobs()
    n_procs = max(1, min(n_procs, len(jobs)))
    print(f"running {len(jobs)} simulations ({', '.join(scenarios)} x {', '.join(estimators)}) "
          f"on {n_procs} process{'es' if n_procs > 1 else ''}", file=sys.stderr)
    results, status = _run(experiment, jobs, n_procs, args, live)
    if results is None:
        return status
    return _print_results(results, scenarios, Path(args.out), report, durations)


def _chosen_runs(args: argparse.Namespace, experiment) -> tuple[list[str], list[str]] | None:
    """The scenarios and estimators to run; None after saying what is wrong.

    Checks ``--scenario``, then ``--duration``, ``--jobs`` and ``--estimators``.
    """
    if args.scenario == "all":
        scenarios = list(experiment.SCENARIOS)
    elif args.scenario in experiment.SCENARIOS:
        scenarios = [args.scenario]
    else:
        known = ", ".join(experiment.SCENARIOS)
        print(f"ur-surface sim: --scenario: unknown {args.scenario!r} (expected all, {known})",
              file=sys.stderr)
        return None
    from ur_surface.preflight.inputs import count_problem
    from ur_surface.preflight.inputs import positive_seconds_problem as seconds_problem

    estimators = [e.strip() for e in args.estimators.split(",") if e.strip()]
    problem = (seconds_problem(args.duration, "--duration") or count_problem(args.jobs, "--jobs")
               or ("" if estimators else "--estimators: expected a comma-separated list of "
                   f"estimators, got {args.estimators!r}"))
    if problem:
        print(f"ur-surface sim: {problem}", file=sys.stderr)
        return None
    return scenarios, estimators


def _run(experiment, jobs: list, n_procs: int, args: argparse.Namespace, live
         ) -> tuple[list | None, int]:
    """Run the jobs, SIGTERM interrupting them as SIGINT does; the results and 0.

    After an interruption: None and the exit status, the message said. ``live`` is closed on
    every way out.
    """

    def on_sigterm(signum: int, frame: object) -> None:
        raise experiment.RunsInterruptedError(143)

    previous = signal.signal(signal.SIGTERM, on_sigterm)
    try:
        return experiment.run_jobs(jobs, n_procs, show_progress=not args.no_progress,
                                   on_start=live.attach_loop if live else None), 0
    except KeyboardInterrupt:
        print("ur-surface sim: interrupted; the logs so far are under " + args.out,
              file=sys.stderr)
        return None, 130
    except experiment.RunsInterruptedError as exc:
        print(f"ur-surface sim: {exc}; the logs so far are under {args.out}", file=sys.stderr)
        return None, exc.exit_code
    finally:
        signal.signal(signal.SIGTERM, previous)
        if live is not None:
            live.close()


def _open_live(args: argparse.Namespace, scenarios: list[str], estimators: list[str]):
    """The ``--live`` view (None without it), or False after saying why it cannot be."""
    from ur_surface.live import LiveError, open_live

    if args.live is not None and (len(scenarios) != 1 or len(estimators) != 1):
        print("ur-surface sim: --live shows one run: choose one --scenario and one --estimators",
              file=sys.stderr)
        return False
    try:
        return open_live(args.live, "sim")  # one job: it runs in this process
    except LiveError as exc:
        print(f"ur-surface sim: {exc}", file=sys.stderr)
        return False


def _follow_durations(args: argparse.Namespace, scenarios: list[str], estimators: list[str]
                      ) -> dict[str, float] | None:
    """Validate every (scenario, estimator) config before anything runs.

    Returns the follow duration per scenario [s], or None (and the message) on a bad config.
    """
    from ur_surface.config import ConfigError, load_config
    from ur_surface.paths import PathError, make_path
    from ur_surface_sim import experiment

    durations = {}
    try:
        for name in scenarios:
            for est in estimators:
                cfg = load_config(args.config, [*experiment.SCENARIOS[name].overrides,
                                                *args.overrides], estimator=est)
                make_path(cfg.task.path, cfg.robot.servo_settings().period)  # reads a CSV now
                durations[name] = (args.duration if args.duration is not None
                                   else cfg.task.follow_duration)
    except (ConfigError, PathError) as exc:
        print(f"ur-surface sim: {exc}", file=sys.stderr)
        return None
    return durations


def _output_dir(out: str | None, force: bool) -> Path | None:
    """The folder for this invocation: ``out``, else a new ``sim_out/<UTC time>[-k]``.

    None and a message when ``out`` holds files and ``force`` is not given.
    """
    if out is not None:
        path = Path(out)
        if path.exists() and not path.is_dir():
            print(f"ur-surface sim: --out {out}: exists and is not a directory", file=sys.stderr)
            return None
        if path.is_dir() and any(path.iterdir()) and not force:
            print(f"ur-surface sim: --out {out} already holds files (earlier results?): choose "
                  "another folder, or add --force to write into it", file=sys.stderr)
            return None
        return path
    import datetime as dt

    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d-%H%M%S")
    path, k = Path("sim_out") / stamp, 1
    while path.exists():
        k += 1
        path = Path("sim_out") / f"{stamp}-{k}"
    return path


def _print_results(results, scenarios, out: Path, report, durations: dict) -> int:
    failed = [r for r in results if not r.ok]
    print()
    print("time per run (closed loop, both robots, plant and logging included; CPU: this "
          "run's process alone, the speed on an idle core):")
    for r in results:
        print(f"  {r.job.scenario:<6} {r.job.estimator:<7} {r.sim_time:6.1f} s simulated in "
              f"{r.wall_time:6.2f} s wall = {r.realtime_factor:5.1f}x real time, "
              f"{r.cpu_time:6.2f} s CPU = {r.cpu_realtime_factor:5.1f}x   ({r.message})")
    status = 0
    for name in scenarios:
        runs = []
        for r in results:
            if r.job.scenario != name or r.log_path is None:
                continue
            try:
                runs.append(report.run_errors(report.load(r.log_path)))
            except (KeyError, ValueError, OSError) as exc:
                print(f"  {name}/{r.job.estimator}: no Table III figures: {exc}")
                status = 1
        if not runs:
            continue
        from ur_surface_sim.experiment import SCENARIOS

        sc = SCENARIOS[name]
        rows = [run.row() for run in runs]
        print()
        print(report.format_table(
            rows, paper=report.PAPER_TABLE_III,
            title=f"Table III, scenario '{name}': {sc.doc}, {durations[name]:g} s of following "
                  f"per run (computed | paper: 60 s)"))
        print(report.ordering_line(rows))
        caption = f"scenario '{name}': circle r = 50 mm at {_circle_hz(sc)} Hz"
        for p in report.write_figures(runs, out / name, caption=caption):
            print(f"figure: {p}")
    print()
    for r in results:
        print(f"log: {r.log_path}   plate log: {r.plate_log_path}")
    if failed:
        for r in failed:
            if r.exit_code != 0:
                print(f"ur-surface sim: {r.job.scenario}/{r.job.estimator} ended with exit "
                      f"status {r.exit_code}: {r.message}", file=sys.stderr)
            else:
                print(f"ur-surface sim: {r.job.scenario}/{r.job.estimator}: the plate robot "
                      f"stopped early ({r.plate_status}): {r.plate_message}", file=sys.stderr)
        return 1
    return status


def _circle_hz(scenario) -> str:
    """The circle frequency a scenario sets (for figure captions)."""
    for o in scenario.overrides:
        if o.startswith("task.path.circle.frequency="):
            return o.split("=", 1)[1]
    return "?"
