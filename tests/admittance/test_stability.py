"""Table II's gains at 500 Hz and 125 Hz: the discrete admittance is stable (its poles)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.admittance._support import (
    PAPER_YAML,
    sorted_poles,
    table_ii,
    transition_matrix,
    tustin_poles,
)
from ur_surface.admittance import Admittance, AdmittanceStatus
from ur_surface.config import ControllerConfig, load_config


@pytest.mark.parametrize("source", ["defaults", "paper.yaml"])
@pytest.mark.parametrize("rate", [500.0, 125.0])
def test_table_ii_gains_are_stable(source, rate):
    ctrl = ControllerConfig() if source == "defaults" else load_config(PAPER_YAML).controller
    assert ctrl.position.k_free == 270.0 and ctrl.position.d_contact == 225.0  # Table II
    dt = 1.0 / rate
    n = np.array([0.3, 0.4, 0.866])
    n /= np.linalg.norm(n)
    Mp, Dp, Kp, Mo, Do, Ko = table_ii(ctrl, n)

    def pos_step(z):
        adm = Admittance()
        adm.reset(x_e=z[:3], xd_e=z[3:])
        adm.step(np.zeros(6), Mp, Dp, Kp, Mo, Do, Ko, dt)
        return np.concatenate([adm.x_e, adm.xd_e])

    def ori_step(z, s=1e-7):  # linearised about rest by a small perturbation
        adm = Admittance()
        adm.reset(R_e=Rotation.from_rotvec(s * z[:3]).as_matrix(), omega_e=s * z[3:])
        adm.step(np.zeros(6), Mp, Dp, Kp, Mo, Do, Ko, dt)
        return np.concatenate([Rotation.from_quat(adm.q_e).as_rotvec(), adm.omega_e]) / s

    z_pos = np.linalg.eigvals(transition_matrix(pos_step, 6))
    z_ori = np.linalg.eigvals(transition_matrix(ori_step, 6))
    # the step's poles are the trapezoidal map of the continuous ones (A-stable)
    np.testing.assert_allclose(sorted_poles(z_pos), sorted_poles(tustin_poles(Mp, Dp, Kp, dt)),
                               atol=1e-9)
    np.testing.assert_allclose(sorted_poles(z_ori), sorted_poles(tustin_poles(Mo, Do, Ko, dt)),
                               atol=1e-6)
    # k_contact = 0: one pole at 1 (the position along n integrates the velocity: pure force
    # control); all others strictly inside the unit circle
    mags = np.sort(np.abs(z_pos))
    assert mags[-1] == pytest.approx(1.0, abs=1e-12)
    assert mags[-2] < 1.0
    assert np.abs(z_ori).max() < 1.0

    # and a simulated disturbance: a 1 s wrench pulse, then 40 s of decay (the slowest pole,
    # orientation k_free / d_free, is 1/3 per second)
    adm = Admittance()
    pulse = np.array([20.0, -10.0, 15.0, 2.0, -1.0, 3.0])
    peak_v = peak_w = 0.0
    for k in range(round(41.0 / dt)):
        w = pulse if k * dt < 1.0 else np.zeros(6)
        assert adm.step(w, Mp, Dp, Kp, Mo, Do, Ko, dt) is AdmittanceStatus.OK
        peak_v = max(peak_v, float(np.abs(adm.xd_e).max()))
        peak_w = max(peak_w, float(np.abs(adm.omega_e).max()))
    assert peak_v < 0.2 and peak_w < 0.1  # [m/s], [rad/s]: no overshoot blow-up
    assert np.abs(adm.xd_e).max() < 1e-6 * peak_v
    assert np.abs(adm.omega_e).max() < 1e-6 * peak_w
    assert Rotation.from_quat(adm.q_e).magnitude() < 1e-6
    assert np.abs(adm.x_e - (adm.x_e @ n) * n).max() < 1e-9  # only the free normal offset left
