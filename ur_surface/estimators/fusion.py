"""Force-velocity fusion (``fusion``): the contact force direction and the velocity, fused.

The surface normal from the friction-compensated contact force direction, checked against the
velocity constraint (eq. 1). Not in the paper; added because velocity alone cannot tell a
moving or curved surface's normal (see below).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import ClassVar

from ur_surface.estimators.base import Estimator
from ur_surface.estimators.fusion_errors import ForceErrorLearning, G

__all__ = ["Fusion"]

#: parameters that may be zero (friction-free contact, friction learning off)
_MAY_BE_ZERO = ("friction", "friction_rate", "tool_mass", "rate_gain", "curvature_gain",
                "bias_rate", "payload_rate", "fixed_part")
#: on a part that does not move (``fixed_part``): the defaults of these keys, when not given
_FIXED_PART = {"bias_speed": 0.01, "payload_rate": 100.0}
_COMPLIANCE_RATE = 0.1  #: [1/s] learning rate of the contact compliance (``fixed_part``)
_D_MAX_SQ = 0.5 ** 2  #: [rad^2] beyond this disagreement the tool is not sliding (see d)
#: a normal force below _DIP_HI times its low-passed value weighs less, nothing below _DIP_LO
_DIP_LO, _DIP_HI = 0.25, 0.6
_DIP_INV = 1.0 / (_DIP_HI - _DIP_LO)


class Fusion(ForceErrorLearning, Estimator):
    r"""Fuse the contact force direction with the velocity constraint, on S^2.

    Measurements, per sample, with ``n`` the estimate, ``f`` the force the environment exerts
    on the tool (base axes [N]) and ``v`` the contact-point velocity (eq. 2, [m/s]):

    - normal force ``f_n = f . n``; contact confidence
      ``c = smoothstep((f_n - force_min) / force_band)`` (0 below ``force_min``: the estimate is
      *held*, nothing moves; 1 from ``force_min + force_band`` on), times
      ``smoothstep((f_n / f_lp - 0.25) / 0.35)`` (``f_lp``: ``f_n`` low-passed over
      ``disagreement_time``): a dip of the normal force (a ringing force loop, a bounce) to
      below 0.6 of its recent value weighs less and below 0.25 not at all, since any force
      error ``b`` turns the force direction by ``b / f_n`` (the payload error's positive
      feedback ``dm g / f_n`` runs away in a dip); the prediction (below) goes on;
    - slip in the *estimated* tangent plane, ``v_t = P_n v = v - (n . v) n``, and its
      regularised direction ``u = v_t / sqrt(|v_t|^2 + slip_speed^2)`` (fades to 0 at
      standstill). The raw ``v`` is not used as the slip: on a moving surface it also carries
      the surface's own motion along the normal;
    - friction-compensated force ``f_c = f + mu f_n u`` (Coulomb friction on the tool is
      ``-mu f_n s`` along the slip ``s``; across the slip isotropic friction has no component,
      so that part of ``f_c`` is exact; along it the residual is ``(mu - mu_true) f_n``, an angle
      of about ``atan(mu - mu_true)``); with ``tool_mass`` > 0 also ``+ m a`` (the tool's
      inertial force, which gravity compensation does not remove: ``a`` the contact point's
      acceleration, a finite difference of ``v`` low-passed at 20 ms; the centripetal
      ``m V^2 / r`` of a circle lies across the slip, where the velocity cannot reveal it), and
      its tangent part as an angle error vector
      ``e_f = P_n f_c / f_n`` [rad] (``n + e_f`` points along ``f_c`` to first order);
    - velocity constraint ``n^T v = 0`` (eq. 1) as the error vector that makes the estimate
      orthogonal to ``v`` (speed-normalised as ``rgd-n``):
      ``e_v = -(n . v) v_t / (|v_t|^2 + slip_speed^2)``.

    Confidence weights (inverse variances of the two angle measurements):

    - force: ``w_f = 1 / ((force_noise / f_n)^2 + distrust max(D, 0))``, the F/T noise against
      the normal force, inflated by the disagreement excess ``D`` below;
    - velocity: ``w_v = |v_t|^2 / surface_speed^2``: the surface's own speed along its normal
      (``surface_speed``: a moving part, velocity noise) against the slip speed. Zero at
      standstill; it dominates only when the tool slides much faster than the surface moves;
      and it is 0 while ``|d| > 0.5`` rad (below): then the tool moves along the force's
      normal rather than sliding (pressing in while the force settles, bouncing), ``n^T v = 0``
      does not hold, and a velocity step would turn the estimate towards the tangent plane (a
      runaway: the further it turns, the larger ``|v_t|``);
    - disagreement: along the slip both measure the same angle; their difference
      ``d = (e_f . v_t + n . v) / sqrt(|v_t|^2 + slip_speed^2)`` [rad] (= the speed along the
      compensated force over the slip speed) should, while sliding, have a variance of
      about ``(force_noise / f_n)^2 + surface_speed^2 / (|v_t|^2 + slip_speed^2)``; the excess
      ``d^2 - that``, low-pass filtered with ``disagreement_time`` over the sliding samples, is
      ``D`` (>= 0 when used).
      A force direction spoiled by a sensor bias, a payload error or a wrong friction
      coefficient shows up as a persistent excess while the tool slides fast, and the
      estimate then leans on the velocity.

    The update, one explicit Euler step in the tangent space mapped by the exponential map (as
    the other estimators; :class:`Estimator` clamps and renormalises):

    ``n <- Exp_n(dt (c i + rho))``, with the innovation
    ``i = gamma (w_f e_f + w_v e_v) / (w_f + w_v)`` [rad/s] and the predicted turn rate ``rho``.

    Propagation (the normal turns while the tool slides on a curved part, or the part rotates):
    on a static surface the normal changes along the slid path as ``dn = W dx`` (``W``, the
    surface's shape operator (Weingarten map), symmetric, acting in the tangent plane [1/m]:
    ``I / R`` on a sphere of radius ``R``, ``a a^T / R`` on a cylinder with ``a`` across its
    axis). The prediction is ``rho = r + P_n W v_t`` with two learned states:

    - ``W`` (a symmetric 3x3 in base axes), by normalised LMS on the innovation's correlation
      with the slip: ``W <- (1 - dt / curvature_memory) W + dt curvature_gain c sym(i v_t^T) /
      (|v_t|^2 + curvature_speed^2)``: an innovation that keeps pointing along (or across)
      the slip means the normal turns with the slip; in steady state ``i -> 0`` and the
      estimate no longer lags (without it, it lags by ``|v| / (R gamma)`` rad: 3 deg at
      0.16 m/s on R 0.3 m). Rate: the curvature is learned with a time constant of about
      ``gamma / curvature_gain`` [s] while sliding faster than ``curvature_speed``;
    - ``r`` (a tangent vector, [rad/s]), the normal's own turn rate (a rotating part), by
      integrating the innovation, ``r <- (1 - dt / rate_memory) r + dt rate_gain c i``
      (a second-order tracking loop, ``s^2 + gamma s + rate_gain``: critically damped at
      ``rate_gain = gamma^2 / 4``; it overshoots a step by about 15 %), then projected on the
      new tangent plane.

    Both are off at 0 (``curvature_gain``, ``rate_gain``); both are held with the estimate
    below ``force_min``. Failure modes: a force error that changes with the slip direction
    (a ringing force loop, an uncompensated inertial force along the circle) is partly learned
    as a curvature on a flat part (bounded by the forgetting ``curvature_memory``); a moving
    flat part is also partly learned as a curvature, which predicts its turn as long as the
    motion and the path keep their phase. The rate state trades a smaller lag for more noise
    (the loop's bandwidth grows).

    Force bias (``bias_rate`` > 0): the along-slip disagreement measures the force error
    itself, not the estimate's: with ``n`` the true normal, ``f_c = f_n n + b`` and
    ``n . v = v_s`` (the surface's own normal speed), ``d = b . u_s / f_n + v_s / |v_t|`` to
    first order for any estimate (``u_s`` the slip direction). So ``f_n d`` is a measurement
    of ``b . u_s``, and as the slip turns it sweeps every tangent direction. ``b`` (base axes
    [N]) is learned by LMS, ``b <- b + dt bias_rate c q f_n clip(d, 0.15) u_s`` with
    ``q = |v_t|^2 / (|v_t|^2 + bias_speed^2)`` (the default 0.2 m/s: a part that moves along
    its normal at ``surface_speed`` makes the check ``surface_speed / |v_t|`` noisy, 0.05 rad
    at 0.2 m/s), only above 0.6 times the low-passed normal force (not while bouncing), and
    subtracted from the force (``f_c = f + mu f_n u - b``).
    Rate: about ``bias_rate q / 2`` [1/s] per tangent axis (a time constant of about 25 s at
    157 mm/s with the defaults). Observability: on the paper's moving plate at 16 mm/s
    ``v_s / |v_t|`` is 0.39 rad rms and correlated over the plate's period (12.6 s), against
    the bias's 0.01-0.05 rad: not observable in a minute, and ``q`` = 0.006 keeps the
    learning off; at 157 mm/s ``v_s / |v_t|`` is 0.04 rad and the bias is learned. It learns
    what is constant in base axes (a drift since zeroing, the payload leak at the current
    tilt); an error that turns with the slip (the friction coefficient's error, an inertial
    force across the slip) is not seen. On a part that does not move ``v_s`` is only the
    tool's own normal motion (about 1 mm/s in a ringing force loop), and ``bias_speed`` 0.01
    m/s learns the bias at the paper's speed too; on a moving part that learns the part's
    motion as a bias (``v_s / |v_t|`` enters ``b``): the velocity cannot tell whether the part
    moves, the user does. Failure mode: while a large bias is being learned the
    disagreement falls before the bias is removed, so the force is trusted early: a 1.5 N
    bias at 157 mm/s costs up to about 3.5 deg over the first 30 s (1.3 deg with
    ``bias_rate`` 0), 0.4 deg once learned (80 s).

    Payload error (``payload_rate`` > 0): a payload mass error ``dm`` leaks
    ``dm (g - R R0^T g)`` into the reading (``R``, ``R0`` the sensor's orientation now and at
    the zero, ``g = (0, 0, -9.81)`` m/s^2 in base axes), a bias that grows with the tilt. The
    tool follows the estimate, so ``R R0^T`` is taken as the shortest rotation ``Q`` from the
    initial normal ``n0`` (the tool axis where the sensor was zeroed) to ``n``:
    ``L = g - Q g`` [N/kg], and ``dm`` is learned beside ``b`` from the same step,
    ``dm <- dm + payload_rate (db . L) / |g|^2``, the force bias being ``b + dm L``.
    Observable only where ``b`` is, and on a moving part the part's motion correlates with
    the tilt and is learned with the wrong sign: a part that does not move only (with
    ``bias_speed`` 0.01). Assumes the base's z-axis is vertical and the tool turned only as
    the estimate did since the zero.

    A part that does not move (``fixed_part`` = 1, from the config's ``true``): the user's
    word that the part is clamped, the one thing the measurements cannot tell. It sets the
    defaults ``bias_speed`` 0.01 m/s and ``payload_rate`` 100 (explicit values win) and learns
    the contact's compliance ``kappa`` [m/N]: the tool sinks into a compliant contact as the
    normal force rises, ``n . v = -kappa df_n/dt``, which on a circle with a ringing force
    loop is periodic with the slip direction and would otherwise be learned as a force bias
    (0.15 N on the 0.5 Hz sphere, its error growing over the run). ``df_n/dt`` is the normal
    force's dirty derivative (low-passed at 0.1 s), ``h = -df_n/dt / sqrt(|v_t|^2 +
    slip_speed^2)`` the regressor, ``d <- d - kappa h`` before the bias step and
    ``kappa <- kappa + dt 0.1 c d h / <h^2>`` (normalised LMS, ``<h^2>`` low-passed over
    ``disagreement_time``, ``kappa`` in [0, 0.01] m/N), only while sliding faster than
    0.05 m/s (slower, ``h`` and ``d`` are large and noisy). Rate: about 0.1 1/s where the force
    rings (faster, its noise makes it learn less of it); the regressor is the previous
    sample's (the current sample's F/T noise is in ``d`` too, through the friction term, and
    would pull ``kappa`` down). On a synthetic 0.5 Hz circle it learns 0.77 of the truth in
    40 s; in the simulated cell it reaches about half of it, then drifts down.
    It also scales the bias step by the low-passed normal force ``f_lp`` instead of ``f_n``:
    a friction coefficient off by ``d_mu`` adds the constant ``d_mu`` to ``d``, which times a
    normal force that rings with the path (periodic with the slip direction) would be learned
    as a bias (0.1 N on the 0.5 Hz sphere); ``f_lp d`` leaves it out and still has ``b`` as
    its only fixed point.

    Friction (``friction`` = ``mu``, the coefficient the ``identify`` command measures): fixed
    unless ``friction_rate`` > 0, then learned by LMS on the friction ratio along the measured
    velocity, ``mu <- mu + dt friction_rate c g (-(f . v) / (f_n |v|) - mu)`` with
    ``g = |v|^2 / (|v|^2 + (5 slip_speed)^2)``. That ratio is the friction coefficient only on a
    *static* surface: on a moving one ``v`` carries the surface's normal speed ``v_s`` and the
    ratio is off by about ``v_s / |v|`` (on the paper's moving plate at 16 mm/s, tens of
    percent): there friction is not observable, measure it on the cell instead (``identify``)
    and keep ``friction_rate`` 0. Nor is it observable at standstill (``g`` -> 0) or, with
    anisotropic friction, beyond the coefficient along the current slip.

    Parameters (defaults): ``gamma`` = 20 [1/s] rate; ``friction`` = 0.05 [-];
    ``friction_rate`` = 0 [1/s] (off); ``force_min`` = 1 [N]; ``force_band`` = 3 [N];
    ``force_noise`` = 0.3 [N]; ``surface_speed`` = 0.01 [m/s]; ``slip_speed`` = 0.002 [m/s];
    ``disagreement_time`` = 2 [s]; ``distrust`` = 10 [-] (how strongly a disagreement excess
    ``D`` lowers the force's weight: a bias seen along the slip is only half of it on average);
    ``curvature_gain`` = 3 [1/s^2]; ``curvature_speed`` = 0.02 [m/s]; ``curvature_memory``
    = 10 [s]; ``rate_gain`` = 0 [1/s^2] (off); ``rate_memory`` = 2 [s]; ``bias_rate`` = 0.2
    [1/s]; ``bias_speed`` = 0.2 [m/s] (0.01 on a part that does not move); ``payload_rate``
    = 0 [-] (off; 100 on a part that does not move); ``fixed_part`` = 0 (a part that moves).

    Rate: where the force dominates (at standstill, or sliding slower than ``surface_speed``
    times ``f_n / force_noise``) the error decays at ``gamma`` [1/s] in every tangent direction
    (a time constant of 0.05 s with the default); ``gamma dt < 2`` for stability (1 rad/s ...
    250 1/s at 500 Hz; the base class's ``MAX_STEP`` also bounds each step). A normal that turns
    at ``Omega`` [rad/s] is followed with a lag of about ``Omega / gamma`` [rad] without the
    propagation: on a curved part the normal turns at ``V / R`` (path speed over radius); the
    learned curvature removes that lag once learned. Velocity noise is amplified by
    ``gamma``; F/T noise enters as ``force_noise / f_n`` rad filtered at ``gamma``.

    Excitation: the normal force ``f_n`` [N] of the last accepted sample, 0 when held.

    Failure modes: with no contact (``f_n < force_min``) the estimate is held; a sensor bias or
    a payload error that the velocity cannot reveal (slow sliding, tilting surface) biases the
    estimate by about ``|P_n b| / f_n`` rad (``b`` the force error); the payload error grows
    as the tool tilts away from its zeroing pose (``dm g sin(tilt)``), a positive feedback with
    gain ``dm g / f_n``, so keep ``f_n`` well above ``dm g``. Unknown friction biases it along
    the slip by ``atan(mu - mu_true)``. A NaN or huge force or velocity is refused (estimate,
    friction and disagreement unchanged); a missing force (``force_base=None``) is refused too.

    Memory: the friction estimate, ``D``, the acceleration filter, the curvature ``W``, the
    force bias ``b``, the payload error ``dm``, the compliance ``kappa`` (its force-rate filter)
    and the turn rate ``r``. Without contact the
    estimate is held; at standstill in contact the turn rate moves it beyond what the force
    does by at most ``|r| rate_memory``
    (:meth:`memory_bound`). Runs at standstill (``runs_at_standstill``).
    """

    name: ClassVar[str] = "fusion"
    uses_force: ClassVar[bool] = True
    runs_at_standstill: ClassVar[bool] = True
    DEFAULTS: ClassVar[dict[str, float]] = {
        "gamma": 20.0,
        "friction": 0.05,
        "friction_rate": 0.0,
        "force_min": 1.0,
        "force_band": 3.0,
        "force_noise": 0.3,
        "surface_speed": 0.01,
        "slip_speed": 0.002,
        "disagreement_time": 2.0,
        "distrust": 10.0,
        "tool_mass": 0.0,
        "rate_gain": 0.0,
        "rate_memory": 2.0,
        "curvature_gain": 3.0,
        "curvature_speed": 0.02,
        "curvature_memory": 10.0,
        "bias_rate": 0.2,
        "bias_speed": 0.2,
        "payload_rate": 0.0,
        "fixed_part": 0.0,
    }

    def __init__(self, initial_normal, **params: float) -> None:
        super().__init__(initial_normal, **params)
        p = self.params
        self._gamma = p["gamma"]
        self._rate = p["friction_rate"]
        self._fmin = p["force_min"]
        self._inv_band = 1.0 / p["force_band"]
        self._noise_sq = p["force_noise"] ** 2
        self._inv_surf_sq = 1.0 / p["surface_speed"] ** 2
        self._surf_sq = p["surface_speed"] ** 2
        self._vs_sq = p["slip_speed"] ** 2
        self._g_sq = 25.0 * self._vs_sq
        self._inv_tau = 1.0 / p["disagreement_time"]
        self._distrust = p["distrust"]
        self._mass = p["tool_mass"]
        self._kr = p["rate_gain"]
        self._inv_tr = 1.0 / p["rate_memory"]
        self._kw = p["curvature_gain"]
        self._vw_sq = p["curvature_speed"] ** 2
        self._inv_tw = 1.0 / p["curvature_memory"]
        self._kb = p["bias_rate"]
        self._vb_sq = p["bias_speed"] ** 2
        self._kp = p["payload_rate"] / (G * G)
        self._kk = _COMPLIANCE_RATE if p["fixed_part"] else 0.0
        self._reset_state()

    @classmethod
    def _check_params(cls, params: Mapping[str, float]) -> dict[str, float]:
        params = {k: v for k, v in params.items() if v is not None}  # null: the default
        fixed = params.get("fixed_part", 0.0)
        if isinstance(fixed, bool) or fixed in (0, 1):
            params["fixed_part"] = float(fixed)
        if params.get("fixed_part"):
            params = {**_FIXED_PART, **params}
        zero = {k: params[k] for k in _MAY_BE_ZERO if params.get(k) == 0}
        rest = {k: v for k, v in params.items() if k not in zero}
        out = super()._check_params(rest)
        out.update({k: 0.0 for k in zero})
        return out

    def _reset_state(self) -> None:
        self._fn = 0.0
        self._mu = self.params["friction"]
        self._excess = 0.0
        self._weight_f = 1.0
        self._v_prev = None
        self._ax = self._ay = self._az = 0.0
        self._rx = self._ry = self._rz = 0.0  # turn rate of the normal [rad/s], tangent
        # shape operator W (symmetric, base axes) [1/m]: w00 w01 w02 w11 w12 w22
        self._w = (0.0,) * 6
        self._bx = self._by = self._bz = 0.0  # learned force bias [N], base axes
        self._fn_lp = 0.0  # normal force low-passed over disagreement_time [N]
        self._dm = 0.0  # learned payload mass error [kg]
        self._n0 = (self._nx, self._ny, self._nz)  # the tool axis at the zero (payload leak)
        self._L = (0.0, 0.0, 0.0)  # the payload leak per kg, g - Q g [N/kg], base axes
        self._kappa = 0.0  # learned contact compliance [m/N]: n . v = -kappa d f_n / dt
        self._fn_f = 0.0  # f_n low-passed at _FDOT_TAU [N]
        self._fdot = 0.0  # its rate [N/s]
        self._h_sq = 0.0  # mean square of the compliance regressor

    def _advance(self, vx, vy, vz, speed_sq, dt):  # never called: uses_force routes around it
        return 0.0, 0.0, 0.0

    def _advance_force(self, vx, vy, vz, speed_sq, fx, fy, fz, dt):
        nx, ny, nz = self._nx, self._ny, self._nz
        fn = fx * nx + fy * ny + fz * nz
        c = self._confidence(fn, dt)
        if c < 0.0:  # no contact: hold
            return 0.0, 0.0, 0.0
        s = vx * nx + vy * ny + vz * nz  # n . v
        tx, ty, tz = vx - s * nx, vy - s * ny, vz - s * nz  # slip in the estimated plane
        vt_sq = tx * tx + ty * ty + tz * tz
        den = vt_sq + self._vs_sq
        k = self._mu * fn / math.sqrt(den)  # f_c = f + mu f_n u - b (+ m a)
        bx, by, bz = self._payload_bias() if self._kp else (self._bx, self._by, self._bz)
        cx, cy, cz = fx + k * tx - bx, fy + k * ty - by, fz + k * tz - bz
        if self._mass:
            m = self._mass
            self._accelerate(vx, vy, vz, dt)
            cx, cy, cz = cx + m * self._ax, cy + m * self._ay, cz + m * self._az
        inv_fn = 1.0 / fn
        # e_f = P_n f_c / f_n (f_c . n = f_n since u is tangent)
        ex, ey, ez = (cx - fn * nx) * inv_fn, (cy - fn * ny) * inv_fn, (cz - fn * nz) * inv_fn
        kv = -s / den  # e_v = kv * v_t
        var_f = self._noise_sq * inv_fn * inv_fn
        # disagreement along the slip: d = (f_c . v) / (f_n |v_t|), the speed along the force's
        # normal over the slip speed; above D_MAX the tool is not sliding but moving along the
        # normal (pressing in, bouncing): the velocity constraint does not hold, v is not used
        d = (ex * tx + ey * ty + ez * tz + s) / math.sqrt(den)
        w_f, w_v = self._weights(d, var_f, den, vt_sq, dt)
        if w_v and self._kb:
            self._learn_bias(d, fn, tx, ty, tz, vt_sq, den, c, dt)
        if self._kk:  # after: the compliance's regressor holds none of this sample's F/T noise
            self._rate_fn(fn, dt)
        wsum = w_f + w_v
        self._weight_f = w_f / wsum
        if self._rate > 0.0 and speed_sq > 0.0:
            self._learn_friction(vx, vy, vz, speed_sq, fx, fy, fz, fn, c, dt)
        g = self._gamma / wsum
        kv *= w_v
        # the innovation: the fused angle error [rad]
        ix, iy, iz = g * (w_f * ex + kv * tx), g * (w_f * ey + kv * ty), g * (w_f * ez + kv * tz)
        if self._kr or self._kw:
            px, py, pz = self._propagate(ix, iy, iz, tx, ty, tz, vt_sq, c, dt)
            return dt * (c * ix + px), dt * (c * iy + py), dt * (c * iz + pz)
        g = dt * c
        return g * ix, g * iy, g * iz

    def _confidence(self, fn, dt):
        """Contact confidence ``c`` in [0, 1] from the normal force ``fn`` [N]; -1: hold."""
        x = (fn - self._fmin) * self._inv_band
        if x <= 0.0:
            self._fn = 0.0
            return -1.0
        c = 1.0 if x >= 1.0 else x * x * (3.0 - 2.0 * x)
        self._fn = fn
        a = dt * self._inv_tau
        lp = self._fn_lp = fn if not self._fn_lp else self._fn_lp + (a if a < 1.0 else 1.0) * (
            fn - self._fn_lp)
        if fn < _DIP_HI * lp:  # a dip of the normal force: a force error weighs 1/f_n more
            x = (fn / lp - _DIP_LO) * _DIP_INV
            c = 0.0 if x <= 0.0 else c * x * x * (3.0 - 2.0 * x)  # the prediction goes on
        return c

    def _weights(self, d, var_f, den, vt_sq, dt):
        """``(w_f, w_v)``: inverse variances of force and velocity; updates the excess ``D``."""
        if d * d > _D_MAX_SQ:  # not sliding: the velocity constraint does not hold
            excess = self._excess
            return (1.0 / var_f if excess <= 0.0 else 1.0 / (var_f + self._distrust * excess)), 0.0
        a = dt * self._inv_tau
        if a > 1.0:
            a = 1.0
        var_v = 1.0 / (den * self._inv_surf_sq)  # surface_speed^2 / (|v_t|^2 + v_s^2)
        excess = self._excess = self._excess + a * (d * d - var_f - var_v - self._excess)
        w_f = 1.0 / (var_f + self._distrust * excess) if excess > 0.0 else 1.0 / var_f
        return w_f, vt_sq * self._inv_surf_sq

    def _propagate(self, ix, iy, iz, tx, ty, tz, vt_sq, c, dt):
        """Predicted turn rate of the normal (tangent, [rad/s]): ``r + P_n W v_t``; adapt both."""
        nx, ny, nz = self._nx, self._ny, self._nz
        w0, w1, w2, w3, w4, w5 = self._w
        qx = w0 * tx + w1 * ty + w2 * tz  # W v_t, then into the tangent plane
        qy = w1 * tx + w3 * ty + w4 * tz
        qz = w2 * tx + w4 * ty + w5 * tz
        s = qx * nx + qy * ny + qz * nz
        px, py, pz = qx - s * nx, qy - s * ny, qz - s * nz
        if self._kr:  # r integrates the innovation (a type-2 loop), stays tangent
            rx, ry, rz = self._rx, self._ry, self._rz
            px, py, pz = px + rx, py + ry, pz + rz
            a = dt * self._kr * c
            b = 1.0 - dt * self._inv_tr
            rx, ry, rz = b * rx + a * ix, b * ry + a * iy, b * rz + a * iz
            s = rx * nx + ry * ny + rz * nz
            self._rx, self._ry, self._rz = rx - s * nx, ry - s * ny, rz - s * nz
        if self._kw:  # W learns the innovation's correlation with the slip
            k = dt * self._kw * c / (vt_sq + self._vw_sq)
            h = 0.5 * k
            b = 1.0 - dt * self._inv_tw
            self._w = (
                b * w0 + k * ix * tx, b * w1 + h * (ix * ty + iy * tx),
                b * w2 + h * (ix * tz + iz * tx), b * w3 + k * iy * ty,
                b * w4 + h * (iy * tz + iz * ty), b * w5 + k * iz * tz,
            )
        return px, py, pz

    def _excitation(self) -> float:
        return self._fn

    def memory_bound(self, dt: float) -> float:
        """How far the learned turn rate can still move the estimate, ``|r| rate_memory`` [rad].

        At standstill in contact (the curvature needs a slip); ``dt`` [s] the sample spacing.
        """
        r = math.sqrt(self._rx * self._rx + self._ry * self._ry + self._rz * self._rz)
        return r * dt / (1.0 - (1.0 - dt * self._inv_tr)) if r else 0.0

    @property
    def friction(self) -> float:
        """Friction coefficient in use [-] (the configured one, or the learned one)."""
        return self._mu

    @property
    def force_weight(self) -> float:
        """Share of the force in the last step, ``w_f / (w_f + w_v)`` in [0, 1]."""
        return self._weight_f

    @property
    def disagreement(self) -> float:
        """Low-passed disagreement excess ``D`` [rad^2] (may be negative: less than expected)."""
        return self._excess
