"""The paper's two-robot experiment through the real ur_rtde client on both arms (fake controller).

``tools/fake_two_robots.py`` runs the plate script (``ur-surface plate --robot-ip PLATE``) and the
follower (``ur-surface run --robot-ip FOLLOWER``) as two processes against one fake controller
process serving both addresses over one sim world, then ``ur-surface report FOLLOWER --plate
PLATE`` and the in-process simulation of the same experiment. Table III from the two logs must be
close to the simulation's: the same world and physics, reached through the wire on both arms.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FOLLOW_S = 20.0


@pytest.mark.slow
def test_two_robot_experiment_gives_the_simulations_table(fake_robot, tmp_path) -> None:
    cmd = [sys.executable, "tools/fake_two_robots.py", "--no-fake", "--host", fake_robot.host,
           "--plate-host", fake_robot.plate_host, "--follow", str(FOLLOW_S),
           "--out", str(tmp_path), "--json"]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, f"{done.stdout}\n{done.stderr}\n{fake_robot.log()[-3000:]}"
    assert "Table" in done.stdout or "RGD" in done.stdout  # the report's table was printed
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    fake, sim = figures["fake"], figures["sim"]
    assert fake["follow_s"] >= FOLLOW_S - 0.1
    # the plate moved: the true normal (from the plate robot's log) tilted, and the estimate
    # followed it about as well as in the simulation (given the plate phase the two-robot run
    # had when the approach began). What still differs from run to run is timing: three Python
    # processes at 500 Hz on the shared 2-core VM, so the client misses some of the fake's
    # packages (5 % to 35 % of them over the follow window in runs of this test), and the
    # process start-up shifts the plate against the follower by tenths of a second. Over eight
    # runs the two-robot figures differed from the simulation's by at most 2.45 mm (position
    # std) and 1.07 deg, with the same magnitudes as the simulation (about 5 mm and 10 deg);
    # hence 3 mm and 1.5 deg
    assert abs(figures["plate_phase_rad"]) <= 3.1416
    assert fake["ang_mean_deg"] == pytest.approx(sim["ang_mean_deg"], abs=1.5)
    assert fake["ang_std_deg"] == pytest.approx(sim["ang_std_deg"], abs=1.5)
    assert fake["pos_mean_mm"] == pytest.approx(sim["pos_mean_mm"], abs=3.0)
    assert fake["pos_std_mm"] == pytest.approx(sim["pos_std_mm"], abs=3.0)
