"""``ur-surface replay LOG``: estimators run open loop on a recorded follow log's samples."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = ("run estimators open loop on a recorded follow log: angular errors, stability figures, "
        "Fig. 6, gain sweeps")

EPILOG = """examples:
  ur-surface replay logs/run1.npz                         # the logged estimator and gains
  ur-surface replay logs/run1.npz --estimator rgd --estimator rgd-n --set estimator.rgd.gamma=5
  ur-surface replay logs/run1.npz --estimator rgd --sweep gamma=0.1:1000:log:20
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments to ``p``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    parser.add_argument("log", metavar="LOG", help="follow log (.npz, or a killed run's journal)")
    parser.add_argument("--estimator", dest="estimators", action="append", default=[],
                        metavar="NAME", help="estimator to replay (repeatable, or a comma list; "
                        "default: the logged one)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a gain of the logged config, e.g. "
                        "--set estimator.rgd.gamma=300 (repeatable)")
    parser.add_argument("--sweep", action="append", default=[],
                        metavar="KEY=LOW:HIGH[:log|lin][:N]",
                        help="replay each estimator at N values of one parameter, e.g. "
                        "gamma=0.1:1000:log:20 (repeatable)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="directory for the figures (default: <log stem>_replay next to "
                        "the log)")
    parser.add_argument("--no-figures", action="store_true", help="print the tables only")


def main(args: argparse.Namespace) -> int:
    """Run the subcommand with the parsed ``args``; return the exit status."""
    from ur_surface.config import ConfigError
    from ur_surface.replay import core, figures
    from ur_surface.replay.samples import ReplayError, extract

    def fail(message: str) -> int:
        print(f"ur-surface replay: {message}", file=sys.stderr)
        return 2

    try:
        sweeps = [core.parse_sweep(s) for s in args.sweep]
    except ValueError as exc:
        return fail(str(exc))
    try:
        samples = extract(args.log)
    except (ReplayError, ConfigError, FileNotFoundError) as exc:
        return fail(str(exc))
    except (OSError, ValueError, KeyError) as exc:
        return fail(f"{args.log}: cannot read the log: {exc}")
    names = [n.strip() for item in args.estimators for n in item.split(",") if n.strip()]
    names = names or [samples.estimator]
    try:  # every estimator and override checked before anything runs
        ests = [core.build(samples, n, args.overrides) for n in names]
        for spec in sweeps:
            for n in names:
                core.build(samples, n, [*args.overrides, spec.override(n, spec.values[0])])
    except (ConfigError, ValueError) as exc:
        return fail(str(exc))
    n_follow = int(samples.follow.sum())
    print(f"{samples.path}: {n_follow} follow ticks ({samples.t[samples.follow][-1]:.1f} s), "
          f"logged estimator {samples.estimator}; true normal "
          f"{'known' if samples.has_truth else 'not in this log'}")
    results = []
    for est in ests:
        r = core.replay(samples, est)
        core.summarize(samples, r)
        results.append(r)
    print(figures.format_summary(samples, results))
    out = Path(args.out) if args.out else samples.path.with_name(
        samples.path.name.split(".")[0] + "_replay")
    paths = [] if args.no_figures else [figures.plot_fig6(samples, results,
                                                          out / "fig6_replay.png")]
    paths += _sweeps(samples, names, sweeps, args, out)
    for p in paths:
        print(f"figure: {p}")
    return 0


def _sweeps(samples, names: list[str], sweeps: list, args: argparse.Namespace, out: Path
            ) -> list[Path]:
    """Each sweep for each estimator: a table, and a plot per sweep."""
    from ur_surface.replay import core, figures

    paths = []
    for spec in sweeps:
        curves = {n: core.sweep(samples, n, spec, args.overrides) for n in names}
        for n, rows in curves.items():
            print()
            print(figures.format_sweep(n, spec, rows, samples.has_truth))
        if not args.no_figures:
            key = spec.key.replace(".", "_")
            paths.append(figures.plot_sweep(samples, spec, curves, out / f"sweep_{key}.png"))
    return paths
