"""The ``fusion`` estimator in the closed loop of the simulated cell (issue 10's "Must show").

Each test runs the whole session (approach, settle, follow) of :func:`ur_surface_sim.experiment
.run_job` in process and reads the follower's log. ``config/paper.yaml`` has the cell's force
errors on at their realistic levels; ``ERRORS_OFF`` switches them all off. The static parts run
with what ``config/recommended.yaml`` sets for ``fusion`` (``RECOMMENDED``: a part that does not
move); the moving plate with ``config/paper.yaml``'s. The figures over 5 seeds (``sim.seed``) at
30 s and 60 s are in docs/fusion.md.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from ur_surface.log import load_log
from ur_surface.phases import Phase
from ur_surface_sim.experiment import SCENARIOS, Job, run_job

pytestmark = pytest.mark.slow

PAPER = Path(__file__).resolve().parents[2] / "config" / "paper.yaml"
#: config/recommended.yaml's fusion settings, as overrides on config/paper.yaml (whose sim:
#: section holds the cell's force errors)
RECOMMENDED = tuple(
    f"estimator.fusion.{key}={json.dumps(value)}"
    for key, value in yaml.safe_load(
        (PAPER.parent / "recommended.yaml").read_text())["estimator"]["fusion"].items()
)

#: every force error of config/paper.yaml off (the model-error tests turn one on)
ERRORS_OFF = (
    "sim.contact.friction_y=null", "sim.ft.bias_drift=0", "sim.ft.payload_mass_error=0",
    "sim.ft.payload_cog_error=[0,0,0]", "sim.ft.filter_time_constant=0", "sim.ft.tool_mass=0",
    "estimator.fusion.tool_mass=0",
)
STATIC_PLANE_10DEG = (
    "sim.surface.carried_by=null", "sim.surface.kind=plane",
    f"sim.surface.pose=[0.45,0.0,0.2,{math.radians(10.0)},0.0,0.0]",
)
SPHERE = ("sim.surface.carried_by=null", "sim.surface.kind=sphere", "sim.surface.radius=0.3",
          "sim.surface.pose=[0.45,0.0,-0.1,0.0,0.0,0.0]")
CYLINDER = ("sim.surface.carried_by=null", "sim.surface.kind=cylinder", "sim.surface.radius=0.1",
            f"sim.surface.pose=[0.45,0.0,0.1,0.0,{math.pi / 2},0.0]",
            "task.path.circle.radius=0.03")


def run(tmp_path, estimator, overrides, scenario="paper", duration=20.0):
    """One session; returns (exit code, message, ticks of the log)."""
    job = Job(str(PAPER), scenario, estimator,
              (*SCENARIOS[scenario].overrides, *overrides), str(tmp_path / estimator),
              duration=duration)
    result = run_job(job)
    return result.exit_code, result.message, load_log(result.log_path).ticks


def angle_errors_deg(ticks, phase=Phase.FOLLOW):
    rows = ticks[ticks["phase"] == int(phase)]
    n = np.column_stack([rows[f"normal_est_{i}"] for i in range(3)])
    t = np.column_stack([rows[f"normal_true_{i}"] for i in range(3)])
    return rows["t"], np.degrees(np.arccos(np.clip(np.sum(n * t, axis=1), -1.0, 1.0)))


@pytest.mark.parametrize("errors", ["realistic", "off"])
def test_standstill_on_a_plane_tilted_10_deg_aligns_before_the_path_starts(tmp_path, errors):
    extra = ERRORS_OFF if errors == "off" else ()
    code, message, ticks = run(tmp_path, "fusion", (*STATIC_PLANE_10DEG, *RECOMMENDED, *extra),
                               duration=0.5)
    assert code == 0, message
    settle = ticks[ticks["phase"] == int(Phase.SETTLE)]
    t, err = angle_errors_deg(ticks, Phase.SETTLE)
    assert err[0] > 9.0  # the start pose's guess: the tool points straight down
    within_1s = t <= t[0] + 1.0
    assert np.min(err[within_1s]) < 1.0  # within 1 deg within 1 s of contact
    # and it stays there: what remains is the payload error's leak (0.1 kg x g x sin 10 deg =
    # 0.17 N once the tool has turned: 1 deg at 10 N, 2 deg at 5 N; 2.8 deg measured at the
    # force's lowest) while the settling force rings; without the force errors, the F/T noise
    # at 6 N
    first = np.argmax(err < 1.0)
    assert np.all(err[first:] < (3.0 if errors == "realistic" else 1.2)), np.max(err[first:])
    # no sliding meanwhile, and the tool itself is aligned when the path starts
    speed = np.linalg.norm(np.column_stack([settle[f"tcp_speed_base_{i}"] for i in range(2)]),
                           axis=1)
    assert np.max(speed) < 0.01
    from scipy.spatial.transform import Rotation

    last = settle[-1]
    z_tool = Rotation.from_rotvec([last[f"tcp_pose_base_{i}"] for i in (3, 4, 5)]).apply(
        [0.0, 0.0, 1.0])
    n_true = np.array([last[f"normal_true_{i}"] for i in range(3)])
    assert math.degrees(math.acos(-z_tool @ n_true)) < 2.0  # the leak above: 1.5 deg measured


def test_static_sphere_at_the_papers_speed(tmp_path):
    # R 0.3 m, the 50 mm circle at 0.05 Hz: velocity-only estimators settle on the path plane's
    # normal, asin(0.05 / 0.3) = 9.6 deg off; the force gives the surface normal, within what
    # the payload error leaks as the tool tilts (0.1 kg x g x sin 9.6 deg = 0.16 N: 0.9 deg at
    # 10 N) and the F/T drift, which fixed_part learns from the slow sliding (30 s: 0.91 deg
    # measured, 0.55-0.91 over 5 seeds; 1.21 deg with the moving-part defaults)
    code, message, ticks = run(tmp_path, "fusion", (*SPHERE, *RECOMMENDED), duration=30.0)
    assert code == 0, message
    assert np.mean(angle_errors_deg(ticks)[1]) <= 1.0


def test_static_sphere_at_ten_times_the_papers_speed(tmp_path):
    # R 0.3 m, the 50 mm circle at 0.5 Hz (157 mm/s): the normal turns at V / R = 0.52 rad/s;
    # the learned curvature predicts that turn (without it fusion lags by about 3 deg); the
    # contact's give (the tool sinks in as the ringing force rises) is learned, else it is
    # taken for a force bias (30 s: 1.36 deg measured, 1.05-1.36 over 5 seeds; 1.57 deg with
    # the two static-part keys alone)
    code, message, ticks = run(tmp_path, "fusion", (*SPHERE, *RECOMMENDED), scenario="fast",
                               duration=30.0)
    assert code == 0, message
    assert np.mean(angle_errors_deg(ticks)[1]) <= 1.5


def test_static_cylinder_at_the_papers_speed(tmp_path):
    # R 0.1 m, a 30 mm circle at 0.05 Hz; what limits it is the F/T drift and the payload leak
    # (0.56 deg without the force errors): on a fixed part fusion learns the drift and the
    # payload's mass error from the velocity at this slow speed too (30 s: 0.87 deg measured,
    # 0.65-0.87 over 5 seeds; 1.61 deg with the moving-part defaults)
    code, message, ticks = run(tmp_path, "fusion", (*CYLINDER, *RECOMMENDED), duration=30.0)
    assert code == 0, message
    assert np.mean(angle_errors_deg(ticks)[1]) <= 1.0


# --- each force error alone at three times its realistic level (config/paper.yaml) -----------

#: (error, overrides turning it on at 3x, scenario); every other force error off
THREE_TIMES = {
    "anisotropic friction": (("sim.contact.friction_y=0.095",), "fast"),  # 30 % -> 90 %
    "F/T bias drift": (("sim.ft.bias_drift=0.025",), "fast"),  # 0.5 -> 1.5 N/min
    "payload error": (("sim.ft.payload_mass_error=0.3", "sim.ft.payload_cog_error=[0,0,0.03]"),
                      "fast"),
    "tool inertia": (("sim.ft.tool_mass=3.0", "estimator.fusion.tool_mass=2.7"), "fast"),
    # 30 ms: at 0.5 Hz Table II's force loop itself loses contact whatever the estimator
    "F/T low-pass": (("sim.ft.filter_time_constant=0.03",), "paper"),
}
#: the best velocity-only estimator per scenario (over the gain grids of the study): RGD with
#: Table I's gain at 0.05 Hz (it barely adapts: the plate's tilt), rgd-n gamma 4 at 0.5 Hz
BEST_VELOCITY_ONLY = {"paper": ("rgd", ()), "fast": ("rgd-n", ("estimator.rgd-n.gamma=4",))}


def mean_error_deg(tmp_path, estimator, overrides, scenario, duration):
    code, message, ticks = run(tmp_path, estimator, overrides, scenario, duration)
    return code, message, float(np.mean(angle_errors_deg(ticks)[1]))


@pytest.mark.parametrize("error", list(THREE_TIMES))
def test_three_times_each_force_error_fusion_degrades_gracefully(tmp_path, error):
    # fusion must complete and stay within 0.5 deg of the best velocity-only estimator, which
    # the force errors reach only through the force loop (a faulted reference counts with the
    # mean up to its fault)
    on, scenario = THREE_TIMES[error]
    keys = {o.split("=")[0] for o in on}
    off = tuple(o for o in ERRORS_OFF if o.split("=")[0] not in keys)
    ref_name, ref_gains = BEST_VELOCITY_ONLY[scenario]
    code, message, fusion = mean_error_deg(tmp_path, "fusion", (*off, *on), scenario, 12.0)
    assert code == 0, message
    _, _, ref = mean_error_deg(tmp_path, ref_name, (*off, *on, *ref_gains), scenario, 12.0)
    assert fusion <= ref + 0.5, (fusion, ref)
