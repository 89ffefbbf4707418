"""``ur-surface tune``: closed-loop trials, failures with their reason, shared storage.

Trials are real simulations kept short (1 s of following)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
import yaml

from ur_surface.cli import main
from ur_surface.config import load_config

CONFIG = str(Path(__file__).resolve().parents[2] / "config" / "paper.yaml")
SHORT = ["--config", CONFIG, "--duration", "1.0", "--no-reference"]


def _study(db: Path, name: str) -> optuna.Study:
    return optuna.load_study(study_name=name, storage=f"sqlite:///{db}")


def test_tune_writes_table_overlay_and_plot(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["tune", *SHORT, "--estimator", "rgd", "--param", "gamma=10:1000:log",
                 "--scenario", "fast", "--trials", "3", "--jobs", "1", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    assert "best trials by mean angular error" in text
    assert "--set estimator.name=rgd --set estimator.rgd.gamma=" in text
    cfg = load_config(out / "best.yaml")
    assert cfg.estimator.name == "rgd" and 10.0 <= cfg.estimator.rgd.gamma <= 1000.0
    assert (out / "objective.png").stat().st_size > 10_000
    rows = (out / "trials.csv").read_text().splitlines()
    assert len(rows) == 4 and rows[1].split(",")[1] == "COMPLETE"


@pytest.mark.parametrize("fault, argv", [
    ("FORCE_HARD_LIMIT", ["--set", "limits.force_soft=10.1",
                          "--param", "limits.force_hard=10.2:10.5"]),
    ("TILT", ["--param", "limits.max_tilt=0.001:0.005"]),
])
def test_faulting_trial_is_failed_with_its_reason(fault, argv, tmp_path, capsys):
    db = tmp_path / "t.db"
    code = main(["tune", *SHORT, "--estimator", "rgd", *argv, "--scenario", "fast",
                 "--trials", "2", "--jobs", "1", "--storage", f"sqlite:///{db}", "--study", "s",
                 "--out", str(tmp_path / "o")])
    assert code == 1  # no trial completed
    assert "no trial completed" in capsys.readouterr().err
    trials = _study(db, "s").trials
    assert len(trials) == 2
    for t in trials:
        assert t.state == optuna.trial.TrialState.FAIL and t.value is None
        assert fault in t.user_attrs["fault"]
        assert t.user_attrs["exit_code"] != 0 or "plate robot stopped" in t.user_attrs["fault"]
    assert not (tmp_path / "o" / "best.yaml").exists()


def test_a_crashing_trial_does_not_end_the_study(tmp_path):
    from ur_surface_sim.tune import study as st
    from ur_surface_sim.tune.space import parse_param
    from ur_surface_sim.tune.trial import TrialSpec

    setup = st.StudySetup("c", "rgd", "fast", "angle", (parse_param("gamma=10:100"),))
    study = st.open_study(setup, None)

    def make_spec(number, values):  # trial 0 points at a config that is not there: it raises
        config = str(tmp_path / "missing.yaml") if number == 0 else CONFIG
        gamma = f"estimator.rgd.gamma={values['gamma']}"
        return TrialSpec(number, config, "fast", "rgd", (gamma,),
                         str(tmp_path), duration=0.5)

    assert st.run_study(study, setup, make_spec, 2, 1) == [0, 1]
    crashed, ok = study.trials
    assert crashed.state == optuna.trial.TrialState.FAIL
    assert crashed.user_attrs["fault"].startswith("crashed: ConfigError: ")
    assert ok.state == optuna.trial.TrialState.COMPLETE and ok.value > 0


class _JoinedStudy:
    """A study whose creator is still writing its attributes: each read shows one more."""

    def __init__(self, attrs):
        self.items, self.reads = list(attrs.items()), 0

    @property
    def user_attrs(self):
        self.reads += 1
        return dict(self.items[:self.reads])


def test_joining_waits_for_the_attributes_still_being_written():
    from ur_surface_sim.tune import study as st
    from ur_surface_sim.tune.space import parse_param

    setup = st.StudySetup("j", "rgd", "fast", "angle", (parse_param("gamma=10:100"),))
    joined = _JoinedStudy(setup.attrs())
    st._agree(joined, setup, "sqlite:///x.db")  # no mismatch: it waited for all of them
    assert joined.reads == len(setup.attrs())
    other = st.StudySetup("j", "rgd", "fast", "force", setup.params)
    with pytest.raises(st.StudyMismatchError, match="objective: 'angle', not 'force'"):
        st._agree(_JoinedStudy(setup.attrs()), other, "sqlite:///x.db")
    partial = _JoinedStudy(dict(list(setup.attrs().items())[:2]))  # a creator that died half way
    with pytest.raises(st.StudyMismatchError, match="objective: None, not 'angle'"):
        st._agree(partial, setup, "sqlite:///x.db", wait=0.2)


def test_two_processes_share_one_sqlite_study(tmp_path):
    db = tmp_path / "shared.db"
    cmd = [sys.executable, "-m", "ur_surface.cli", "tune", *SHORT, "--estimator", "rgd",
           "--param", "gamma=10:1000:log", "--scenario", "fast", "--trials", "6",
           "--jobs", "1", "--storage", f"sqlite:///{db}", "--study", "shared"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    first = subprocess.Popen([*cmd, "--out", str(tmp_path / "a")], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env)
    second = subprocess.Popen([*cmd, "--out", str(tmp_path / "b")], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env)
    outs = [p.communicate(timeout=600) for p in (first, second)]
    assert [p.returncode for p in (first, second)] == [0, 0], outs
    trials = _study(db, "shared").trials
    assert 6 <= len(trials) <= 7  # each stops asking at 6 (two may ask the last at once)
    assert len({t.number for t in trials}) == len(trials)
    ran = [int(o.split("this process ran ")[1].split()[0]) for o, _ in outs]
    assert all(n >= 1 for n in ran) and sum(ran) == len(trials), (ran, outs)
    # the trials ran in the two processes' worker pools: two parent processes, each its own
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in trials), outs
    # both wrote the same best (the study's, not their own)
    assert (yaml.safe_load((tmp_path / "a" / "best.yaml").read_text())
            == yaml.safe_load((tmp_path / "b" / "best.yaml").read_text()))


def test_same_seed_same_trials_with_one_job(tmp_path):
    def run(name: str) -> list[float]:
        db = tmp_path / f"{name}.db"
        assert main(["tune", *SHORT, "--estimator", "rgd-n", "--param", "gamma=0.1:100:log",
                     "--scenario", "fast", "--trials", "3", "--jobs", "1", "--seed", "7",
                     "--storage", f"sqlite:///{db}", "--study", "d",
                     "--out", str(tmp_path / name)]) == 0
        return [(t.params["gamma"], t.value) for t in _study(db, "d").trials]

    assert run("x") == run("y")


@pytest.mark.parametrize("argv, message", [
    (["--param", "gamma=1"], "--param"),
    (["--param", "nope=1:2"], "nope"),
    (["--param", "gamma=-5:2"], "gamma"),
    (["--param", "gamma=1:2", "--trials", "0"], "at least 1"),
])
def test_bad_input_exits_2_before_anything_runs(argv, message, capsys):
    assert main(["tune", *SHORT, "--estimator", "rgd", *argv]) == 2
    assert message in capsys.readouterr().err


def test_joining_a_study_with_other_settings_is_refused(tmp_path, capsys):
    db = f"sqlite:///{tmp_path / 'j.db'}"
    base = ["tune", *SHORT, "--estimator", "rgd", "--trials", "1", "--jobs", "1",
            "--storage", db, "--study", "j", "--scenario", "fast", "--out", str(tmp_path)]
    assert main([*base, "--param", "gamma=10:100:log"]) == 0
    assert main([*base, "--param", "gamma=1:5:log"]) == 2
    assert "other settings" in capsys.readouterr().err


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_the_study_cleanly(sig, code, tmp_path):
    db = tmp_path / "i.db"
    cmd = [sys.executable, "-m", "ur_surface.cli", "tune", "--config", CONFIG, "--duration",
           "20", "--no-reference", "--estimator", "rgd", "--param", "gamma=10:1000:log",
           "--trials", "3", "--jobs", "1", "--storage", f"sqlite:///{db}", "--study", "i",
           "--out", str(tmp_path)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # until the first trial is running
        time.sleep(0.5)
        try:
            if any(t.state == optuna.trial.TrialState.RUNNING for t in _study(db, "i").trials):
                break
        except KeyError:  # the study is not created yet
            pass
    time.sleep(2.0)  # inside the simulation
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert ("interrupted" if code == 130 else "terminated") in err.splitlines()[-1]
    trials = _study(db, "i").trials
    assert trials and all(t.state != optuna.trial.TrialState.RUNNING for t in trials)
    assert trials[-1].user_attrs.get("fault") == "interrupted"
