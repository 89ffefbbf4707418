"""``ur-surface run``: the surface-following task on a real UR (``--robot-ip``) or the mock.

Order: parse and validate the config (with ``--estimator``, ``--set``, ``--duration``) and the
path file -> only then connect -> :func:`ur_surface.loop.run_session` (move to start, zero F/T,
approach, settle, follow, retract; logged every tick) -> summary. Exit codes as in
:mod:`ur_surface.cli`: 0 done, 1 fault (arm stopped), 2 bad config/command line (nothing
connected), 3 connection failed or lost, 130 SIGINT, 143 SIGTERM.
"""

from __future__ import annotations

import argparse
import sys

from ur_surface.config import ESTIMATOR_NAMES, Config, ConfigError, load_config
from ur_surface.drivers.base import DriverError
from ur_surface.paths import PathError, make_path

HELP = "follow a surface with the adaptive admittance controller (real robot or mock)"

DESCRIPTION = """\
Press the tool against a surface of unknown shape, follow the configured path on it while
estimating the surface normal online, and align the tool and the admittance gains to the
estimate (Iturrate et al., Algorithms 1-2, eq. 16). Phases: move to task.start_pose_base,
zero the F/T sensor, approach along the tool z until the contact force threshold, settle,
follow the path for task.follow_duration, retract. Every tick is logged to one .npz file
(ur_surface.log). A status line is printed on stderr, a summary at the end.
"""

EPILOG = """\
examples:
  ur-surface run --config config/paper.yaml --estimator rgd --mock --duration 10
  ur-surface run --config config/paper.yaml --estimator ial --robot-ip 192.168.1.100
  ur-surface run --config my_cell.yaml       (the robot at the config's robot.ip)
  ur-surface run --config config/paper.yaml --mock --set estimator.rgd.gamma=300 --paced

exit codes: 0 completed, 1 fault (the arm was stopped), 2 bad configuration or command line
(nothing was connected), 3 connection failed or lost, 130 SIGINT, 143 SIGTERM.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments to ``p``."""
    parser.description = DESCRIPTION
    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument(
        "--config", metavar="FILE", action="append", default=None,
        help="YAML config (default: built-in paper values); repeat to layer files, later ones "
        "overriding earlier ones (e.g. the overlay 'ur-surface identify' writes)",
    )
    parser.add_argument(
        "--estimator", choices=ESTIMATOR_NAMES, help="normal estimator (sets estimator.name)"
    )
    target = parser.add_mutually_exclusive_group()
    target.add_argument("--robot-ip", metavar="IP",
                        help="connect to a UR controller over RTDE (default: robot.ip)")
    target.add_argument(
        "--mock", action="store_true", help="in-process simulated UR5e (the config's sim section)"
    )
    parser.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="override a config value (YAML value), e.g. --set estimator.rgd.gamma=300; repeatable",
    )
    parser.add_argument(
        "--duration", type=float, metavar="S", help="follow duration [s] (task.follow_duration)"
    )
    parser.add_argument("--log-dir", metavar="DIR", help="log directory (log.directory)")
    parser.add_argument(
        "--paced",
        action="store_true",
        help="mock only: run in real time (default: as fast as it can)",
    )
    parser.add_argument("--quiet", action="store_true", help="no live status line")
    from ur_surface.live import add_live_argument

    add_live_argument(parser)


def _error(message: str) -> int:
    print(f"ur-surface run: {message}", file=sys.stderr)
    return 2


def load_run_config(args: argparse.Namespace) -> Config:
    """The validated config of a ``run`` invocation (raises ConfigError / PathError)."""
    overrides = list(args.set)
    if args.duration is not None:
        overrides.append(f"task.follow_duration={args.duration!r}")
    if args.log_dir is not None:
        overrides.append(f"log.directory={args.log_dir!s}")
    if args.paced:
        overrides.append("sim.paced=true")
    if args.robot_ip:
        overrides.append(f"robot.ip={args.robot_ip}")
    labels = {"task.follow_duration": "--duration", "log.directory": "--log-dir",
              "robot.ip": "--robot-ip", "estimator.name": "--estimator"}
    config = load_config(args.config, overrides, estimator=args.estimator, labels=labels)
    make_path(config.task.path, config.robot.servo_settings().period)  # reads a CSV path now
    return config


def preflight_refusal(config: Config, mock: bool) -> str:
    """The first pre-connect check that fails, as one line ("" when all pass).

    Start pose, path and retract in the box, path speeds, tool direction, reach
    (ur_surface.preflight); on the mock also where the simulated surface is (sim.preflight).
    """
    from ur_surface.preflight.findings import first_fail
    from ur_surface.preflight.static import precheck

    q_seed = config.sim.robots[0].q_init if mock else None
    findings = precheck(config, q_seed=q_seed)
    if mock and first_fail(findings) is None:
        from ur_surface_sim.preflight import sim_findings

        findings += sim_findings(config)
    fail = first_fail(findings)
    return f"refused before connecting: {fail.line()}" if fail else ""


def make_driver(config: Config, mock: bool):
    """Connect the driver the command line asks for (lazy imports: ur_rtde only for RTDE)."""
    servo = config.robot.servo_settings()
    if mock:
        from ur_surface_sim.mock_driver import MockDriver
        from ur_surface_sim.world import World

        return MockDriver(World(config.sim), "follower", servo, paced=config.sim.paced)
    from ur_surface.drivers.rtde import RTDEDriver

    driver = RTDEDriver(config.robot.ip, servo)
    mass = config.robot.payload_mass
    if mass is not None:  # the tool's weight, compensated by the controller from now on
        try:
            driver.set_payload(mass, config.robot.payload_cog_flange)
        except DriverError:
            driver.close()
            raise
    return driver


def connect(config: Config, mock: bool, command: str):
    """Connect :func:`make_driver`'s driver, saying where on stderr; None after saying why not."""
    where = "the mock" if mock else f"the robot at {config.robot.ip}"
    print(f"ur-surface {command}: connecting to {where} ...", file=sys.stderr)
    try:
        return make_driver(config, mock)
    except DriverError as exc:
        print(f"ur-surface {command}: connection failed: {exc}", file=sys.stderr)
        return None


def main(args: argparse.Namespace) -> int:
    """Run the subcommand with the parsed ``args``; return the exit status."""
    config, problem = _checked_config(args)
    if config is None or problem:
        return _error(problem)
    from ur_surface.live import LiveError, open_live

    try:
        live = open_live(args.live, "run")  # bound before anything connects
    except LiveError as exc:
        return _error(str(exc))
    result = _connect_and_run(config, args, live)
    if live is not None:
        live.close()
    if result is None:
        return 3
    print(f"ur-surface run: {result.message}; the arm was stopped", file=sys.stderr)
    if result.realtime:
        rt = result.realtime
        print(
            f"ur-surface run: real-time: SCHED_FIFO {rt.get('sched_fifo')}, "
            f"affinity {rt.get('affinity')}, GC frozen {rt.get('gc_frozen')}",
            file=sys.stderr,
        )
    if result.log_path is not None:
        _print_summary(result.log_path)
    return result.exit_code


def _checked_config(args: argparse.Namespace) -> tuple[Config | None, str]:
    """The validated config (None if it is not) and the first pre-connect check that fails."""
    from ur_surface.preflight.inputs import output_dir_problem, positive_seconds_problem

    if args.paced and not args.mock:
        return None, "--paced applies to --mock only (a real robot is always paced)"
    problem = positive_seconds_problem(args.duration, "--duration")
    if problem:
        return None, problem
    try:
        config = load_run_config(args)
    except (ConfigError, PathError) as exc:
        return None, str(exc)
    problem = output_dir_problem(config.log.directory, "--log-dir / log.directory")
    if problem:
        return None, problem
    return config, preflight_refusal(config, args.mock)


def _connect_and_run(config: Config, args: argparse.Namespace, live):
    """Connect and run the session with the status line and ``live``; None if connecting failed.

    The status lines are stopped when the session ends; ``live`` is the caller's to close.
    """
    from ur_surface.loop import run_session
    from ur_surface.status import StatusLine

    driver = connect(config, args.mock, "run")
    if driver is None:
        return None
    status: list[StatusLine] = []

    def start_status(loop) -> None:
        if live is not None:
            live.attach(loop.writer)
        if not args.quiet:
            status.append(
                StatusLine(loop.writer, sys.stderr, misses=lambda: loop.deadline_misses).start()
            )

    with driver:
        result = run_session(config, driver, on_start=start_status)
    for s in status:
        s.stop()
    return result


def _print_summary(log_path) -> None:
    """Print the run's summary from its log (stderr says so when the log cannot be read)."""
    from ur_surface.log import load_log
    from ur_surface.status import summarize

    try:
        for line in summarize(load_log(log_path)).lines():
            print(line)
    except (OSError, ValueError, KeyError) as exc:
        print(f"ur-surface run: could not summarise the log: {exc}", file=sys.stderr)
