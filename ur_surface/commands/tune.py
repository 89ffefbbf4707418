"""``ur-surface tune``: gains for the user's own cell, by closed-loop simulation of its config."""

from __future__ import annotations

import argparse
import contextlib
import shlex
import signal
import sys
from pathlib import Path

HELP = ("search estimator (or controller) gains by closed-loop simulation of your config "
        "(optuna; one machine or many sharing a storage)")

EPILOG = """examples:
  ur-surface tune --config my_cell.yaml --estimator rgd --param gamma=1:5000:log --trials 40
  ur-surface tune --config config/paper.yaml --scenario paper --estimator rgd-n \\
      --param gamma=0.1:100:log --param v_min=0.001:0.02:log
  # several machines, one study (run the same command on each):
  ur-surface tune --config my_cell.yaml --estimator rgd --param gamma=1:5000:log \\
      --trials 200 --storage postgresql://user:pw@db-host/tune --study cell3-rgd
the best gains: tune_out/<study>/best.yaml, and printed as --set overrides for run / sim
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments to ``p``."""
    from ur_surface_sim.tune.trial import OBJECTIVES

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    a = parser.add_argument
    a("--config", default=None, metavar="FILE", help="your config (default: built-in defaults)")
    a("--estimator", required=True, metavar="NAME", help="estimator to tune (rgd, rgd-n, ...)")
    a("--param", dest="params", action="append", required=True, metavar="KEY=LOW:HIGH[:log|lin]",
      help="searched parameter: the estimator's own (gamma) or a dotted config key "
      "(controller.position.d_contact); repeatable")
    a("--trials", type=int, default=30, metavar="N",
      help="trials in the study (shared by every process joining it; default 30)")
    a("--objective", choices=list(OBJECTIVES), default="angle",
      help="what to minimise: " + "; ".join(f"{k}: {v}" for k, v in OBJECTIVES.items()))
    a("--scenario", choices=["config", "paper", "fast"], default="config",
      help="config: your config's own path and speed (default); paper / fast: the paper's "
      "circle at 0.05 / 0.5 Hz")
    a("--duration", type=float, default=None, metavar="S",
      help="follow duration per trial [s] (default: task.follow_duration)")
    a("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
      help="override a config value for every trial (repeatable)")
    a("--jobs", type=int, default=None, metavar="N",
      help="trials run at once on this machine (default: the CPUs available)")
    a("--storage", default=None, metavar="URL",
      help="optuna storage shared by several processes or machines (sqlite:///tune.db, "
      "postgresql://...); default: in memory")
    a("--study", default=None, metavar="NAME",
      help="study name in the storage (default: <config>_<estimator>_<scenario>_<objective>)")
    a("--seed", type=int, default=0, metavar="S", help="sampler seed (default 0)")
    a("--out", default=None, metavar="DIR", help="output directory (default tune_out/<study>)")
    a("--no-reference", action="store_true",
      help="do not simulate the config's own gains for comparison")
    a("--keep-logs", action="store_true", help="keep every trial's logs under DIR/trials")


def _fail(message: str, code: int = 2) -> int:
    print(f"ur-surface tune: {message}", file=sys.stderr)
    return code


class _UsageError(ValueError):
    """Bad command line or config: one line, exit status 2, nothing ran."""


def _check(args: argparse.Namespace, tr) -> tuple[tuple, list[str]]:
    """The parsed parameters and the overrides every trial gets.

    Every key and both ends of every range are validated against the config, before anything
    runs.
    """
    from ur_surface.config import ConfigError, load_config
    from ur_surface_sim.tune import space

    try:
        params = tuple(space.parse_param(p) for p in args.params)
    except ValueError as exc:
        raise _UsageError(str(exc)) from None
    if len({p.key for p in params}) != len(params):
        raise _UsageError("--param: a parameter is given twice")
    if args.trials < 1 or (args.jobs is not None and args.jobs < 1):
        raise _UsageError("--trials and --jobs must be at least 1")
    if args.duration is not None and not args.duration > 0:
        raise _UsageError("--duration: expected a positive number of seconds")
    scen = () if args.scenario == "config" else tr.experiment().SCENARIOS[args.scenario].overrides
    base = [*scen, *args.overrides]
    try:
        load_config(args.config, base, estimator=args.estimator)
        for p in params:
            for v in (p.low, p.high):
                load_config(args.config, [*base, p.override(args.estimator, v)],
                            estimator=args.estimator)
    except ConfigError as exc:
        raise _UsageError(str(exc)) from None
    return params, base


def main(args: argparse.Namespace) -> int:
    """Run the subcommand with the parsed ``args``; return the exit status."""
    from ur_surface_sim.tune import study as st
    from ur_surface_sim.tune import trial as tr

    try:
        params, base = _check(args, tr)
    except _UsageError as exc:
        return _fail(str(exc))
    stem = Path(args.config).stem if args.config else "defaults"
    name = args.study or f"{stem}_{args.estimator}_{args.scenario}_{args.objective}"
    out = Path(args.out) if args.out else Path("tune_out") / name
    setup = st.StudySetup(name, args.estimator, args.scenario, args.objective, params, args.seed)
    try:
        study = st.open_study(setup, args.storage)
    except st.StudyMismatchError as exc:
        return _fail(str(exc))
    except Exception as exc:  # bad URL, unreachable database: one line, nothing ran
        return _fail(f"--storage {args.storage}: {type(exc).__name__}: {exc}")
    config_path = str(Path(args.config).resolve()) if args.config else None

    def make_spec(number: int, values: dict[str, float]) -> tr.TrialSpec:
        sets = tuple(p.override(args.estimator, values[p.key]) for p in params if p.key in values)
        return tr.TrialSpec(number, config_path, args.scenario, args.estimator,
                            (*base, *sets), str(out / "trials"), args.duration, args.keep_logs)

    jobs = args.jobs if args.jobs is not None else tr.experiment().default_jobs()
    jobs = max(1, min(jobs, args.trials))
    print(f"study {name!r}: minimise {tr.OBJECTIVES[args.objective]} of {args.estimator} on "
          f"scenario {args.scenario}, {args.trials} trials, {jobs} at a time on this machine"
          + (f", storage {args.storage}" if args.storage else ""), file=sys.stderr)
    terminated: list[int] = []

    def on_sigterm(signum: int, frame: object) -> None:
        terminated.append(signum)
        raise KeyboardInterrupt  # the same clean stop as Ctrl-C

    previous = signal.signal(signal.SIGTERM, on_sigterm)
    try:
        reference = _reference(study, make_spec, args, tr)
        mine = _run(study, setup, make_spec, args.trials, jobs, args.objective, st)
    except KeyboardInterrupt:
        what = "terminated" if terminated else "interrupted"
        print(f"ur-surface tune: {what}; the trials so far are in study {name!r}",
              file=sys.stderr)
        return 143 if terminated else 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(f"\nthis process ran {len(mine)} of the study's {len(study.trials)} trials")
    return _write_results(study, args, params, reference, out, stem)


def _write_results(study, args, params, reference, out: Path, stem: str) -> int:
    """The table, trials.csv, best.yaml and objective.png; exit status 1 if nothing completed."""
    from ur_surface_sim.tune import output
    from ur_surface_sim.tune.trial import OBJECTIVES

    command = "ur-surface tune " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    print(output.best_table(study, params, args.objective, reference=reference))
    paths = [output.write_csv(study, params, out / "trials.csv")]
    best = output.write_overlay(study, args.estimator, params, args.objective,
                                out / "best.yaml", command)
    ref_value = reference.get(args.objective) if reference else None  # None: it failed
    title = (f"{args.estimator} on scenario '{args.scenario}' ({stem}): "
             f"{OBJECTIVES[args.objective]} per trial")
    paths.append(output.plot_objective(study, params, args.objective, out / "objective.png",
                                       title, ref_value))
    for p in paths:
        print(f"written: {p}")
    if best is None:
        return _fail("no trial completed (see the failures above)", 1)
    sets = " ".join(f"--set {shlex.quote(o)}" for o in output.best_overrides(
        study, args.estimator, params))
    print(f"best gains: {best}\n  as overrides on your config: --config "
          f"{args.config or '<your config>'} {sets}")
    return 0


def _reference(study, make_spec, args, tr) -> dict | None:
    """Figures of the config's own gains (one simulation, once per study), or None."""
    if args.no_reference:
        return None
    known = study.user_attrs.get("reference")
    if known is not None:
        return known
    print("simulating the config's own gains for reference ...", file=sys.stderr)
    outcome = tr.run_trial(make_spec(-1, {}))  # no trial values: the config's own
    figures = outcome.figures if outcome.ok else {"fault": outcome.reason}
    if not outcome.ok:
        print(f"  the config's own gains failed: {outcome.reason}", file=sys.stderr)
    study.set_user_attr("reference", figures)
    return figures


def _run(study, setup, make_spec, n_trials, jobs, objective, st) -> list[int]:
    from tqdm import tqdm

    tty = sys.stderr.isatty()
    done0 = len(study.get_trials(deepcopy=False))
    bar = tqdm(total=n_trials, initial=min(done0, n_trials), desc="trials", unit="trial",
               file=sys.stderr, disable=not tty, dynamic_ncols=True)

    def on_done(trial, outcome) -> None:
        values = ", ".join(f"{k}={v:.4g}" for k, v in trial.params.items())
        if outcome.ok:
            line = (f"trial {trial.number:4d} {values}: {outcome.value(objective):.4f} "
                    f"(angle {outcome.figures['angle']:.3f} deg, position "
                    f"{outcome.figures['position']:.3f} mm, force {outcome.figures['force']:.3f}"
                    f" N)")
        else:
            line = f"trial {trial.number:4d} {values}: FAILED: {outcome.reason}"
        tqdm.write(line, file=sys.stderr)
        bar.n = min(len(study.get_trials(deepcopy=False)), n_trials)
        with contextlib.suppress(ValueError):  # no completed trial yet
            bar.set_postfix(best=f"{study.best_value:.4g}")
        bar.refresh()

    try:
        return st.run_study(study, setup, make_spec, n_trials, jobs, on_done)
    finally:
        bar.close()
