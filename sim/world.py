"""The simulated world: UR arms with base poses, surfaces (static or carried), contact, faults.

Physics is written once here and in :mod:`ur_surface_sim.plant` / :mod:`ur_surface_sim.contact`;
the two doors into
it are :class:`ur_surface_sim.mock_driver.MockDriver` (in process) and the fake UR controller
(``ur_surface_sim.fake_controller``, RTDE on loopback). Both talk to the per-robot :class:`SimArm`
objects
(``world.arm(name)``) and advance time with :meth:`World.advance`.

One :meth:`World.advance` step of ``dt`` [s]:

1. every arm's motion generator and kinematics (:meth:`SimArm.step_motion`);
2. carried surfaces follow their carrier's flange;
3. contact of every arm's tool tip with every surface it does not carry: penetration depth and
   slip velocity in the surface frame -> force (:func:`ur_surface_sim.contact.contact_force`) -> the
   wrench on the tool at the TCP in the arm's base axes (UR's ``actual_TCP_force`` sign), the
   true outward normal at the contact point (base axes); a force above the plant's
   ``force_limit`` is a protective stop;
   plus an injected push of a hand on the tool (:meth:`SimArm.push`);
4. injected faults that are due (:mod:`ur_surface_sim.faults`);
5. the F/T sensor (noise, bias, zero offset) and the reported state records;
6. the per-step hooks, in the order they were added (e.g. one tick of the plate script's loop).

Not modelled: the reaction force on the carrying robot (its F/T reads only noise and bias),
collisions between arms, tool or plate and arm links, dynamics (stiff position control).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ur_surface_sim.contact import FtSensor, contact_force
from ur_surface_sim.faults import FaultSchedule, LinkFaults
from ur_surface_sim.kinematics import pose_to_se3
from ur_surface_sim.params import FaultParams, SimConfig, SurfaceParams
from ur_surface_sim.plant import SimArm
from ur_surface_sim.surfaces import Surface, make_surface

StepHook = Callable[["World"], None]


class SurfaceBody:
    """A surface shape placed in the world: static, or carried by a robot's flange."""

    def __init__(self, shape: Surface, pose: np.ndarray, carried_by: SimArm | None) -> None:
        self.shape = shape
        self.M_local = pose_to_se3(pose)  #: surface frame in the world, or the carrier's flange
        self.carrier = carried_by

    @property
    def carried_by(self) -> str | None:
        return None if self.carrier is None else self.carrier.name

    @property
    def M_world(self) -> pin.SE3:  # noqa: N802 (frame naming)
        """Surface frame in the world, now."""
        c = self.carrier
        if c is None:
            return self.M_local.copy()
        return c.M_base_world * c.flange_base * self.M_local


class _Pair:
    """Contact bookkeeping of one (arm, surface) pair; works in the arm's base frame."""

    __slots__ = ("K", "M_local", "M_sb", "arm", "body", "carrier", "prev", "query")

    def __init__(self, arm: SimArm, body: SurfaceBody) -> None:
        self.arm = arm
        self.body = body
        self.query = body.shape.query
        self.carrier = body.carrier
        self.M_local = body.M_local
        # surface in the arm's base: static -> fixed; carried -> K * flange(carrier) * M_local
        self.K = arm.M_base_world.actInv(
            body.carrier.M_base_world if body.carrier is not None else pin.SE3.Identity()
        )
        self.M_sb = self.K * body.M_local
        self.prev: tuple[float, float, float] | None = None


class World:
    """Arms and surfaces of a simulation, advanced in steps of world time.

    ``World(config)`` builds the arms of ``config.robots`` and the surface of
    ``config.surface``; :meth:`add_surface` adds more. Deterministic for a given seed and
    sequence of commands and steps.
    """

    def __init__(self, config: SimConfig | None = None) -> None:
        # every robot with its model and start joints (robot.model's when built from a full
        # config; the UR5e for a bare SimConfig)
        self.config = (config if config is not None else SimConfig()).with_models()
        cfg = self.config
        names = [r.name for r in cfg.robots]
        if len(set(names)) != len(names):
            raise ValueError(f"sim.robots: robot names must be unique, got {names}")
        self.t = 0.0  #: world time [s]
        self.steps = 0
        self.arms: dict[str, SimArm] = {}
        self.links: dict[str, LinkFaults] = {}
        seeds = np.random.SeedSequence(cfg.seed).spawn(len(cfg.robots))
        for r, ss in zip(cfg.robots, seeds, strict=True):
            arm = SimArm(r, cfg.plant, FtSensor(cfg.ft, np.random.default_rng(ss)))
            self.arms[r.name] = arm
            self.links[r.name] = LinkFaults()
        self.bodies: list[SurfaceBody] = []
        self._pairs: list[_Pair] = []
        #: per step: (arm, its link, its contact pairs), in the order of ``arms``
        self._steppers: list[tuple[SimArm, LinkFaults, tuple[_Pair, ...]]] = []
        self._contact_params = cfg.contact
        self._hooks: list[StepHook] = []
        self._in_step = False
        self.faults = FaultSchedule(cfg.faults, names)
        self.faults.prepare(self.links)
        self._next_fault_t = self.faults.next_time
        self.add_surface(cfg.surface)
        for name in names:
            self._publish(self.arms[name], 0.0)

    def _prepare_steppers(self) -> None:
        self._steppers = [
            (arm, self.links[name], tuple(p for p in self._pairs if p.arm is arm))
            for name, arm in self.arms.items()
        ]

    # --- building --------------------------------------------------------------------------
    def add_surface(self, params: SurfaceParams) -> SurfaceBody:
        """Add a surface (static in the world, or carried by ``params.carried_by``'s flange)."""
        if params.carried_by is not None and params.carried_by not in self.arms:
            raise ValueError(
                f"sim.surface.carried_by: no robot {params.carried_by!r} "
                f"(have {list(self.arms)})"
            )
        carrier = None if params.carried_by is None else self.arms[params.carried_by]
        body = SurfaceBody(make_surface(params), np.array(params.pose, dtype=float), carrier)
        self.bodies.append(body)
        for arm in self.arms.values():
            if arm.name != params.carried_by:
                self._pairs.append(_Pair(arm, body))
        self._prepare_steppers()
        return body

    def arm(self, name: str) -> SimArm:
        """The arm called ``name``; KeyError naming the known ones otherwise."""
        try:
            return self.arms[name]
        except KeyError:
            raise KeyError(f"no robot {name!r} in the world (have {list(self.arms)})") from None

    def link(self, name: str) -> LinkFaults:
        """Link-level fault state of robot ``name`` (connection, stall, delay, corruption)."""
        return self.links[name]

    def add_step_hook(self, hook: StepHook) -> StepHook:
        """Call ``hook(world)`` after every step (returns it, for :meth:`remove_step_hook`)."""
        self._hooks.append(hook)
        return hook

    def remove_step_hook(self, hook: StepHook) -> None:
        self._hooks.remove(hook)

    def inject(self, fault: FaultParams) -> None:
        """Schedule a fault at runtime (``fault.t`` in world time; past times fire next step)."""
        self.faults.add(fault)
        self.faults.prepare(self.links)
        self._next_fault_t = self.faults.next_time

    @property
    def time(self) -> float:
        """World time since start [s] (same as :attr:`t`)."""
        return self.t

    @property
    def in_step(self) -> bool:
        """True while :meth:`advance` runs (hooks run inside it)."""
        return self._in_step

    # --- stepping --------------------------------------------------------------------------
    def advance(self, dt: float) -> None:
        """Advance the world by one step of ``dt`` [s] (> 0). Not re-entrant (hooks may not)."""
        if self._in_step:
            raise RuntimeError("World.advance called from inside a step hook")
        if not dt > 0.0:
            raise ValueError(f"World.advance: dt must be > 0, got {dt}")
        self._in_step = True
        try:
            t = self.t = self.t + dt
            self.steps += 1
            steppers = self._steppers
            for arm, _, _ in steppers:
                arm.step_motion(dt)
            for arm, _, pairs in steppers:
                if pairs:
                    self._contacts(arm, pairs, dt)
                elif arm.in_contact:  # no surface to touch (it carries the only one): stays 0
                    arm.wrench_true_base.fill(0.0)
                    arm.true_normal_base.fill(math.nan)
                    arm.in_contact = False
                if arm.pushing:  # a hand on the tool (an injected push)
                    arm.apply_push(t, not pairs)
            if t >= self._next_fault_t - 1e-12:
                self.faults.step(t, self.arms, self.links)
                self._next_fault_t = self.faults.next_time
            for arm, link, _ in steppers:
                arm._write_state()
                s = arm.state
                arm.ft.read(arm.wrench_true_base, s.actual_TCP_force)  # raw -> s.ft_raw_wrench
                link.publish(t, dt, s, arm.reported)
            for hook in self._hooks:
                hook(self)
        finally:
            self._in_step = False

    def advance_to(self, t: float, dt: float) -> int:
        """Step by ``dt`` until the world time reaches ``t`` (within dt/2); returns the steps."""
        n = 0
        while self.t < t - 0.5 * dt:
            self.advance(dt)
            n += 1
        return n

    def _contacts(self, arm: SimArm, pairs: tuple[_Pair, ...], dt: float) -> None:
        """Contact of ``arm``'s tool tip with the surfaces of ``pairs``: writes the arm's true
        wrench (sum over the pairs), its true normal (of the last pair in reach, NaN if none)
        and ``in_contact``."""
        wrench = None
        normal = None
        for pair in pairs:
            found = self._contact(pair, dt)
            if found is None:
                continue
            normal, w = found
            if w is None:
                continue
            wrench = w if wrench is None else tuple(a + b for a, b in zip(wrench, w, strict=True))
        if wrench is None:
            arm.wrench_true_base.fill(0.0)
            arm.in_contact = False
        else:
            # 0.0 + w == w: the same values as accumulating into a zeroed array
            arm.wrench_true_base[:] = wrench
            arm.in_contact = True
        if normal is None:
            arm.true_normal_base.fill(math.nan)
        else:
            arm.true_normal_base[:] = normal

    def _contact(self, pair: _Pair, dt: float):
        """One (arm, surface) pair: None when the tip is beyond the surface's extent, else
        ``(true normal (3 floats, base axes), wrench (6 floats) or None without contact)``."""
        arm = pair.arm
        if pair.carrier is not None:
            pair.M_sb = pair.K * pair.carrier.flange_base * pair.M_local
        M_sb = pair.M_sb
        tip = arm.tip_pos_base
        x, y, z = M_sb.actInv(tip).tolist()
        depth, nx, ny, nz = pair.query(x, y, z)
        prev = pair.prev
        pair.prev = (x, y, z)
        if depth == -math.inf:
            return None
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = M_sb.rotation.tolist()
        normal = (
            r00 * nx + r01 * ny + r02 * nz,
            r10 * nx + r11 * ny + r12 * nz,
            r20 * nx + r21 * ny + r22 * nz,
        )
        if depth <= 0.0:
            return normal, None
        if prev is None:
            v = (0.0, 0.0, 0.0)
        else:  # slip velocity of the tip relative to the surface, surface axes (backward diff.)
            v = ((x - prev[0]) / dt, (y - prev[1]) / dt, (z - prev[2]) / dt)
        fx, fy, fz, fn = contact_force(depth, (nx, ny, nz), v, self._contact_params)
        if fn <= 0.0:
            return normal, None
        gx = r00 * fx + r01 * fy + r02 * fz
        gy = r10 * fx + r11 * fy + r12 * fz
        gz = r20 * fx + r21 * fy + r22 * fz
        # torque at the TCP of the force acting at the tool tip: (p_tip - p_tcp) x f
        tx, ty, tz = tip.tolist()
        px, py, pz, _, _, _ = arm.tcp_pose_base.tolist()
        rx, ry, rz = tx - px, ty - py, tz - pz
        if fn > arm.params.force_limit:
            arm.protective_stop(f"contact force {fn:.0f} N over {arm.params.force_limit} N")
        return normal, (
            gx, gy, gz, ry * gz - rz * gy, rz * gx - rx * gz, rx * gy - ry * gx
        )

    def _publish(self, arm: SimArm, dt: float) -> None:
        arm._write_state()
        s = arm.state
        arm.ft.read(arm.wrench_true_base, s.actual_TCP_force)  # raw -> s.ft_raw_wrench
        self.links[arm.name].publish(self.t, dt, s, arm.reported)

    # --- truth -----------------------------------------------------------------------------
    def true_normal(self, robot: str, out: np.ndarray) -> bool:
        """Write the true outward normal (3,) at ``robot``'s contact point, its base axes.

        The normal of the surface point closest to the tool tip (in contact or not); False when
        no surface is within reach of a query (tip beyond every surface's extent).
        """
        n = self.arms[robot].true_normal_base
        if not math.isfinite(n[0]):
            return False
        out[:] = n
        return True

    def surface_pose_world(self, index: int = 0) -> np.ndarray:
        """Pose (6,) [m, rad rotvec] of surface ``index``'s frame in the world."""
        M = self.bodies[index].M_world
        return np.concatenate([M.translation, pin.log3(M.rotation)])
