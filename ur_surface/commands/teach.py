"""``ur-surface teach``: the TCP pose as a config line; ``--record`` a path moved by hand."""

from __future__ import annotations

import argparse
import signal
import sys

HELP = "print the TCP pose for task.start_pose_base; --record a path moved by hand"

DESCRIPTION = """\
Print the robot's current TCP pose (at the config's robot.tcp_offset_flange) as a YAML line for
task.start_pose_base. With --record FILE, the arm goes into teach mode (freedrive): move it by
hand along the path and press Ctrl-C to stop; the poses are written as a CSV path (t, x, y, z,
rx, ry, rz in the start tool frame, what task.path.csv.frame: start_tool reads).
"""

EPILOG = """\
examples:
  ur-surface teach --config my_cell.yaml --robot-ip 192.168.1.100
  ur-surface teach --config my_cell.yaml --record paths/taught.csv

exit codes: 0 done, 2 bad configuration or command line, 3 connection failed or lost.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the subcommand's options on ``parser``."""
    parser.description = DESCRIPTION
    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--config", metavar="FILE", help="YAML config (default: built-in)")
    parser.add_argument("--robot-ip", metavar="IP", help="the robot (default: robot.ip)")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        help="override a config value (YAML value); repeatable")
    parser.add_argument("--record", metavar="FILE", help="record a CSV path until Ctrl-C")
    parser.add_argument("--rate", type=float, default=50.0, metavar="HZ",
                        help="rows per second of the recording (default 50)")


def _error(message: str, status: int = 2) -> int:
    print(f"ur-surface teach: {message}", file=sys.stderr)
    return status


def main(args: argparse.Namespace) -> int:
    """Run the subcommand with the parsed ``args``; return the exit status."""
    import math

    from ur_surface.config import ConfigError, load_config
    from ur_surface.drivers.base import DriverError
    from ur_surface.teach import TeachSession, yaml_line

    if not (math.isfinite(args.rate) and 1.0 <= args.rate <= 500.0):
        return _error(f"--rate must be in 1..500 Hz, got {args.rate}")
    overrides = list(args.set) + ([f"robot.ip={args.robot_ip}"] if args.robot_ip else [])
    try:
        config = load_config(args.config, overrides)
    except ConfigError as exc:
        return _error(str(exc))
    try:
        out = _record_file(args.record)
    except ValueError as exc:
        return _error(str(exc))
    tcp = config.robot.tcp_offset_flange
    ip = config.robot.ip
    print(f"ur-surface teach: connecting to the robot at {ip} ...", file=sys.stderr)
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # ends a recording like Ctrl-C
    try:
        with TeachSession(ip, float(config.robot.frequency), tcp) as teach:
            if out is None:
                print(yaml_line(teach.pose(), tcp))
                return 0
            rows = teach.record(out, args.rate, on_start=_recording_started(tcp, args.record))
            print(f"ur-surface teach: {rows} poses written to {args.record} (frame start_tool)",
                  file=sys.stderr)
            return 0
    except DriverError as exc:  # ConnectionLostError included
        return _error(str(exc), 3)
    finally:
        if out is not None:
            out.close()


def _record_file(record: str | None):
    """The file ``--record`` names, open for writing (None without it); ValueError: why not."""
    from pathlib import Path

    if not record:
        return None
    target = Path(record)
    if target.is_dir() or not target.parent.is_dir():
        raise ValueError(f"--record {record}: not a file in an existing directory")
    try:
        return target.open("w")
    except OSError as exc:
        raise ValueError(f"--record {record}: cannot write ({exc.strerror})") from None


def _recording_started(tcp, record: str):
    """The hook :meth:`TeachSession.record` calls with the first pose: what the user sees."""
    from ur_surface.teach import yaml_line

    def started(pose) -> None:
        print(yaml_line(pose, tcp))
        print("ur-surface teach: teach mode on: move the arm by hand along the path; "
              f"Ctrl-C stops the recording into {record}", file=sys.stderr, flush=True)
        sys.stdout.flush()

    return started
