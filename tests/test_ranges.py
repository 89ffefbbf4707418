"""ur_surface.ranges: the one ``KEY=LOW:HIGH[:log|lin][:N]`` parser of tune and replay."""

from __future__ import annotations

import numpy as np
import pytest

from ur_surface.ranges import Range, parse_range


def test_defaults_and_grid():
    r = parse_range("gamma=1:100", "--x", default_log=True, example="e", default_count=3)
    assert r == Range("gamma", 1.0, 100.0, True, 3)
    np.testing.assert_allclose(r.grid(), [1.0, 10.0, 100.0])
    r = parse_range("a.b=0:1", "--x", default_log=False, example="e")
    assert r == Range("a.b", 0.0, 1.0, False, None)
    assert parse_range("k=0:1:lin:5", "--x", default_log=True, example="e",
                       default_count=2).grid() == (0.0, 0.25, 0.5, 0.75, 1.0)


@pytest.mark.parametrize("text", ["k", "k=1", "k=1:2:3:4", "k=1:2:cubic", "=1:2", "k=a:b"])
def test_a_count_only_where_the_option_takes_one(text):
    with pytest.raises(ValueError, match=r"--p 'k.*expected KEY=LOW:HIGH\[:log\|lin\], e.g. ex"
                       if text.startswith("k") else "--p"):
        parse_range(text, "--p", default_log=False, example="ex")


@pytest.mark.parametrize(("text", "why"), [
    ("k=2:1", "LOW < HIGH"), ("k=1:inf", "finite"), ("k=0:1:log", "LOW > 0"),
    ("k=1:2:log:1", r"\[:N\]"), ("k=1:2:log:x", r"\[:N\]"),
])
def test_bad_bounds_and_counts(text, why):
    with pytest.raises(ValueError, match=why):
        parse_range(text, "--s", default_log=True, example="ex", default_count=20)
