"""The ``ur-surface`` command line: a thin dispatcher over :mod:`ur_surface.commands`.

Exit codes (documented in the README):
  0  success
  1  the run ended on a fault (robot, safety limit, sensor) -- the arm was stopped
  2  bad configuration or command line -- nothing was connected
  3  connection to the robot failed or was lost
  130 interrupted (SIGINT), 143 terminated (SIGTERM) -- the arm was stopped
  141 standard output closed early (``ur-surface report LOG | head``): a quiet exit

141 is the status a shell gives a Unix tool that SIGPIPE ended (128 + 13); the command's own
way out (arm stopped, log complete) has run before it.
"""

from __future__ import annotations

import argparse
import importlib
import os
import select
import sys

#: exit status when standard output was closed early (what a shell reports for SIGPIPE)
EXIT_STDOUT_CLOSED = 141

#: subcommand name -> module under ur_surface.commands (imported only when used)
SUBCOMMANDS = {
    "run": "run",
    "sim": "sim",
    "plate": "plate",
    "report": "report",
    "fake-robot": "fake_robot",
    "check": "check",
    "teach": "teach",
    "identify": "identify",
    "replay": "replay",
    "tune": "tune",
    "export": "export",
    "config": "config_cmd",
}


def build_parser() -> argparse.ArgumentParser:
    """The ``ur-surface`` argument parser with every built subcommand."""
    parser = argparse.ArgumentParser(
        prog="ur-surface",
        description="Force-controlled surface following with online normal estimation and "
        "adaptive admittance on Universal Robots e-series arms.",
        epilog="Exit codes: 0 ok, 1 fault (arm stopped), 2 bad config/command line, "
        "3 connection failed or lost, 130 SIGINT, 143 SIGTERM.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module_name in SUBCOMMANDS.items():
        try:
            module = importlib.import_module(f"ur_surface.commands.{module_name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"ur_surface.commands.{module_name}":
                raise
            continue  # subcommand not built yet
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_main=module.main)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv``; return the process exit status.

    A closed standard output (the reader of a pipe went away) ends the command quietly with
    :data:`EXIT_STDOUT_CLOSED`, as Unix tools do; any other broken pipe (a socket) is raised.
    """
    try:
        status = _dispatch(argv)
        sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
    except BrokenPipeError:
        if not _stdout_closed():
            raise
        return EXIT_STDOUT_CLOSED
    return status


def _dispatch(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "_main"):
        parser.print_help()
        return 2
    return int(args._main(args))


def _stdout_closed() -> bool:
    """True when standard output is a pipe whose reader has gone; it then points to devnull.

    Linux reports a pipe without readers as POLLERR on its write end; redirecting the file
    descriptor keeps the interpreter's final flush of the unwritten buffer quiet.
    """
    try:
        fd = sys.stdout.fileno()
        if hasattr(select, "poll"):
            poller = select.poll()
            poller.register(fd, select.POLLOUT)
            if not any(events & select.POLLERR for _, events in poller.poll(0)):
                return False
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, fd)
        os.close(devnull)
    except (AttributeError, OSError, ValueError):
        return False
    return True


if __name__ == "__main__":
    sys.exit(main())
