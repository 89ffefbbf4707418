"""ur_surface.admittance.rates: the wrench error's sign convention."""

from __future__ import annotations

import numpy as np

from tests.admittance._support import (
    DT,
    I3,
    Z3,
)
from ur_surface.admittance import Admittance, wrench_error


def test_wrench_error_is_zero_in_steady_contact_and_pushes_into_the_surface_otherwise():
    n = np.array([0.0, 0.0, 1.0])  # a table, outward normal up; the tool presses down
    f_d = -10.0 * n
    pressed = np.array([0.0, 0.0, 10.0, 0.1, -0.2, 0.3])  # the table pushes the tool up
    w = wrench_error(pressed, f_d)
    np.testing.assert_array_equal(w, [0.0, 0.0, 0.0, 0.1, -0.2, 0.3])
    adm = Admittance()
    light = wrench_error(np.array([0.0, 0.0, 4.0, 0.0, 0.0, 0.0]), f_d)  # 4 N < 10 N
    for _ in range(50):
        adm.step(light, 2.5 * I3, 225.0 * I3, Z3, I3, I3, Z3, DT)
    assert adm.x_e[2] < 0.0  # too little force: the compliant frame moves into the surface
    np.testing.assert_array_equal(adm.x_e[:2], 0.0)


def test_wrench_error_writes_into_out():
    out = np.full(6, np.nan)
    res = wrench_error(np.arange(6.0), np.array([1.0, 1.0, 1.0]), out=out)
    assert res is out
    np.testing.assert_array_equal(out, [1.0, 2.0, 3.0, 3.0, 4.0, 5.0])
