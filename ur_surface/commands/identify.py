"""``ur-surface identify``: measure the cell and propose stable gains.

It measures the servo delay, the contact stiffness and the friction, and writes the proposed
gains as a YAML overlay for ``--config``.

Order as in ``run``: parse and validate everything (config files, experiment sizes against
the limits) -> only then connect -> the experiments (:mod:`ur_surface.identify.experiments`,
every safety rule of ``run``, logged like a run) -> the fits and the recommendation -> the
overlay. Exit codes as ``run``'s: 0 done, 1 fault (arm stopped) or a fit failed, 2 bad
configuration or command line (nothing connected), 3 connection failed or lost, 130 SIGINT,
143 SIGTERM.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "measure the cell (servo delay, contact stiffness, friction) and propose stable gains"

DESCRIPTION = """\
Short, bounded experiments at task.start_pose_base, with every safety rule of 'run':
free space: a 5 mm servoL step and a 3 mm chirp (0.2-5 Hz) -> servo delay and bandwidth;
contact: the approach of 'run', then two held force levels (0.5 and 1.0 x
controller.desired_force) -> contact stiffness; four 20 mm slides (out and back along two
perpendicular directions) -> friction coefficient and anisotropy. Prints every figure with its
uncertainty and recommends controller.position.d_contact / m_contact (>= 45 deg phase margin),
controller.feedforward_time and estimator.fusion.friction; --out writes them as a YAML overlay
to give 'run' as a second --config.
"""

EPILOG = """\
examples:
  ur-surface identify --config config/paper.yaml --mock --out cell.yaml
  ur-surface identify --config config/paper.yaml --robot-ip 192.168.1.100 --out cell.yaml
  ur-surface run --config config/paper.yaml --config cell.yaml --robot-ip 192.168.1.100

exit codes: 0 done, 1 fault (the arm was stopped) or a fit failed, 2 bad configuration or
command line (nothing was connected), 3 connection failed or lost, 130 SIGINT, 143 SIGTERM.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments to ``parser``."""
    parser.description = DESCRIPTION
    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--config", metavar="FILE", action="append", default=None,
                        help="YAML config; repeat to layer files (later ones override)")
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument("--robot-ip", metavar="IP", help="connect to a UR controller over RTDE")
    target.add_argument("--mock", action="store_true",
                        help="in-process simulated UR5e (the config's sim section)")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        help="override a config value (YAML value); repeatable")
    parser.add_argument("--out", metavar="FILE", help="write the recommended settings here")
    parser.add_argument("--log-dir", metavar="DIR", help="log directory (log.directory)")


def _error(message: str) -> int:
    print(f"ur-surface identify: {message}", file=sys.stderr)
    return 2


def _check_before_connecting(config, plan) -> str | None:
    """What can be known before connecting: the excursions inside the workspace box."""
    import numpy as np

    from ur_surface.geometry import matrix_from_rotvec

    start = np.asarray(config.task.start_pose_base, dtype=float)
    R = matrix_from_rotvec(start[3:])
    lim = config.limits
    lo, hi = np.asarray(lim.workspace_min), np.asarray(lim.workspace_max)
    reach = max(plan.step, plan.chirp_amplitude) + plan.slide_length
    deep = config.task.approach_max_distance
    corners = [start[:3] + a * R[:, 0] * reach + b * R[:, 1] * reach + c * deep * R[:, 2]
               for a in (-1, 1) for b in (-1, 1) for c in (0, 1)]
    for p in corners:
        if np.any(p < lo) or np.any(p > hi):
            return ("the experiments around task.start_pose_base (free space +-5 mm, slides "
                    "+-20 mm, approach task.approach_max_distance) leave limits.workspace_min/max")
    if not config.log.directory:
        return "log.directory is empty"
    return None


def main(args: argparse.Namespace) -> int:
    """Run ``ur-surface identify``; returns the exit status."""
    from ur_surface.identify.experiments import IdentifyLoop

    config, problem = _checked_config(args, IdentifyLoop.plan)
    if config is None or problem:
        return _error(problem)

    from ur_surface.commands.run import connect
    from ur_surface.identify import analysis
    from ur_surface.loop import run_session

    driver = connect(config, args.mock, "identify")
    if driver is None:
        return 3
    import time

    name = config.log.name or time.strftime("%Y%m%dT%H%M%SZ_identify", time.gmtime())
    with driver:
        result = run_session(config, driver, loop_class=IdentifyLoop, log_name=name,
                             meta={"command": "identify"})
    print(f"ur-surface identify: experiments {result.message}; the arm was stopped",
          file=sys.stderr)
    if result.log_path is not None:
        print(f"ur-surface identify: log {result.log_path}", file=sys.stderr)
    if result.exit_code:
        return result.exit_code
    return _analyse(analysis, result.loop, config, args)


def _checked_config(args: argparse.Namespace, plan) -> tuple[object, str | None]:
    """The validated config (None if it is not) and the first pre-connect check that fails."""
    from ur_surface.config import ConfigError, load_config

    overrides = list(args.set)
    if args.log_dir is not None:
        overrides.append(f"log.directory={args.log_dir!s}")
    if args.robot_ip:
        overrides.append(f"robot.ip={args.robot_ip}")
    try:
        config = load_config(args.config, overrides)
    except ConfigError as exc:
        return None, str(exc)
    problem = _check_before_connecting(config, plan)
    if problem:
        return None, problem
    if args.out is not None and not Path(args.out).parent.resolve().is_dir():
        return None, f"--out: no such directory: {Path(args.out).parent}"
    return config, None


def _analyse(analysis, loop, config, args: argparse.Namespace) -> int:
    """Fit the experiments' figures, print the report, write the ``--out`` overlay; the status."""
    try:
        figures = analysis.analyse(loop)
    except ValueError as exc:
        print(f"ur-surface identify: a fit failed: {exc}", file=sys.stderr)
        return 1
    rec = analysis.recommend(figures, config)
    for line in analysis.report(figures, rec, config):
        print(line)
    if args.out is not None:
        source = " --config ".join(args.config) if args.config else "<defaults>"
        Path(args.out).write_text(analysis.overlay_yaml(figures, rec, config, source))
        print(f"overlay: {args.out}")
    return 0
