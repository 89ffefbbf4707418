"""Fits of ``ur-surface identify`` and the contact-stability criterion (pure maths).

Everything takes logged arrays (SI units, base frame) and returns figures with a standard
uncertainty (one sigma); nothing here talks to a robot.

- :func:`fit_servo_lag`: servoL's tracking lag from the sent and measured TCP positions, the
  servo model ``G(s) = e^{-s d h} / (1 + s T/2)^2`` (two first-order lags ``T/2``, ``d`` whole
  control periods of transport), least squares on ``T`` for each ``d``; the delay reported is
  the low-frequency one, ``T + d h`` [s]; the bandwidth the model's -3 dB frequency.
- :func:`fit_stiffness`: contact stiffness along the normal from the force and the depth at two
  (or more) held force levels, ``k = dF / dz``.
- :func:`fit_friction`: Coulomb coefficient from slides at a held normal force, per direction,
  and the anisotropy between two perpendicular directions.
- :func:`phase_margin`, :func:`recommend_contact_gains`: the normal force loop ``L(s) = k G(s)
  / (m s^2 + d s + k_c)`` (eq. 16 along ``n_hat`` with Table II's ``k_contact``, the environment
  a spring ``k``, the arm the servo model), and the smallest ``d_contact`` with a given phase
  margin.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ur_surface.feedforward import LAG_ORDER

__all__ = [
    "Estimate",
    "FrictionFit",
    "LagFit",
    "combine",
    "fit_contact_slope",
    "fit_friction",
    "fit_servo_lag",
    "fit_stiffness",
    "lag_response",
    "phase_margin",
    "recommend_contact_gains",
    "slide_ratio",
]


@dataclass(frozen=True)
class Estimate:
    """A figure and its standard uncertainty (same unit)."""

    value: float
    sigma: float

    def __str__(self) -> str:
        return f"{self.value:.4g} +- {self.sigma:.2g}"

    @property
    def upper(self) -> float:
        """``value + 2 sigma`` (the pessimistic end for stability)."""
        return self.value + 2.0 * self.sigma

    @property
    def lower(self) -> float:
        """``value - 2 sigma``."""
        return self.value - 2.0 * self.sigma


def combine(a: Estimate, b: Estimate) -> Estimate:
    """Two estimates of one quantity combined into one.

    Their mean, with the larger of the fit uncertainty and half their difference (the spread
    between experiments is part of the uncertainty).
    """
    value = 0.5 * (a.value + b.value)
    fit = 0.5 * math.hypot(a.sigma, b.sigma)
    return Estimate(value, max(fit, 0.5 * abs(a.value - b.value)))


# --- servo lag --------------------------------------------------------------------------------


def lag_response(u: np.ndarray, T: float, h: float, delay_ticks: int = 0) -> np.ndarray:
    """The servo model's response (N,) to the sent positions ``u`` (N,) [m], period ``h`` [s].

    ``LAG_ORDER`` first-order lags of ``T / LAG_ORDER`` each (exact step-invariant
    discretisation), starting at rest at ``u[0]``, then ``delay_ticks`` periods of delay.
    """
    from scipy.signal import lfilter  # here: importing scipy.signal takes ~0.7 s, and the
    # servo loop imports this module (for the contact-stability check) in every process

    u = np.asarray(u, dtype=float)
    phi = math.exp(-h * LAG_ORDER / max(T, 1e-6))
    y = u - u[0]
    for _ in range(LAG_ORDER):
        # y_k = phi y_{k-1} + (1 - phi) u_{k-1}: the sample read after a tick's command
        y = lfilter([0.0, 1.0 - phi], [1.0, -phi], y)
    if delay_ticks > 0:
        y = np.concatenate([np.zeros(delay_ticks), y[:-delay_ticks]])
    return y + u[0]


@dataclass(frozen=True)
class LagFit:
    """The fitted servo model: lag ``T`` [s], transport ``delay_ticks``, and the figures."""

    T: Estimate  #: the lag stages' total time constant [s]
    delay_ticks: int  #: whole control periods of transport delay
    period: float  #: control period [s]
    rms_residual: float  #: [m]

    @property
    def delay(self) -> Estimate:
        """Low-frequency delay ``T + d h`` [s] (what the feed-forward leads by)."""
        return Estimate(self.T.value + self.delay_ticks * self.period, self.T.sigma)

    @property
    def bandwidth(self) -> Estimate:
        """The model's -3 dB frequency [Hz]: ``|1 + j w T/N|^N = sqrt(2)``."""
        n = LAG_ORDER
        f = n * math.sqrt(2.0 ** (1.0 / n) - 1.0) / (2.0 * math.pi * self.T.value)
        return Estimate(f, f * self.T.sigma / self.T.value)


def fit_servo_lag(
    sent: np.ndarray, measured: np.ndarray, period: float, max_delay_ticks: int = 5
) -> LagFit:
    """Least-squares fit of the servo model to one excitation along one axis.

    ``sent`` and ``measured`` (N,) [m]: the commanded (after limits) and the measured TCP
    position along the excited direction, one sample per control period, starting at rest.
    The uncertainty of ``T`` is the fit's standard error with the residuals' correlation taken
    into account (the sample count divided by the residuals' correlation length).
    """
    sent, measured = np.asarray(sent, float), np.asarray(measured, float)
    if sent.shape != measured.shape or sent.size < 20:
        raise ValueError("fit_servo_lag: expected two series of equal length >= 20")
    if not (np.all(np.isfinite(sent)) and np.all(np.isfinite(measured))):
        raise ValueError("fit_servo_lag: non-finite samples")
    from scipy.optimize import least_squares  # here, as lfilter in lag_response

    best = None
    for d in range(max_delay_ticks + 1):
        def residual(p: np.ndarray, d: int = d) -> np.ndarray:
            return lag_response(sent, p[0], period, d) - measured

        r = least_squares(residual, x0=[0.05], bounds=([1e-4], [2.0]), x_scale=[0.05])
        cost = float(np.sum(r.fun**2))
        if best is None or cost < best[0]:
            best = (cost, d, r)
    cost, d, r = best
    res = r.fun
    n = res.size
    jtj = float(r.jac[:, 0] @ r.jac[:, 0])
    var = cost / max(n - 1, 1)
    # correlation length of the residuals (integrated autocorrelation), >= 1 sample
    rc = np.correlate(res - res.mean(), res - res.mean(), "full")[n - 1:]
    rc = rc / rc[0] if rc[0] > 0 else rc
    cut = np.argmax(rc < 0.05) if np.any(rc < 0.05) else n
    tau = max(1.0, 1.0 + 2.0 * float(np.sum(rc[1:cut])))
    sigma = math.sqrt(var * tau / jtj) if jtj > 0 else math.inf
    return LagFit(Estimate(float(r.x[0]), sigma), d, period, math.sqrt(cost / n))


# --- contact stiffness --------------------------------------------------------------------------


def _sem(x: np.ndarray) -> float:
    """Standard error of the mean of a correlated series (batch means, 10 batches)."""
    x = np.asarray(x, float)
    if x.size < 20:
        return float(np.std(x) / math.sqrt(max(x.size - 1, 1)))
    batches = np.array([b.mean() for b in np.array_split(x, 10)])
    return float(np.std(batches, ddof=1) / math.sqrt(batches.size))


def fit_stiffness(levels: Sequence[tuple[np.ndarray, np.ndarray]]) -> Estimate:
    """Contact stiffness [N/m] from held force levels.

    ``levels``: per level ``(depth, force)`` (N,) samples [m, N] while the level was held,
    depth along the pressing direction (larger = deeper), force along the normal. Weighted
    least-squares line through the level means (each with its standard error).
    """
    if len(levels) < 2:
        raise ValueError("fit_stiffness: expected at least two force levels")
    z = np.array([np.mean(d) for d, _ in levels])
    f = np.array([np.mean(F) for _, F in levels])
    sf = np.array([math.hypot(_sem(F), 1e-9) for _, F in levels])
    sz = np.array([_sem(d) for d, _ in levels])
    if np.ptp(z) <= 0.0:
        raise ValueError("fit_stiffness: the levels were held at the same depth")
    if len(levels) == 2:
        dz, df = z[1] - z[0], f[1] - f[0]
        k = df / dz
        sigma = math.sqrt((sf[0] ** 2 + sf[1] ** 2) / dz**2
                          + k**2 * (sz[0] ** 2 + sz[1] ** 2) / dz**2)
        return Estimate(float(k), float(sigma))
    w = 1.0 / sf**2
    A = np.column_stack([z, np.ones_like(z)])
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    k, _ = cov @ (A.T @ (w * f))
    return Estimate(float(k), float(math.sqrt(cov[0, 0])))


def fit_contact_slope(
    depth: np.ndarray, force: np.ndarray, tail: int = 1000, grid: int = 200
) -> Estimate:
    """Force-vs-depth slope [N/m] of an approach that ended in contact (the run's check).

    A hinge ``F = k max(0, z - z0)`` (no adhesion, a spring beyond the contact point ``z0``)
    fitted by least squares to the last ``tail`` samples (``depth`` and ``force`` (N,) [m,
    N], depth increasing into the surface): ``k`` in closed form for each of ``grid``
    candidate ``z0`` over the samples' range, the best one kept. The uncertainty is the slope's
    standard error from the covariance of ``(k, z0)`` (the contact point is fitted too).
    Raises ValueError with fewer than 4 samples past ``z0``.
    """
    z = np.asarray(depth, float)[-tail:]
    f = np.asarray(force, float)[-tail:]
    ok = np.isfinite(z) & np.isfinite(f)
    z, f = z[ok], f[ok]
    if z.size < 8 or np.ptp(z) <= 0.0:
        raise ValueError("fit_contact_slope: fewer than 8 samples over a depth range")
    z0s = np.linspace(z.min(), z.max(), grid)[:-4]
    X = np.maximum(z[None, :] - z0s[:, None], 0.0)  # (grid, n): one hinge per candidate
    sxx = np.einsum("ij,ij->i", X, X)
    usable = (np.count_nonzero(X, axis=1) >= 4) & (sxx > 0.0)
    if not np.any(usable):
        raise ValueError("fit_contact_slope: fewer than 4 samples in contact")
    # F = c + k x: an offset c (the relative sensor's reading before contact, e.g. a payload
    # error) and the spring k beyond z0, least squares per candidate
    n = z.size
    xm = X.mean(axis=1)
    fm = float(f.mean())
    sxx_c = sxx - n * xm * xm
    sxf_c = X @ f - n * xm * fm
    usable &= sxx_c > 0.0
    if not np.any(usable):
        raise ValueError("fit_contact_slope: fewer than 4 samples in contact")
    ks = np.where(usable, sxf_c / np.where(usable, sxx_c, 1.0), 0.0)
    costs = float(f @ f) - n * fm * fm - ks * sxf_c  # residual sum of squares
    costs[~usable] = np.inf
    i = int(np.argmin(costs))
    k, z0, cost = float(ks[i]), float(z0s[i]), max(float(costs[i]), 0.0)
    x = X[i] - xm[i]
    # covariance of (k, z0) from the Jacobian [dF/dk, dF/dz0] = [x, -k (z > z0)]
    J = np.column_stack([x, -k * (z > z0), np.ones_like(x)])
    jtj = J.T @ J
    var = cost / max(z.size - 3, 1)
    try:
        sigma = math.sqrt(var * float(np.linalg.inv(jtj)[0, 0]))
    except np.linalg.LinAlgError:
        sigma = math.inf
    return Estimate(k, sigma)


# --- friction -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class FrictionFit:
    """Friction coefficient per slide axis, overall, and the anisotropy."""

    mu: Estimate  #: mean over all slides
    mu_axes: tuple[Estimate, Estimate]  #: along the first and the second slide direction
    anisotropy: Estimate  #: ``mu_1 - mu_2`` (0: isotropic)


def slide_ratio(
    force: np.ndarray, velocity: np.ndarray, normal: np.ndarray, min_speed: float
) -> np.ndarray:
    """Per-sample friction ratio ``-(f_t . u) / f_n`` (N,) while sliding faster than.

    ``min_speed`` [m/s]; NaN elsewhere. ``force`` (N, 3) [N] of the surface on the tool,
    ``velocity`` (N, 3) [m/s], ``normal`` (3,) the unit outward normal.
    """
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    f = np.asarray(force, float)
    v = np.asarray(velocity, float)
    f_n = f @ n
    vt = v - np.outer(v @ n, n)
    speed = np.linalg.norm(vt, axis=1)
    u = vt / np.maximum(speed, 1e-12)[:, None]
    ft = f - np.outer(f_n, n)
    ratio = -np.sum(ft * u, axis=1) / np.where(f_n > 0.0, f_n, np.nan)
    ratio[speed < min_speed] = np.nan
    return ratio


def fit_friction(slides: Sequence[tuple[int, np.ndarray]]) -> FrictionFit:
    """The friction coefficient along each surface axis from the slides.

    ``slides``: per slide ``(axis, ratios)`` with axis 0 or 1 and :func:`slide_ratio`'s
    samples (NaN samples ignored). Each slide gives its mean; an axis the mean of its slides
    (both directions: a sensor bias along the slide cancels), uncertainty from the slides'
    spread and their own standard errors.
    """
    per_axis: list[list[tuple[float, float]]] = [[], []]
    for axis, ratios in slides:
        r = np.asarray(ratios, float)
        r = r[np.isfinite(r)]
        if r.size < 10:
            raise ValueError("fit_friction: a slide has fewer than 10 sliding samples")
        per_axis[axis].append((float(r.mean()), _sem(r)))
    axes = []
    for values in per_axis:
        if not values:
            raise ValueError("fit_friction: expected slides along two directions")
        m = np.array([v for v, _ in values])
        s = np.array([e for _, e in values])
        spread = float(np.std(m, ddof=1) / math.sqrt(m.size)) if m.size > 1 else 0.0
        axes.append(Estimate(float(m.mean()), math.hypot(spread, float(np.sqrt(np.mean(s**2))))))
    a, b = axes
    mu = Estimate(0.5 * (a.value + b.value), max(0.5 * math.hypot(a.sigma, b.sigma),
                                                 0.5 * abs(a.value - b.value)))
    return FrictionFit(mu, (a, b), Estimate(a.value - b.value, math.hypot(a.sigma, b.sigma)))


# --- contact stability ----------------------------------------------------------------------


def phase_margin(
    k_env: float, d: float, m: float, T: float, period: float, k_contact: float = 0.0
) -> tuple[float, float]:
    """Phase margin [deg] and crossover [rad/s] of the normal force loop.

    ``L(s) = k_env e^{-s h} / ((1 + s T/N)^N (m s^2 + d s + k_contact))``: eq. 16 along the
    normal (mass ``m`` [kg], damping ``d`` [N s/m], stiffness ``k_contact`` [N/m]), servo model
    lag ``T`` [s] and one control period ``h`` of transport, environment spring ``k_env``
    [N/m] (its damping ignored: conservative). ``(180, 0)`` when ``|L| < 1`` everywhere.
    """
    w = np.logspace(-3, 5, 4000)
    s = 1j * w
    L = k_env * np.exp(-s * period) / ((1.0 + s * T / LAG_ORDER) ** LAG_ORDER
                                       * (m * s**2 + d * s + k_contact))
    mag = np.abs(L)
    above = np.nonzero(mag >= 1.0)[0]
    if above.size == 0:
        return 180.0, 0.0
    i = int(above[-1])
    if i + 1 >= w.size:
        return -180.0, float(w[-1])
    # interpolate the crossover in log |L| between the grid points
    a, b = math.log(mag[i]), math.log(mag[i + 1])
    x = a / (a - b)
    wc = float(math.exp(math.log(w[i]) + x * (math.log(w[i + 1]) - math.log(w[i]))))
    sc = 1j * wc
    phase = (-math.degrees(wc * period) - LAG_ORDER * math.degrees(math.atan(wc * T / LAG_ORDER))
             - math.degrees(np.angle(m * sc**2 + d * sc + k_contact)))
    return 180.0 + phase, wc


def recommend_contact_gains(
    k_env: float, T: float, period: float, m_contact: float, k_contact: float = 0.0,
    margin_deg: float = 45.0, pole_ratio: float = 10.0,
) -> tuple[float, float, float]:
    """Smallest ``d_contact`` [N s/m] with a phase margin of at least ``margin_deg``.

    ``m_contact`` is kept unless the admittance's own pole ``d/m`` would fall below
    ``pole_ratio`` times the crossover (then ``m = d / (pole_ratio w_c)``). Returns
    ``(d_contact, m_contact, phase_margin_deg)``; ``d`` rounded up to two significant digits.
    """
    def margin(d: float) -> tuple[float, float, float]:
        pm, wc = phase_margin(k_env, d, m_contact, T, period, k_contact)
        m = m_contact
        if wc > 0 and d / m < pole_ratio * wc:
            m = d / (pole_ratio * wc)
            pm, wc = phase_margin(k_env, d, m, T, period, k_contact)
        return pm, wc, m

    lo, hi = 1e-3, 1e7
    for _ in range(40):  # bisection in log d: the margin grows with d
        mid = math.sqrt(lo * hi)
        if margin(mid)[0] >= margin_deg:
            hi = mid
        else:
            lo = mid
    exp = math.floor(math.log10(hi)) - 1
    d = math.ceil(hi / 10.0**exp) * 10.0**exp
    pm, _, m = margin(d)
    return float(d), float(m), float(pm)
