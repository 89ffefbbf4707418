"""ur_surface.report figures: names per run, what each shows, legends off the curves."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.report.synthetic import _synthetic
from ur_surface import report
from ur_surface.report import figures, plotting
from ur_surface.report.errors import angular_error
from ur_surface.report.logs import LoadedLog

SIM_CONFIG = {
    "estimator": {"rgd": {"gamma": 250.0}, "rgd_re": {"gamma": 1.0e6, "a": 5.0}},
    "controller": {"desired_force": 10.0},
    "robot": {"lookahead_time": 0.1},
    "limits": {"max_tilt": 0.6},
    "plate": {"amplitude": 0.2617993877991494, "frequency": 0.0796},
}


def _run(stem="paper_rgd", label="rgd", config=None, sim=True, **kw):
    log = _synthetic(label=label, config=SIM_CONFIG if config is None else config,
                     path=Path(f"/logs/{stem}.npz"), **kw)
    if sim:
        log = LoadedLog(ticks=log.ticks, label=log.label, follow_phase=log.follow_phase,
                        meta={"world": "ur_surface_sim.experiment"}, path=log.path,
                        config=log.config)
    return report.run_errors(log)


@pytest.fixture
def drawn(monkeypatch):
    """The figures as they are saved: {file name: matplotlib figure}."""
    figs = {}
    save = plotting.save

    def keep(fig, path):
        fig.canvas.draw()
        figs[Path(path).name] = fig
        return save(fig, path)

    monkeypatch.setattr(plotting, "save", keep)
    return figs


def test_figures_are_named_after_the_run_and_never_overwrite_another(tmp_path):
    # before: fixed names (fig6_angular_error.png) next to the log: two runs overwrote
    a = report.write_figures([_run("run_a")], tmp_path)
    b = report.write_figures([_run("run_b")], tmp_path)
    assert [p.name for p in a] == [
        "run_a_fig4_path_3d.png", "run_a_fig5_path_in_plane.png", "run_a_fig6_angular_error.png",
        "run_a_fig7_position_error.png", "run_a_normal_force.png", "run_a_tool_tilt.png",
        "run_a_estimate_motion.png"]
    assert not set(a) & set(b) and len(list(tmp_path.glob("*.png"))) == 14
    for p in a:
        assert p.stat().st_size > 5000 and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    both = report.write_figures([_run("paper_ial", "ial"), _run("paper_rgd")], tmp_path)
    assert both[0].name == "paper_ial+rgd_fig4_path_3d.png"


def test_without_truth_there_is_no_fig6_but_everything_else(tmp_path):
    paths = report.write_figures([_run("fake5", with_truth=False, sim=False)], tmp_path)
    names = [p.name for p in paths]
    assert "fake5_fig6_angular_error.png" not in names
    assert {"fake5_fig4_path_3d.png", "fake5_fig7_position_error.png", "fake5_normal_force.png",
            "fake5_tool_tilt.png", "fake5_estimate_motion.png"} <= set(names)


def test_titles_say_the_window_actually_drawn(tmp_path, drawn):
    # before: "first 10 s" on a 4 s run
    report.write_figures([_run(n_follow=2000)], tmp_path)  # 4 s of following
    title = drawn["paper_rgd_fig4_path_3d.png"].axes[0].get_title()
    assert "all 4.0 s of following" in title and "first 10 s" not in title
    assert figures.window_text([_run(n_follow=10000)], 10.0) == "first 10 s of following"


def test_fig4_has_one_scale_on_all_axes(tmp_path, drawn):
    # before: z stretched (the press depth looked 3-17x its size)
    report.write_figures([_run(out_of_plane_mm=3.0)], tmp_path)
    ax = drawn["paper_rgd_fig4_path_3d.png"].axes[0]
    spans = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
    box = np.array(ax.get_box_aspect())
    np.testing.assert_allclose(box / box[0], spans / spans[0], rtol=1e-6)


def test_desired_path_is_drawn_at_the_contact_and_differs_only_in_plane():
    run = _run(out_of_plane_mm=7.0)
    lifted = figures.desired_on_surface(run)
    e = run.tcp_position_base - lifted
    np.testing.assert_allclose(e @ run.plane_normal_base, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(e, axis=1) * 1e3, run.position_error_mm,
                               atol=1e-9)


def test_markers_and_means_are_in_the_legends_and_legends_off_the_axes(tmp_path, drawn):
    report.write_figures([_run("paper_ial", "ial"), _run("paper_rgd")], tmp_path)
    labels = [t.get_text() for t in drawn["paper_ial+rgd_fig4_path_3d.png"].axes[0]
              .get_legend().get_texts()]
    assert "start of following" in labels and any(t.startswith("position at") for t in labels)
    for name, fig in drawn.items():
        for ax in fig.axes:
            leg = ax.get_legend()
            if leg is None:
                continue
            box, lbox = ax.get_window_extent(), leg.get_window_extent()
            assert lbox.x0 >= box.x1 - 1.0, f"{name}: the legend covers the axes"
    fig6 = [t.get_text() for t in drawn["paper_ial+rgd_fig6_angular_error.png"].axes[0]
            .get_legend().get_texts()]
    assert any("mean" in t and t.startswith("RGD") for t in fig6)


def test_fig6_shows_the_no_adaptation_reference(tmp_path, drawn):
    run = _run()
    ref = figures.no_adaptation_deg(run)
    n0 = np.tile(run.initial_normal_base, (run.t.size, 1))
    np.testing.assert_allclose(ref, np.degrees(angular_error(n0, run.normal_true_base)))
    report.write_figures([run], tmp_path)
    ax = drawn["paper_rgd_fig6_angular_error.png"].axes[0]
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("no adaptation") and f"{np.mean(ref):.2f}°" in t for t in texts)


def test_subtitle_gives_path_speed_plate_motion_and_gains():
    sub = plotting.subtitle([_run("paper_rgd"), _run("paper_rgd-re", "rgd-re")])
    assert "path speed 15.7 mm/s" in sub
    assert "plate tilting ±15.0° at 0.080 Hz" in sub
    assert "RGD \u03b3 = 250" in sub and "RGD-RE \u03b3 = 1e+06, a = 5" in sub
    assert "feed-forward off" in sub
    real = plotting.subtitle([_run("fake5", sim=False, with_truth=False)])
    assert "plate" not in real and "surface motion unknown" in real


def test_subtitle_shows_the_estimators_switches_not_its_automatic_values():
    # fixed_part decides bias_speed and payload_rate when they are null: the figure must say
    # which (a bool was dropped as a non-number before)
    cfg = {**SIM_CONFIG, "estimator": {"fusion": {
        "gamma": 20.0, "bias_speed": None, "payload_rate": None, "fixed_part": True}}}
    sub = plotting.subtitle([_run("x_fusion", "fusion", config=cfg)])
    assert "FUSION \u03b3 = 20, fixed_part = true" in sub
    assert "bias_speed" not in sub and "payload_rate" not in sub


def test_servo_lag_share_annotated_where_feed_forward_is_off():
    off = _run()
    note = figures._lag_note([off])
    assert note is not None and "feed-forward off" in note and "1.57 mm" in note
    assert "RGD: along-path lag" in note
    on = _run(config={**SIM_CONFIG, "controller": {"desired_force": 10.0,
                                                   "feedforward_time": 0.1}})
    assert on.config.feedforward_time == 0.1
    assert figures._lag_note([on]) is None


def test_fig6_marks_an_estimate_that_barely_moved():
    import dataclasses

    run = _run()
    ref = figures.no_adaptation_deg(run)
    still = dataclasses.replace(run, angular_error_deg=ref + 0.1)
    assert "no adaptation (within 0.10°)" in figures._barely_moved(still)
    moved = dataclasses.replace(run, angular_error_deg=np.abs(ref - 3.0))
    assert figures._barely_moved(moved) == ""


def test_every_run_has_a_colour_of_its_own():
    runs = [_run("a_rgd"), _run("b_rgd"), _run("x_rgd-re", "rgd-re"), _run("x_fusion", "fusion"),
            _run("x_rgd-n", "rgd-n"), _run("x_ial", "ial"), _run("x_new", "my-estimator")]
    from matplotlib.colors import to_rgb

    styles = [plotting.style(r, runs) for r in runs]
    looks = [(to_rgb(st["color"]), str(st["ls"])) for st in styles]
    assert len(set(looks)) == len(looks)
    colours = [to_rgb(st["color"]) for st in styles[1:]]  # one log per estimator from here
    assert len(set(colours)) == len(colours)
    # the same estimator keeps its colour whichever runs a figure shows
    assert plotting.style(runs[3], runs[3:])["color"] == plotting.style(runs[3], runs)["color"]


def test_a_null_feed_forward_time_is_the_default_lead_not_off():
    from ur_surface.feedforward import servo_lag_time

    cfg = {**SIM_CONFIG, "robot": {"lookahead_time": 0.1, "gain": 300.0},
           "controller": {"desired_force": 10.0, "feedforward_time": None}}
    run = _run(config=cfg)
    assert run.config.feedforward_time == servo_lag_time(0.1, 300.0)
    assert figures._lag_note([run]) is None
    assert "feed-forward off" not in plotting.subtitle([run])
    old = _run(config={**SIM_CONFIG, "controller": {"desired_force": 10.0}})
    assert old.config.feedforward_time == 0.0  # logs from before the feed-forward: no lead
