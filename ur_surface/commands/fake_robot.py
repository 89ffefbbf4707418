"""``ur-surface fake-robot``: a protocol-level fake UR e-series controller on loopback.

Serves RTDE (30004), the dashboard (29999) and the script port (30003) for the follower on
``--host`` and the plate robot on ``--plate-host``, both arms in one sim world built from the
config's ``sim:`` section, so the real ur_rtde client (``--robot-ip 127.0.0.1``) runs against it.
"""

from __future__ import annotations

import argparse
import sys

HELP = "run a fake UR e-series controller (RTDE, dashboard, script port) on loopback"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments to ``p``."""
    parser.add_argument("--config", default=None, action="append",
                        help="YAML config (its sim: section builds the world); default: built-in "
                        "defaults; repeat to layer files (later ones override)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a config value (repeatable)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="loopback address of the follower's controller (default 127.0.0.1)")
    parser.add_argument("--plate-host", default="127.0.0.2",
                        help="loopback address of the plate robot's controller "
                        "(default 127.0.0.2; 'none' to serve the follower only)")
    parser.add_argument("--follower", default="follower", help="sim robot name behind --host")
    parser.add_argument("--plate", default="plate", help="sim robot name behind --plate-host")
    parser.add_argument("--fault", action="append", default=[], metavar="SPEC",
                        help="inject a fault: [ROBOT:]KIND@T[,duration=S][,magnitude=X]"
                        "[,axis=I][,signal=force]; e.g. protective_stop@3, "
                        "stream_stall@2,duration=0.5, spike@4,magnitude=200,axis=2 (repeatable)")
    parser.add_argument("--frequency", type=float, default=500.0,
                        help="controller cycle rate [Hz] (default 500, e-series)")
    parser.add_argument("--priority", type=int, default=90, metavar="N",
                        help="SCHED_FIFO priority of the controller loop when the OS grants it "
                        "(a controller runs real-time, above its clients; default 90, 0: off)")
    parser.add_argument("--duration", type=float, default=None,
                        help="stop after this many seconds (default: until SIGINT/SIGTERM)")
    parser.add_argument("--tool-mass", type=float, default=None, metavar="KG",
                        help="mass of the tool the fake arm really carries (default: the "
                        "installation's payload, 1.0 kg, i.e. compensated exactly)")
    parser.add_argument("--tool-cog", default=None, metavar="X,Y,Z",
                        help="its centre of gravity in the flange frame [m] (default 0,0,0.05)")
    parser.add_argument("--speed-slider", type=float, default=1.0, metavar="F",
                        help="the teach pendant's speed slider, 0..1 (default 1: 100 %%)")
    parser.add_argument("--ft-frozen", action="store_true",
                        help="the F/T sensor reading never changes (a sensor fault)")
    parser.add_argument("--wire-log", default=None, metavar="FILE",
                        help="append every setup message, dashboard line and script upload")
    from ur_surface.live import add_live_argument

    add_live_argument(parser)  # the follower's state as its controller reports it


def _error(text: str) -> int:
    print(f"ur-surface fake-robot: {text}", file=sys.stderr)
    return 2


def main(args: argparse.Namespace) -> int:
    """Run the subcommand with the parsed ``args``; return the exit status."""
    from ur_surface.config import ConfigError, load_config

    try:
        cfg = load_config(args.config, args.overrides)
    except ConfigError as exc:
        return _error(str(exc))
    try:
        addresses, faults, arm_options = _checked_options(args)
    except ValueError as exc:
        return _error(str(exc))
    from ur_surface.live import LiveError, open_live
    from ur_surface_sim.fake_controller.app import run_fake

    try:
        live = open_live(args.live, "fake-robot")
    except LiveError as exc:
        return _error(str(exc))
    try:
        wire_file = open(args.wire_log, "a") if args.wire_log else None  # noqa: SIM115
    except OSError as exc:
        if live is not None:
            live.close()
        return _error(f"--wire-log: cannot open {args.wire_log}: {exc.strerror}")
    try:
        run_fake(cfg.sim, addresses, faults, frequency=args.frequency,
                 duration=args.duration, wire_log=_wire_log(wire_file), priority=args.priority,
                 arm_options=arm_options, live=live)
    except OSError as exc:
        return _error(f"cannot serve: {exc} (is another fake controller running?)")
    except ValueError as exc:
        return _error(str(exc))
    finally:
        if wire_file is not None:
            wire_file.close()
        if live is not None:
            live.close()
    return 0


def _checked_options(args: argparse.Namespace) -> tuple[dict[str, str], list, dict]:
    """The robots' addresses, the faults to inject, the follower's fake-only settings.

    Raises ValueError with the first bad option's message (in the order of the options).
    """
    from ur_surface_sim.fake_controller.faults import parse_fault

    addresses = {args.follower: args.host}
    if args.plate_host and args.plate_host.lower() != "none":
        addresses[args.plate] = args.plate_host
    for name, addr in addresses.items():
        if not addr.startswith("127."):
            raise ValueError(f"{name}: --host/--plate-host must be a loopback address, got {addr}")
    faults = [parse_fault(f, default_robot=args.follower) for f in args.fault]
    if args.frequency <= 0:
        raise ValueError("--frequency must be > 0")
    arm_options = _arm_options(args)
    if not 0 <= args.priority <= 99:
        raise ValueError("--priority must be in 0..99")
    return addresses, faults, arm_options


def _wire_log(fh):
    """A function appending each line it is given to the open text file ``fh``; None for None."""
    if fh is None:
        return None

    def wire(text: str) -> None:
        fh.write(text + "\n")
        fh.flush()

    return wire


def _arm_options(args: argparse.Namespace) -> dict:
    """The follower arm's fake-only settings (tool, speed slider, sensor fault); ValueError."""
    import math

    options: dict = {"speed_slider": args.speed_slider, "ft_frozen": args.ft_frozen}
    if not 0.0 <= args.speed_slider <= 1.0:
        raise ValueError(f"--speed-slider must be in 0..1, got {args.speed_slider}")
    if args.tool_mass is not None:
        if not (math.isfinite(args.tool_mass) and 0.0 <= args.tool_mass <= 50.0):
            raise ValueError(f"--tool-mass must be in 0..50 kg, got {args.tool_mass}")
        options["tool_mass"] = args.tool_mass
    if args.tool_cog is not None:
        try:
            cog = [float(v) for v in args.tool_cog.split(",")]
        except ValueError:
            cog = []
        if len(cog) != 3 or not all(math.isfinite(v) and abs(v) < 1.0 for v in cog):
            raise ValueError(f"--tool-cog expects X,Y,Z in metres, got {args.tool_cog!r}")
        options["tool_cog"] = cog
    return options
