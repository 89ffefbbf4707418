"""The one interface every surface-normal estimator implements (pure maths, no I/O, no clock).

An estimator holds a unit normal estimate ``n_hat`` (3,) in the base frame and improves it from
the contact-point velocity (eq. 2) using the contact condition ``n^T p_c_dot = 0`` (eq. 1).
Both ``n`` and ``-n`` satisfy eq. 1; the estimate keeps the hemisphere of its initial guess (see
"Hemisphere" below). The surface convention (``docs/design.md``) initialises it with the outward
normal, ``-z_tool`` at the start pose.

One update, shared by all estimators (:meth:`Estimator.update`):

1. validate the sample cheaply: ``velocity_base`` an ndarray of shape (3,) (other array-likes
   take a slower converting path), ``|v| <= MAX_SPEED`` (catches NaN and inf in one compare),
   ``0 < dt <= MAX_DT``; a bad sample is refused: :attr:`status` says why, nothing changes
   (filter state and estimate stay exactly as they were, never NaN);
2. the subclass advances its filter state (if any) and returns a tangent step ``t`` at ``n_hat``
   (its discretization is documented in its own docstring);
3. the step is clamped to ``|t| <= MAX_STEP`` [rad] and applied with the sphere's exponential map,
   ``n_hat <- Exp_{n_hat}(t)``, then renormalised (unit to 1e-15).

Hemisphere: eq. 1 determines the normal only up to sign: it is a line, and the estimator
dynamics are odd (the update of ``-n`` is exactly minus the update of ``n``; the filter states
``L``, ``Omega`` do not depend on the sign), so ``n`` and ``-n`` are two representatives of the
same estimator state. The estimate returned is always the representative in the closed
hemisphere around the initial guess ``n0`` (``n_hat . n0 >= 0``): after each step, if
``n_hat . n0 < 0`` the sign of ``n_hat`` is flipped. Within that hemisphere the estimate moves
continuously (great-circle steps of at most ``MAX_STEP``); a flip can only happen on the equator,
90 deg from the guess. So the estimate converges to the normal on the guess's side, never to its
antipode, even from far-off guesses (a free gradient flow started 80 deg off can end at ``-n``:
the flip returns ``+n``, the same line). The outward side is known physically (from the contact
force, or ``-z_tool`` at the start pose), which is where ``n0`` comes from. To follow a surface
whose normal turns by more than 90 deg from the guess, re-centre with :meth:`Estimator.reset`
(``reset(est.normal.copy())`` keeps the estimate and makes it the new centre).

Real-time use: 500 updates a second in a Python loop. The per-update work runs on Python floats
(faster than numpy on (3,) vectors), writes into one preallocated array and returns a read-only
view of it (copy it to keep a value); nothing is allocated per update except Python floats (not
tracked by the garbage collector).
"""

from __future__ import annotations

import enum
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import ClassVar

import numpy as np

__all__ = ["Estimator", "UpdateStatus"]


class UpdateStatus(enum.IntEnum):
    """Outcome of the last :meth:`Estimator.update` (or of construction / :meth:`reset`)."""

    OK = 0  #: the sample was used
    INITIAL = 1  #: no update since construction or reset
    BAD_SHAPE = 2  #: refused: velocity is not a numeric array of shape (3,)
    NON_FINITE = 3  #: refused: velocity contains NaN or inf
    OUT_OF_RANGE = 4  #: refused: ``|velocity| > Estimator.MAX_SPEED`` (a sensor fault, not motion)
    BAD_DT = 5  #: refused: dt not a finite number in (0, Estimator.MAX_DT]
    BAD_FORCE_SHAPE = 6  #: refused: a force-using estimator got no (3,) numeric force
    NON_FINITE_FORCE = 7  #: refused: force contains NaN or inf
    FORCE_OUT_OF_RANGE = 8  #: refused: ``|force| > Estimator.MAX_FORCE`` (a sensor fault)

    @property
    def refused(self) -> bool:
        """True when the last sample was refused (the estimate did not change)."""
        return self >= UpdateStatus.BAD_SHAPE


_OK = UpdateStatus.OK  # a module global: ``UpdateStatus.OK`` costs ~80 ns per look-up


class Estimator(ABC):
    """Base class: validation, hemisphere-keeping exponential step, state, registry metadata.

    Subclasses set :attr:`name` and :attr:`DEFAULTS` (the paper's Table I values; the keys are
    the parameter names accepted as keyword arguments) and implement :meth:`_advance`,
    :meth:`_reset_state`, :meth:`_excitation` and, if they have memory, :meth:`memory_bound`.

    Parameters
    ----------
    initial_normal : array-like, shape (3,)
        Initial guess of the outward unit normal, base frame (normalised here). Its hemisphere
        is kept (module docstring).
    **params : float
        Estimator gains, names as in the paper (see each subclass). Unknown names and values
        that are not finite positive numbers raise ``ValueError``.
    """

    name: ClassVar[str] = ""  #: registry name, e.g. "rgd"
    DEFAULTS: ClassVar[Mapping[str, float]] = {}  #: parameter name -> default value (Table I)
    MAX_STEP: ClassVar[float] = 0.25  #: [rad] largest change of the estimate in one update
    MAX_SPEED: ClassVar[float] = 100.0  #: [m/s] larger contact velocities are refused
    MAX_DT: ClassVar[float] = 1.0  #: [s] larger time steps are refused (a stalled loop)
    MAX_FORCE: ClassVar[float] = 1000.0  #: [N] larger contact forces are refused (sensor fault)
    #: True when the estimator uses ``force_base``; the others ignore it (not even checked)
    uses_force: ClassVar[bool] = False
    #: True when updates at standstill (no sliding, e.g. while the contact force settles) are
    #: meaningful; velocity-only estimators learn nothing there and must not run
    runs_at_standstill: ClassVar[bool] = False

    def __init__(self, initial_normal: np.ndarray, **params: float) -> None:
        self.params: dict[str, float] = self._check_params(params)
        self._n = np.empty(3)
        self._view = self._n.view()
        self._view.flags.writeable = False
        #: the same array as a memoryview: three element stores through it cost about half of
        #: numpy's ``a[i] = x`` (the update writes the estimate every tick)
        self._n_stores = memoryview(self._n)
        self._nx = self._ny = self._nz = 0.0
        #: the estimate ``n_hat`` as three floats (x, y, z), base frame: the same values as
        #: :attr:`normal`, for per-tick readers that work on floats (read-only by convention)
        self.normal_xyz = (0.0, 0.0, 0.0)
        #: :class:`UpdateStatus` of the last update (``INITIAL`` after construction/reset);
        #: read-only, a plain attribute (the tick reads it twice: a property costs ~0.6 k
        #: instructions a read)
        self.status = UpdateStatus.INITIAL
        self.reset(initial_normal)

    # --- parameters -------------------------------------------------------------------------
    @classmethod
    def _check_params(cls, params: Mapping[str, float]) -> dict[str, float]:
        unknown = sorted(set(params) - set(cls.DEFAULTS))
        if unknown:
            raise ValueError(
                f"estimator {cls.name!r}: unknown parameter(s) {', '.join(unknown)} "
                f"(expected: {', '.join(cls.DEFAULTS)})"
            )
        out = dict(cls.DEFAULTS)
        for key, value in params.items():
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise ValueError(
                    f"estimator {cls.name!r}: parameter {key} must be a number, got {value!r}"
                )
            value = float(value)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(
                    f"estimator {cls.name!r}: parameter {key} must be finite and > 0, "
                    f"got {value!r}"
                )
            out[key] = value
        return out

    # --- the per-tick call ------------------------------------------------------------------
    def update(
        self, velocity_base: np.ndarray, dt: float, force_base: np.ndarray | None = None
    ) -> np.ndarray:
        """Use one contact-point velocity sample; return the new unit normal estimate.

        Parameters
        ----------
        velocity_base : ndarray, shape (3,)
            Contact-point velocity (eq. 2) in the base frame [m/s].
        dt : float
            Time since the previous sample [s].
        force_base : ndarray, shape (3,), optional
            Contact force the environment exerts on the tool, base axes [N] (``robot.force_sign``
            applied). Ignored by estimators with ``uses_force = False`` (the paper's three and
            ``rgd-n``); checked like the velocity by the others (NaN, inf, ``|f| > MAX_FORCE``
            or a missing force are refused: estimate and memory unchanged).

        Returns
        -------
        ndarray, shape (3,)
            Read-only view of the estimate (unchanged when the sample was refused; see
            :attr:`status`). It changes in place on the next update: copy it to keep it.
        """
        if type(velocity_base) is not np.ndarray or velocity_base.shape != (3,):
            return self._update_slow(velocity_base, dt, force_base)
        vx, vy, vz = velocity_base.tolist()
        if type(vx) is not float:  # integer or complex arrays
            return self._update_slow(velocity_base, dt, force_base)
        s2 = vx * vx + vy * vy + vz * vz
        if not s2 <= self._max_speed_sq:  # also False for NaN and inf
            return self._refuse(UpdateStatus.NON_FINITE if math.isnan(s2) or math.isinf(s2)
                                else UpdateStatus.OUT_OF_RANGE)
        try:
            if not 0.0 < dt <= self.MAX_DT:  # False for NaN
                return self._refuse(UpdateStatus.BAD_DT)
        except TypeError:
            return self._refuse(UpdateStatus.BAD_DT)
        dt = float(dt)
        if self.uses_force:
            status = self._check_force(force_base)
            if status:
                return self._refuse(status)
            fx, fy, fz = self._force
            tx, ty, tz = self._advance_force(vx, vy, vz, s2, fx, fy, fz, dt)
        else:
            tx, ty, tz = self._advance(vx, vy, vz, s2, dt)
        self._apply_step(tx, ty, tz)
        self.status = _OK
        return self._view

    def _refuse(self, status: UpdateStatus) -> np.ndarray:
        """A refused sample: ``status`` recorded, the estimate (its read-only view) unchanged."""
        self.status = status
        return self._view

    def _check_force(self, force_base: object) -> UpdateStatus | None:
        """Validate ``force_base``; on success leave its floats in ``self._force``."""
        if type(force_base) is not np.ndarray or force_base.shape != (3,):
            if force_base is None or np.iscomplexobj(force_base):
                return UpdateStatus.BAD_FORCE_SHAPE
            try:
                force_base = np.asarray(force_base, dtype=float)
            except (TypeError, ValueError):
                return UpdateStatus.BAD_FORCE_SHAPE
            if force_base.shape != (3,):
                return UpdateStatus.BAD_FORCE_SHAPE
        f = force_base.tolist()
        fx, fy, fz = f
        if type(fx) is not float:
            if np.iscomplexobj(force_base):
                return UpdateStatus.BAD_FORCE_SHAPE
            fx, fy, fz = float(fx), float(fy), float(fz)
        f2 = fx * fx + fy * fy + fz * fz
        if not f2 <= self._max_force_sq:  # also False for NaN and inf
            if math.isnan(f2) or math.isinf(f2):
                return UpdateStatus.NON_FINITE_FORCE
            return UpdateStatus.FORCE_OUT_OF_RANGE
        self._force = (fx, fy, fz)
        return None

    def _update_slow(self, velocity_base: object, dt: float, force_base=None) -> np.ndarray:
        if np.iscomplexobj(velocity_base):
            self.status = UpdateStatus.BAD_SHAPE
            return self._view
        try:
            v = np.asarray(velocity_base, dtype=float)
        except (TypeError, ValueError):
            self.status = UpdateStatus.BAD_SHAPE
            return self._view
        if v.shape != (3,):
            self.status = UpdateStatus.BAD_SHAPE
            return self._view
        return self.update(v, dt, force_base)

    def _apply_step(self, tx: float, ty: float, tz: float) -> None:
        """``n <- Exp_n(t)`` with ``|t|`` clamped to MAX_STEP, then renormalise."""
        nx, ny, nz = self._nx, self._ny, self._nz
        th2 = tx * tx + ty * ty + tz * tz
        if th2 == 0.0:
            return
        th = math.sqrt(th2)
        if th > self.MAX_STEP:
            scale = self.MAX_STEP / th
            tx, ty, tz, th = tx * scale, ty * scale, tz * scale, self.MAX_STEP
            th2 = th * th
        if th < 1e-4:  # series of cos and sin(x)/x, error < 1e-17
            c = 1.0 - 0.5 * th2
            k = 1.0 - th2 / 6.0
        else:
            c = math.cos(th)
            k = math.sin(th) / th
        nx, ny, nz = c * nx + k * tx, c * ny + k * ty, c * nz + k * tz
        hx, hy, hz = self._hx, self._hy, self._hz
        d = nx * hx + ny * hy + nz * hz
        if d < 0.0:  # the representative on the initial guess's side (same line)
            nx, ny, nz = -nx, -ny, -nz
        inv = 1.0 / math.sqrt(nx * nx + ny * ny + nz * nz)
        nx, ny, nz = nx * inv, ny * inv, nz * inv
        self._nx, self._ny, self._nz = nx, ny, nz
        self.normal_xyz = (nx, ny, nz)
        n = self._n_stores
        n[0] = nx
        n[1] = ny
        n[2] = nz

    # --- state ------------------------------------------------------------------------------
    @property
    def hemisphere(self) -> np.ndarray:
        """Centre of the kept hemisphere (3,): the last given initial normal (a fresh copy)."""
        return np.array([self._hx, self._hy, self._hz])

    @property
    def normal(self) -> np.ndarray:
        """Current unit normal estimate (3,), base frame; a read-only view (copy to keep)."""
        return self._view

    @property
    def excitation(self) -> float:
        """How much the recent motion can tell about the normal (>= 0; 0 = nothing).

        Its meaning and unit are estimator-specific (see the subclass docstring). Cheap to read
        (a few float operations, computed when read).
        """
        return self._excitation()

    def reset(self, initial_normal: np.ndarray | None = None) -> None:
        """Forget the filter memory and restart from ``initial_normal`` (or the current estimate).

        A given ``initial_normal`` also becomes the centre of the kept hemisphere.

        Raises ``ValueError`` when ``initial_normal`` is not a finite non-zero (3,) vector.
        """
        if initial_normal is not None:
            try:
                n0 = np.asarray(initial_normal, dtype=float)
            except (TypeError, ValueError):
                n0 = np.empty(0)
            if n0.shape != (3,) or not np.all(np.isfinite(n0)):
                raise ValueError(
                    f"initial_normal must be a finite (3,) vector, got {initial_normal!r}"
                )
            norm = float(np.linalg.norm(n0))
            if norm < 1e-9:
                raise ValueError(f"initial_normal must be non-zero, got {initial_normal!r}")
            self._nx, self._ny, self._nz = (float(c) / norm for c in n0)
            self.normal_xyz = (self._nx, self._ny, self._nz)
            self._n[:] = self.normal_xyz
            self._hx, self._hy, self._hz = self._nx, self._ny, self._nz
        self._max_speed_sq = self.MAX_SPEED * self.MAX_SPEED
        self._max_force_sq = self.MAX_FORCE * self.MAX_FORCE
        self._force = (0.0, 0.0, 0.0)
        self._reset_state()
        self.status = UpdateStatus.INITIAL

    def memory_bound(self, dt: float) -> float:
        """Upper bound [rad] on how far the estimate can still move on filter memory alone.

        That is, if every further sample has zero velocity and comes ``dt`` [s] apart. Zero for
        memoryless estimators.
        """
        return 0.0

    @property
    def filter_matrix(self) -> np.ndarray | None:
        """The filter memory as a (3, 3) array (fresh; not for the hot path), None if none."""
        return None

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v:g}" for k, v in self.params.items())
        n = ", ".join(f"{c:+.4f}" for c in self._n)
        return f"{type(self).__name__}({args}; normal=[{n}], status={self.status.name})"

    # --- subclass hooks ---------------------------------------------------------------------
    @abstractmethod
    def _advance(
        self, vx: float, vy: float, vz: float, speed_sq: float, dt: float
    ) -> tuple[float, float, float]:
        """Advance the filter state with a valid sample; return the tangent step at ``n``.

        ``speed_sq = vx^2 + vy^2 + vz^2``; the current estimate is ``self._nx, _ny, _nz``.
        """

    def _advance_force(
        self, vx: float, vy: float, vz: float, speed_sq: float,
        fx: float, fy: float, fz: float, dt: float,
    ) -> tuple[float, float, float]:
        """As :meth:`_advance`, with the validated contact force [N] (``uses_force`` only)."""
        raise NotImplementedError

    @abstractmethod
    def _reset_state(self) -> None:
        """Zero the filter memory (the paper's initial conditions)."""

    @abstractmethod
    def _excitation(self) -> float:
        """The excitation measure (see :attr:`excitation`)."""


def symmetric_invariants(
    a00: float, a01: float, a02: float, a11: float, a12: float, a22: float
) -> tuple[float, float]:
    """Frobenius norm and sqrt of the second invariant of a symmetric 3x3 matrix.

    For a positive semidefinite matrix with eigenvalues l1 >= l2 >= l3 >= 0 the second
    invariant is ``l1 l2 + l1 l3 + l2 l3``; its square root is zero when the matrix has rank
    <= 1 (motion along a line only: the normal is not identifiable) and ``sqrt(l1 l2)`` when the
    motion spans a plane (l3 = 0 in the direction of the normal).
    """
    fro = math.sqrt(
        a00 * a00 + a11 * a11 + a22 * a22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)
    )
    i2 = a00 * a11 + a00 * a22 + a11 * a22 - a01 * a01 - a02 * a02 - a12 * a12
    return fro, math.sqrt(i2) if i2 > 0.0 else 0.0
