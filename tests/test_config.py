"""ur_surface.config: config/paper.yaml (Tables I, II, Sec. V), --set overrides, validation errors.

Every error is a ConfigError naming the source (file or --set), the dotted key and what was
expected; `ur-surface run` turns one into exit status 2 with a one-line message.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from ur_surface import cli
from ur_surface.config import (
    Config,
    ConfigError,
    dump_commented_yaml,
    dump_yaml,
    load_config,
    parse_config,
    to_dict,
)

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config" / "paper.yaml"


@pytest.fixture(scope="module")
def paper() -> Config:
    return load_config(PAPER)


def write_config(tmp_path: Path, text: str, name: str = "cell.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def load_error(path: Path | None, overrides: list[str] = ()) -> ConfigError:  # type: ignore[assignment]
    with pytest.raises(ConfigError) as info:
        load_config(path, overrides)
    return info.value


# --- the paper's values ---------------------------------------------------------------------


def test_table_i_estimator_gains(paper: Config) -> None:
    est = paper.estimator
    assert est.name == "rgd"
    assert (est.ial.gamma, est.ial.beta) == (1.0, 0.8)
    assert est.rgd.gamma == 250.0
    assert (est.rgd_re.gamma, est.rgd_re.a) == (1.0e6, 5.0)
    assert est.params() == {"gamma": 250.0}


def test_table_ii_controller_gains(paper: Config) -> None:
    p, o = paper.controller.position, paper.controller.orientation
    assert (p.k_free, p.k_contact, p.d_free, p.d_contact, p.m_free, p.m_contact) == (
        270.0, 0.0, 500.0, 225.0, 2.5, 2.5
    )
    assert (o.k_free, o.k_contact, o.d_free, o.d_contact, o.m_free, o.m_contact) == (
        50.0, 50.0, 150.0, 100.0, 0.25, 0.25
    )


def test_experiment_values(paper: Config) -> None:
    """Sec. V: 50 mm circle at 0.05 Hz for 60 s; plate sinusoid pi/12 rad at 1/(4 pi) Hz."""
    circle = paper.task.path.circle
    assert paper.task.path.kind == "circle"
    assert (circle.radius, circle.frequency) == (0.05, 0.05)
    assert paper.task.follow_duration == 60.0
    assert paper.plate.amplitude == pytest.approx(math.pi / 12, rel=1e-12)
    assert paper.plate.frequency == pytest.approx(1.0 / (4.0 * math.pi), rel=1e-12)
    assert paper.controller.desired_force > paper.task.contact_force_threshold > 0.0
    r = paper.robot
    assert (r.frequency, r.lookahead_time, r.gain) == (500, 0.1, 300.0)
    s = r.servo_settings()
    assert (s.period, s.lookahead_time, s.gain) == (0.002, 0.1, 300.0)


def _leaf_lines(text: str) -> list[tuple[int, str, str, str]]:
    """(line number, key, value text, comment incl. continuation lines) of every leaf value."""
    lines = text.splitlines()
    out: list[tuple[int, str, str, str]] = []
    leaf = re.compile(r"^(\s*)([\w-]+):\s*([^#]*?)\s*(?:#\s*(.*))?$")
    for i, line in enumerate(lines):
        m = leaf.match(line)
        if m is None or not m.group(3):
            continue  # comment, blank, or a section header
        comment = m.group(4) or ""
        indent = len(m.group(1))
        j = i + 1
        while j < len(lines) and re.match(rf"^\s{{{indent + 1},}}#", lines[j]):
            comment += " " + lines[j].strip().lstrip("#").strip()
            j += 1
        out.append((i + 1, m.group(2), m.group(3), comment))
    return out


def test_paper_yaml_has_every_value_commented_with_unit_and_frame() -> None:
    """Each leaf has a comment; numbers carry a [unit]; vectors of lengths or angles a frame."""
    frames = ("base", "tcp", "flange", "tool", "frame", "world")
    leaves = _leaf_lines(PAPER.read_text())
    assert len(leaves) > 50
    problems = []
    for lineno, key, text, comment in leaves:
        value = yaml.safe_load(text)
        where = f"config/paper.yaml:{lineno} {key}"
        if not comment:
            problems.append(f"{where}: no comment")
            continue
        numbers = [value] if not isinstance(value, list) else value
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in numbers)
        unit = re.match(r"^\[([^\]]+)\]", comment)
        if numeric and unit is None:
            problems.append(f"{where}: no [unit] at the start of the comment")
        spatial = unit is not None and re.search(r"\b(m|rad)\b", unit[1]) is not None
        framed = any(f in comment.lower() for f in frames)
        if numeric and isinstance(value, list) and spatial and not framed:
            problems.append(f"{where}: a vector without its frame: {comment!r}")
    assert not problems, "\n".join(problems)


def test_comment_checker_catches_a_missing_unit_and_frame() -> None:
    leaves = _leaf_lines("a:\n  b: 3   # no unit\n  c: [1, 2]  # [m] no word for it\n")
    assert [(k, c) for _, k, _, c in leaves] == [("b", "no unit"), ("c", "[m] no word for it")]


def test_paper_yaml_keys_are_all_known_and_round_trip(paper: Config) -> None:
    assert parse_config(yaml.safe_load(dump_yaml(paper))) == dataclasses.replace(paper)
    # the commented dump of every default reads back to the defaults
    assert parse_config(yaml.safe_load(dump_commented_yaml(Config()))) == Config()


def test_no_file_means_defaults() -> None:
    assert load_config(None) == Config()


# --- overrides ------------------------------------------------------------------------------


def test_set_per_estimator_table(paper: Config) -> None:
    cfg = load_config(PAPER, ["estimator.rgd.gamma=300", "estimator.rgd-re.a=2.5"])
    assert cfg.estimator.rgd.gamma == 300.0
    assert cfg.estimator.rgd_re == dataclasses.replace(paper.estimator.rgd_re, a=2.5)
    assert cfg.estimator.ial == paper.estimator.ial


def test_set_shorthand_targets_the_selected_estimator() -> None:
    """``--set estimator.gamma=300`` sets the gamma of the estimator the run uses."""
    cfg = load_config(PAPER, ["estimator.gamma=300"])
    assert cfg.estimator.rgd.gamma == 300.0
    assert cfg.estimator.params() == {"gamma": 300.0}
    cfg = load_config(PAPER, ["estimator.gamma=2", "estimator.beta=0.5"], estimator="ial")
    assert cfg.estimator.name == "ial"
    assert cfg.estimator.params() == {"gamma": 2.0, "beta": 0.5}
    assert cfg.estimator.rgd.gamma == 250.0  # the others keep Table I
    # the name may come from another --set, in any order
    cfg = load_config(PAPER, ["estimator.a=3", "estimator.name=rgd-re"])
    assert cfg.estimator.params() == {"gamma": 1.0e6, "a": 3.0}


def test_set_shorthand_for_a_parameter_the_estimator_lacks() -> None:
    err = load_error(PAPER, ["estimator.beta=0.5"])
    assert err.source == "--set estimator.beta"
    assert "'rgd' has no parameter 'beta'" in str(err) and "gamma" in str(err)
    for name in ("rgdd", "[1, 2]"):  # no estimator to resolve it against
        err = load_error(PAPER, [f"estimator.name={name}", "estimator.gamma=1"])
        assert err.key == "estimator.name" and "expected one of 'ial', 'rgd'" in err.message


def test_set_values_are_yaml_and_validated() -> None:
    cfg = load_config(PAPER, ["task.start_pose_base=[0.4, 0.1, 0.3, 3.14159, 0, 0]",
                              "sim.paced=true", "robot.frequency=125"])
    assert cfg.task.start_pose_base == (0.4, 0.1, 0.3, 3.14159, 0.0, 0.0)
    assert cfg.sim.paced is True
    assert cfg.robot.servo_settings().period == pytest.approx(0.008)
    err = load_error(PAPER, ["robot.lookahead_time=0.5"])
    assert str(err) == "--set robot.lookahead_time: expected a value <= 0.2 s, got 0.5"
    for bad, match in (
        ("robot.gain", "expected key.path=value"),
        ("robot.gian=300", r"robot\.gian: unknown key \(did you mean 'gain'\?\)"),
        ("robot.gain=[1, 2", "not YAML"),
        ("estimator.rgd.gamma=fast", "expected a number, got 'fast'"),
    ):
        with pytest.raises(ConfigError, match=match):
            load_config(PAPER, [bad])


# --- validation errors: file, key, expectation ----------------------------------------------


def test_unknown_key_names_file_key_and_choices(tmp_path: Path) -> None:
    path = write_config(tmp_path, "robot:\n  lookahed_time: 0.1\n")
    err = load_error(path)
    assert (err.source, err.key) == (str(path), "robot.lookahed_time")
    msg = str(err)
    assert msg.startswith(f"{path}: robot.lookahed_time: unknown key")
    assert "did you mean 'lookahead_time'" in msg and "expected one of:" in msg
    err = load_error(write_config(tmp_path, "contoller: {}\n"))
    assert err.key == "contoller" and "did you mean 'controller'" in str(err)


def test_an_unknown_key_with_a_line_break_still_gives_one_line(tmp_path: Path) -> None:
    path = write_config(tmp_path, "controller:\n  ? '\n\n    x\t'\n  : null\n")
    err = load_error(path)
    assert err.key == "controller.\nx\t"  # as the file has it (YAML folds the line breaks)
    assert str(err).startswith(f"{path}: controller.\\nx\\t: unknown key; expected one of:")
    assert str(err).isprintable()


@pytest.mark.parametrize(
    ("text", "key", "expected"),
    [
        ("robot: {gain: high}", "robot.gain", "expected a number, got 'high'"),
        ("robot: {frequency: true}", "robot.frequency", "expected one of 500, 125"),
        ("robot: {tcp_offset_flange: [0, 0, 0.1]}", "robot.tcp_offset_flange",
         "expected a list of 6 numbers, got 3"),
        ("robot: {tcp_offset_flange: [0, 0, x, 0, 0, 0]}", "robot.tcp_offset_flange[2]",
         "expected a number"),
        ("robot: 5", "robot", "expected a mapping"),
        ("sim: {paced: 1}", "sim.paced", "expected true or false"),
        ("task: {contact_confirm_ticks: 2.5}", "task.contact_confirm_ticks",
         "expected an integer"),
        ("estimator: {name: rgdd}", "estimator.name", "expected one of 'ial', 'rgd'"),
        ("estimator: {rgd: {gamma: .nan}}", "estimator.rgd.gamma", "expected a finite number"),
        ("task: {path: {kind: spiral}}", "task.path.kind", "expected one of 'circle', 'csv'"),
    ],
)
def test_wrong_types(tmp_path: Path, text: str, key: str, expected: str) -> None:
    path = write_config(tmp_path, text + "\n")
    err = load_error(path)
    assert err.source == str(path)
    assert err.key == key
    assert expected in err.message


@pytest.mark.parametrize(
    ("key", "ok", "bad", "expected"),
    [
        ("robot.lookahead_time", [0.03, 0.2], [0.029, 0.21, -0.1], ["0.03 s", "0.2 s", "0.03 s"]),
        ("robot.gain", [100, 2000], [99, 2001], [">= 100.0", "<= 2000.0"]),
        ("robot.frequency", [500, 125], [250, 0], ["one of 500, 125"] * 2),
        ("robot.watchdog_min_frequency", [1, 500], [0.5, 501], [">= 1.0 Hz", "<= 500.0 Hz"]),
        ("task.path.circle.frequency", [0.01, 5.0], [0.0, -0.05, 6.0],
         ["> 0.0 Hz", "> 0.0 Hz", "<= 5.0 Hz"]),
        ("task.path.circle.radius", [0.001, 1.0], [0.0, 1.5], ["> 0.0 m", "<= 1.0 m"]),
        ("plate.frequency", [0.0, 2.0], [-0.1, 2.5], [">= 0.0 Hz", "<= 2.0 Hz"]),
        ("controller.desired_force", [5.0], [0.0, -10.0], ["> 0.0 N"] * 2),
    ],
)
def test_ranges(key: str, ok: list, bad: list, expected: list[str]) -> None:
    for value in ok:
        cfg = load_config(PAPER, [f"{key}={value}"])
        node = cfg
        for part in key.split("."):
            node = getattr(node, part)
        assert node == value
    for value, text in zip(bad, expected, strict=True):
        err = load_error(PAPER, [f"{key}={value}"])
        assert err.key == key
        assert text in err.message, err.message
        got = re.search(r"got (\S+)$", err.message)
        assert got is not None and yaml.safe_load(got[1]) == value


@pytest.mark.parametrize("section", ["position", "orientation"])
@pytest.mark.parametrize(
    ("gain", "value", "expected"),
    [
        ("m_free", 0.0, "M = m_free (I - n n^T) + m_contact n n^T must be positive definite"),
        ("m_contact", 0.0, "M = m_free (I - n n^T) + m_contact n n^T must be positive definite"),
        ("d_free", 0.0, "D = d_free (I - n n^T) + d_contact n n^T must be positive definite"),
        ("d_contact", 0.0, "D = d_free (I - n n^T) + d_contact n n^T must be positive definite"),
        ("m_free", -1.0, "expected a value >= 0.0"),
        ("d_contact", -1.0, "expected a value >= 0.0"),
    ],
)
def test_positive_definite_m_and_d(
    tmp_path: Path, section: str, gain: str, value: float, expected: str
) -> None:
    path = write_config(tmp_path, f"controller:\n  {section}:\n    {gain}: {value}\n")
    err = load_error(path)
    assert err.source == str(path)
    assert err.key.startswith(f"controller.{section}")
    assert expected in err.message
    # K may be zero (pure force control along the normal, Table II)
    cfg = load_config(write_config(tmp_path, f"controller:\n  {section}:\n    k_free: 0\n"))
    assert getattr(cfg.controller, section).k_free == 0.0


def test_cross_field_checks(tmp_path: Path) -> None:
    err = load_error(PAPER, ["task.contact_force_threshold=10"])
    assert err.key == "task.contact_force_threshold"
    assert "less than controller.desired_force" in err.message
    err = load_error(PAPER, ["controller.dt_clamp=[1.5, 2.0]"])
    assert err.key == "controller.dt_clamp" and "lo <= 1 <= hi" in err.message
    err = load_error(PAPER, ["task.path.kind=csv"])
    assert err.key == "task.path.csv.file" and "expected a file name" in err.message


@pytest.mark.parametrize(
    ("override", "key", "expected"),
    [
        ("sim.ft.bias=[1, 2]", "sim.ft.bias", "expected a list of 6 numbers, got 2"),
        ("sim.surface.pose=[0, 0, 0]", "sim.surface.pose", "expected a list of 6 numbers"),
        ("sim.surface.carried_by=nobody", "sim.surface.carried_by",
         "expected null or one of ['follower', 'plate']"),
        ("sim.surface.kind=cone", "sim.surface.kind", "expected one of 'plane', 'sphere'"),
        ("sim.plant.q_max=[0, 0, 0, 0, 0, -7]", "sim.plant.q_min", "q_min[5] < q_max[5]"),
        ("sim.plant.qd_max=[1, 1, 1, 1, 1, 0]", "sim.plant.qd_max", "positive joint speed"),
        ("sim.plant.q_min=[1, 1, 1, 1, 1, 1]", "sim.robots", "q_init[1] of 'follower'"),
        ("sim.contact.stiffness=0", "sim.contact.stiffness", "expected a value >= 1.0 N/m"),
    ],
)
def test_sim_section_is_checked_before_the_world_is_built(
    override: str, key: str, expected: str
) -> None:
    """A bad simulated cell is a config error (exit 2), not a traceback when --mock connects."""
    err = load_error(PAPER, [override])
    assert err.source == f"--set {override.split('=')[0]}"
    assert err.key == key and expected in err.message, str(err)


def test_csv_path_file_is_resolved_against_the_config(tmp_path: Path) -> None:
    (tmp_path / "paths").mkdir()
    (tmp_path / "paths" / "p.csv").write_text("0,0,0,0,0,0,0\n1,0.01,0,0,0,0,0\n")
    path = write_config(tmp_path, "task:\n  path:\n    kind: csv\n    csv: {file: paths/p.csv}\n")
    cfg = load_config(path)
    assert Path(cfg.task.path.csv.file) == (tmp_path / "paths" / "p.csv").resolve()
    err = load_error(path, ["task.path.csv.file=missing.csv"])
    assert err.key == "task.path.csv.file" and "no such file" in err.message


def test_file_level_errors(tmp_path: Path) -> None:
    err = load_error(tmp_path / "nope.yaml")
    assert "cannot read the file" in str(err)
    err = load_error(write_config(tmp_path, "robot:\n  gain: [1, 2\n"))
    assert re.search(r"not valid YAML at line \d+, column \d+", str(err))
    err = load_error(write_config(tmp_path, "- 1\n- 2\n"))
    assert "expected a mapping of sections" in str(err)
    assert load_config(write_config(tmp_path, "# nothing\n")) == Config()


def test_dashes_and_underscores_are_the_same_key(tmp_path: Path) -> None:
    text = "estimator:\n  rgd_re: {a: 2}\n  rgd-n: {v-min: 0.01}\n"
    cfg = load_config(write_config(tmp_path, text))
    assert cfg.estimator.rgd_re.a == 2.0
    assert cfg.estimator.rgd_n.v_min == 0.01


def test_config_is_frozen(paper: Config) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.robot.gain = 1000.0  # type: ignore[misc]
    assert np.isclose(to_dict(paper)["robot"]["gain"], 300.0)


# --- the command line: bad config -> exit 2, one line, nothing connected --------------------


def test_run_with_bad_config_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    path = write_config(tmp_path, "robot:\n  lookahead_time: 0.5\n")
    code = cli.main(["run", "--config", str(path), "--mock", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip() == (
        f"ur-surface run: {path}: robot.lookahead_time: expected a value <= 0.2 s, got 0.5"
    )
    assert "Traceback" not in err and "connecting" not in err
    code = cli.main(["run", "--config", str(PAPER), "--mock", "--set", "estimator.gama=1"])
    err = capsys.readouterr().err
    assert code == 2 and "estimator.gama" in err and len(err.strip().splitlines()) == 1
