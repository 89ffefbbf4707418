"""Build and run the fake controllers of one process: the world, one FakeRobot per address.

``run_fake(cfg, addresses, faults)`` is the process entry (used by ``ur-surface fake-robot`` and
``python -m ur_surface_sim.fake_controller``): it builds one :class:`ur_surface_sim.world.World`
from the config's
``sim:`` section (plus the requested faults), puts a fake controller for each named robot on its
loopback address, binds the ports, prints one ``ready`` line and serves until SIGINT / SIGTERM
(or ``duration``).
"""

from __future__ import annotations

import dataclasses
import gc
import os
import signal
import sys
import time
from collections.abc import Callable

from ur_surface_sim.fake_controller.controller import FakeRobot
from ur_surface_sim.fake_controller.faults import LINK_FAULTS, LinkFaults
from ur_surface_sim.fake_controller.server import (
    DASHBOARD_PORT,
    RTDE_PORT,
    SCRIPT_PORT,
    FakeControllerServer,
    LoopStats,
)
from ur_surface_sim.fake_controller.world_backend import WorldRobot
from ur_surface_sim.params import FaultParams, SimConfig
from ur_surface_sim.world import World


def make_logger(stream=sys.stderr) -> Callable[[str], None]:
    t0 = time.monotonic()

    def log(text: str) -> None:
        stream.write(f"[fake-robot {time.monotonic() - t0:8.3f}] {text}\n")
        stream.flush()

    return log


def _gc_timer(log: Callable[[str], None], limit: float = 0.004):
    """A gc callback that logs every collection longer than ``limit`` [s] (a stalled cycle)."""
    started = [0.0]

    def callback(phase: str, info: dict) -> None:
        if phase == "start":
            started[0] = time.perf_counter()
        elif (took := time.perf_counter() - started[0]) > limit:
            log(f"gc generation {info['generation']} took {took * 1e3:.1f} ms")

    return callback


def set_realtime(priority: int) -> str:
    """Try SCHED_FIFO at ``priority`` for this process; says what was granted."""
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return "not requested"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError) as exc:
        return f"SCHED_FIFO {priority} refused ({exc}); normal priority"
    return f"SCHED_FIFO {priority}"


def build(
    sim: SimConfig,
    addresses: dict[str, str],
    faults: list[FaultParams] = (),  # type: ignore[assignment]
    *,
    frequency: float = 500.0,
    log: Callable[[str], None] | None = None,
    wire_log: Callable[[str], None] | None = None,
    arm_options: dict | None = None,
) -> FakeControllerServer:
    """World + fake robots + server (not bound yet). ``addresses``: robot name -> IP address.

    ``arm_options`` (the first robot's, i.e. the follower's): ``tool_mass`` [kg] and
    ``tool_cog`` (3,) [m] of the tool it really carries, ``speed_slider`` (0..1),
    ``ft_frozen`` (the F/T reading never changes).
    """
    log = log or make_logger()
    names = [r.name for r in sim.robots]
    for name in addresses:
        if name not in names:
            raise ValueError(f"no robot {name!r} in sim.robots (have {names})")
    all_faults = [*sim.faults, *faults]
    world_faults = tuple(f for f in all_faults if f.kind not in LINK_FAULTS)
    world = World(dataclasses.replace(sim, faults=world_faults))
    robots = []
    for k, (name, address) in enumerate(addresses.items()):
        backend = WorldRobot(world, name)
        robot = FakeRobot(address, backend, log=log)
        if k == 0 and arm_options:
            _apply_arm_options(backend, arm_options)
        link = world.link(name)
        robot.connection_lost = lambda link=link: link.connection_lost
        robots.append(robot)
    server = FakeControllerServer(world, robots, frequency=frequency, log=log, wire_log=wire_log)
    address_of = dict(addresses)
    server.on_cycle.append(LinkFaults(list(all_faults), address_of, server))
    return server


def _apply_arm_options(backend: WorldRobot, options: dict) -> None:
    payload = backend.payload
    mass = options.get("tool_mass", payload.real_mass)
    payload.set_real(mass, options.get("tool_cog", payload.real_cog_flange))
    slider = float(options.get("speed_slider", 1.0))
    backend.set_speed_slider(slider)
    backend.ft_frozen = bool(options.get("ft_frozen", False))


def run_fake(
    sim: SimConfig,
    addresses: dict[str, str],
    faults: list[FaultParams] = (),  # type: ignore[assignment]
    *,
    frequency: float = 500.0,
    duration: float | None = None,
    wire_log: Callable[[str], None] | None = None,
    priority: int = 0,
    arm_options: dict | None = None,
    live: object = None,
) -> LoopStats:
    """Serve the fake controllers until SIGINT / SIGTERM or ``duration`` [s]; returns figures.

    ``priority`` > 0: ask for SCHED_FIFO at that priority (a real controller runs real-time;
    on a loaded 2-core host a normal-priority fake falls behind its real-time clients), used
    only when the OS grants it. ``live``: a :class:`ur_surface.live.LiveView` fed with the
    first robot's state (:mod:`ur_surface_sim.fake_controller.live_rows`).
    """
    log = make_logger()
    server = build(sim, addresses, faults, frequency=frequency, log=log, wire_log=wire_log,
                   arm_options=arm_options)
    server.bind()
    if live is not None:
        from ur_surface_sim.fake_controller.live_rows import attach_live

        attach_live(server, live, next(iter(addresses)))
    log(f"real-time: {set_realtime(priority)}")

    def _stop(signum: int, _frame: object) -> None:
        server.stop()

    old = {s: signal.signal(s, _stop) for s in (signal.SIGINT, signal.SIGTERM)}
    _announce(addresses, frequency)
    _freeze_gc(log)
    try:
        stats = server.run(duration)
    finally:
        server.close()
        for s, handler in old.items():
            signal.signal(s, handler)
    log(
        f"served {stats.cycles} cycles, {stats.late_cycles} started late (> 1 period), "
        f"{stats.skipped_cycles} skipped, {stats.packages_sent} packages sent"
    )
    return stats


def _announce(addresses: dict[str, str], frequency: float) -> None:
    """Print the ready line: the robots, their addresses and ports, the frequency."""
    where = ", ".join(f"{name} at {addr}" for name, addr in addresses.items())
    print(
        f"fake-robot ready: {where} (RTDE {RTDE_PORT}, dashboard {DASHBOARD_PORT}, "
        f"script {SCRIPT_PORT}), {frequency:g} Hz",
        flush=True,
    )


def _freeze_gc(log: Callable[[str], None]) -> None:
    """Collect once and freeze what is alive; from now on a slow collection is logged."""
    gc.collect()
    gc.freeze()  # the world's long-lived objects are never scanned again
    gc.callbacks.append(_gc_timer(log))
