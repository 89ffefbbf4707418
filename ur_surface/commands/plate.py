"""``ur-surface plate (--robot-ip IP | --mock) --config ...``: the second robot of Sec. V.

From the plate robot's current pose, rotates the plate with the paper's sinusoid (the config's
``plate:`` section, amplitude ramped in and out smoothly), streamed with servoL at the robot's
rate, and records the plate's true normal with controller and host timestamps into a log that
``ur-surface report FOLLOWER_LOG --plate PLATE_LOG`` aligns with the follower's. The pivot and
the axis are given in the robot's *active* TCP frame (set the TCP at the plate centre on the
pendant, or give the offset in ``plate.pivot_tcp``); nothing else on the robot is changed.

Stops cleanly on every way out (end of motion, fault, lost connection, SIGINT, SIGTERM) and never
resumes motion on its own. Exit codes as ``ur-surface run``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import threading
import time

HELP = "the plate robot of the paper's experiment: rotate the plate sinusoidally, log the normal"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments to ``p``."""
    parser.description = __doc__.split("\n\n", 1)[1]
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--config", metavar="FILE", action="append", default=None,
                        help="YAML config: its plate: section and robot: servoL settings; repeat "
                        "to layer files (later ones override)")
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument("--robot-ip", metavar="IP", help="the plate robot's controller (RTDE)")
    target.add_argument("--mock", action="store_true",
                        help="the simulated plate robot of the config's sim: section")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        help="override a config value, e.g. --set plate.amplitude=0.2")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="total motion time [s], ramps included (plate.duration)")
    parser.add_argument("--log-dir", metavar="DIR", help="log directory (log.directory)")
    parser.add_argument("--log-name", metavar="STEM", help="log file stem (default: time_plate)")
    parser.add_argument("--paced", action="store_true", help="mock only: run in real time")
    parser.add_argument("--quiet", action="store_true", help="no status line")


def _error(message: str, status: int = 2) -> int:
    print(f"ur-surface plate: {message}", file=sys.stderr)
    return status


def main(args: argparse.Namespace) -> int:
    """Run the subcommand with the parsed ``args``; return the exit status."""
    if args.paced and not args.mock:
        return _error("--paced applies to --mock only (a real robot is always paced)")
    cfg = _config(args)
    if isinstance(cfg, int):
        return cfg

    from ur_surface.drivers.base import DriverError
    from ur_surface.plate import PlateRunner, PlateStatus

    if cfg.plate.base_pose_follower is None:
        print("ur-surface plate: note: plate.base_pose_follower is not set; `ur-surface report "
              "--plate` will need --plate-base-pose to compare the normals", file=sys.stderr)
    where = "the mock" if args.mock else f"the plate robot at {args.robot_ip}"
    print(f"ur-surface plate: connecting to {where} ...", file=sys.stderr)
    try:
        driver = _connect(args, cfg)
    except DriverError as exc:
        return _error(f"connection failed: {exc}", 3)

    writer = _open_log(args, cfg, driver)
    runner = PlateRunner(driver, cfg.plate, log=writer, limits=cfg.limits)
    status_thread = None if args.quiet else _StatusLine(writer, cfg.plate.duration).start()
    status = PlateStatus.FAULT
    from ur_surface.loop import realtime_section

    rt = cfg.robot.realtime
    try:
        # GC frozen for the motion; SCHED_FIFO / affinity asked for when paced (never required)
        with driver, realtime_section(rt.priority, rt.cpu, bool(getattr(driver, "paced", True))):
            status = runner.run()
    except KeyboardInterrupt:  # before run() installed its handlers (closing stopped the arm)
        status = runner.status = PlateStatus.INTERRUPTED
        runner.message = runner.message or "interrupted"
    except Exception as exc:  # a bug: run() and closing the driver stopped the arm
        runner.message = runner.message or f"unexpected {type(exc).__name__}: {exc}"
        status = PlateStatus.FAULT
    finally:
        if status_thread is not None:
            status_thread.stop()
        log_path = writer.close({"status": status.value, "message": runner.message,
                                 "ticks": runner.tick})
    print(f"ur-surface plate: {status.value}: {runner.message}; the arm was stopped",
          file=sys.stderr)
    print(f"plate log: {log_path}")
    return _exit_status(status, runner)


def _config(args: argparse.Namespace):
    """The validated config, or the exit status (2) after one line saying what is wrong."""
    from ur_surface.config import ConfigError, load_config

    overrides = list(args.set)
    if args.duration is not None:
        overrides.append(f"plate.duration={args.duration!r}")
    if args.log_dir is not None:
        overrides.append(f"log.directory={args.log_dir}")
    from ur_surface.preflight.inputs import output_dir_problem, positive_seconds_problem

    problem = positive_seconds_problem(args.duration, "--duration")
    if problem:
        return _error(problem)
    try:
        cfg = load_config(args.config, overrides,
                          labels={"plate.duration": "--duration", "log.directory": "--log-dir"})
    except ConfigError as exc:
        return _error(str(exc))
    problem = output_dir_problem(cfg.log.directory, "--log-dir / log.directory")
    if problem:
        return _error(problem)
    return cfg


def _connect(args: argparse.Namespace, cfg):
    """The plate robot's driver: the simulated arm (``--mock``) or the real one over RTDE."""
    servo = cfg.robot.servo_settings()
    if args.mock:
        from ur_surface_sim.mock_driver import MockDriver
        from ur_surface_sim.world import World

        return MockDriver(World(cfg.sim), "plate", servo, paced=args.paced)
    from ur_surface.drivers.rtde import RTDEDriver

    return RTDEDriver(args.robot_ip, servo)


def _open_log(args: argparse.Namespace, cfg, driver):
    """The plate log's writer, started (``<log.directory>/<stem>``)."""
    from pathlib import Path

    from ur_surface.config import dump_yaml
    from ur_surface.log import LogWriter
    from ur_surface.plate import PLATE_LOG_COLUMNS

    stem = args.log_name or time.strftime("%Y%m%dT%H%M%SZ_plate", time.gmtime())
    return LogWriter(
        Path(cfg.log.directory) / stem,
        PLATE_LOG_COLUMNS,
        config_yaml=dump_yaml(cfg),
        meta={"role": "plate", "driver": type(driver).__name__,
              "robot": "mock" if args.mock else args.robot_ip,
              "plate": dataclasses.asdict(cfg.plate),
              "base_pose_follower": cfg.plate.base_pose_follower},
        ring_rows=cfg.log.ring_rows,
        flush_interval=cfg.log.flush_interval,
    ).start()


def _exit_status(status, runner) -> int:
    """0 finished, 3 connection lost, 130 / 143 interrupted (SIGINT / SIGTERM), 1 otherwise."""
    from ur_surface.plate import PlateStatus

    if status is PlateStatus.FINISHED:
        return 0
    if status is PlateStatus.CONNECTION_LOST:
        return 3
    if status is PlateStatus.INTERRUPTED:
        import signal

        return 143 if runner.signal_received == signal.SIGTERM else 130
    return 1


class _StatusLine:
    """A thread printing the motion time and angle from the newest log row (2 Hz)."""

    def __init__(self, writer, duration: float) -> None:
        self.writer = writer
        self.duration = duration
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="plate-status", daemon=True)
        self.tty = sys.stderr.isatty()

    def start(self) -> _StatusLine:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        if self.tty:
            sys.stderr.write("\n")

    def _run(self) -> None:
        while not self._stop.wait(0.5 if self.tty else 5.0):
            row = self.writer.latest()
            if row is None:
                continue
            t, angle = row[2], row[3]
            text = (f"plate: {t:6.1f} / {self.duration:.1f} s   angle "
                    f"{math.degrees(angle):+6.2f} deg")
            sys.stderr.write(f"\r{text}" if self.tty else f"{text}\n")
            sys.stderr.flush()
