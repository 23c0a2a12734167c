"""The paper reproduction's figures say what they show: every axis labelled with its unit, legends naming
the paper's and the matched DOB-SMC beside IRL, start markers, the actuator limits, steady-state insets, the
applied disturbance beside the learned worst case, and a caption per figure. Checked on the figure objects
(synthetic runs: the drawing, not the numbers)."""

import matplotlib.figure
import numpy as np
import pytest

from stackelberg_irl.experiments.paper_figures import CAPTIONS, LABELS, paper_figures

LIMITS = (20.0, 20.0, 10.0)


def synthetic_runs(n=4001, dt=0.025):
    t = np.arange(n) * dt
    trajs = {}
    for k, name in enumerate(("irl", "dob-smc-paper", "dob-smc")):
        wave = np.stack([np.sin(t + k), np.cos(t + k), 0.1 * np.sin(2 * t)], axis=1)
        trajs[name] = {
            "t": t,
            "eta": 5 * wave,
            "eta_ref": 5 * np.stack([np.sin(t), np.cos(t), 0 * t], axis=1),
            "e": wave * np.exp(-t)[:, None],
            "theta": 0.1 * wave,
            "tau": 15 * wave,
            "tau_env": 3 * wave,
        }
    W = np.outer(1 - np.exp(-t), np.arange(1, 7))
    history = {"t": t, "W1c": -W, "W1a": -W, "W2c": W, "W2a": W, "Wf_norm": np.sqrt(t), "pi_rd": 2 * np.ones((n, 3))}
    return trajs, history


@pytest.fixture
def drawn(tmp_path, monkeypatch):
    figures = {}
    save = matplotlib.figure.Figure.savefig

    def keep(fig, path, *args, **kwargs):
        fig.canvas.draw()
        figures[path.name] = fig
        return save(fig, path, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    trajs, history = synthetic_runs()
    paths = paper_figures(trajs, history, tmp_path, limits=LIMITS)
    assert [p.name for p in paths] == list(CAPTIONS) and all(p.stat().st_size > 0 for p in paths)
    return figures


def main_axes(fig):
    return [ax for ax in fig.axes if ax.get_label() != "inset_axes" and ax.get_position().width > 0.2]


def legend_texts(fig):
    return {t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()}


def test_every_axis_is_labelled_with_its_unit(drawn):
    for name, fig in drawn.items():
        axes = main_axes(fig)
        bottom = min(ax.get_position().y0 for ax in axes)  # panels sharing x are labelled on the bottom row
        for ax in axes:
            if ax.get_position().y0 == bottom:
                assert "(" in ax.get_xlabel() and ")" in ax.get_xlabel(), (name, ax.get_xlabel())
            assert "(" in ax.get_ylabel() and ")" in ax.get_ylabel(), (name, ax.get_ylabel())
        assert legend_texts(fig), f"{name} has no legend"


def test_the_paper_and_the_matched_dob_smc_are_both_shown(drawn):
    for name in ("fig2_trajectories.png", "fig3_errors.png"):
        assert {LABELS["irl"], LABELS["dob-smc-paper"], LABELS["dob-smc"]} <= legend_texts(drawn[name])
    assert {f"{LABELS[n]}, applied" for n in LABELS} <= legend_texts(drawn["fig6_inputs.png"])


def test_paths_start_at_markers(drawn):
    (ax,) = main_axes(drawn["fig2_trajectories.png"])
    markers = [line for line in ax.get_lines() if line.get_marker() in ("o", "x") and len(line.get_xdata()) == 1]
    assert len(markers) == 4  # the reference's start and each controller's
    trajs, _ = synthetic_runs()
    starts = {(float(m.get_xdata()[0]), float(m.get_ydata()[0])) for m in markers}
    assert (float(trajs["irl"]["eta"][0, 0]), float(trajs["irl"]["eta"][0, 1])) in starts


def test_the_forces_are_drawn_with_the_limits_and_the_disturbance_applied(drawn):
    fig = drawn["fig6_inputs.png"]
    texts = legend_texts(fig)
    assert "disturbance applied, tau_env" in texts and "IRL follower pi_rd (learned worst case)" in texts
    for ax, limit in zip(main_axes(fig), LIMITS):
        flat = {float(line.get_ydata()[0]) for line in ax.get_lines() if np.ptp(line.get_ydata()) == 0}
        assert {limit, -limit} <= flat


def test_the_errors_have_a_steady_state_inset_and_the_weights_name_their_terms(drawn):
    fig = drawn["fig3_errors.png"]
    insets = [child for ax in fig.axes for child in ax.child_axes]
    assert len(insets) == 6
    assert all(min(line.get_xdata()[0] for line in inset.get_lines()) >= 30.0 for inset in insets)
    weights = legend_texts(drawn["fig4_weights.png"])
    assert {"θu²", "θu·θv", "θr²"} <= weights
    titles = [ax.get_title() for ax in drawn["fig4_weights.png"].axes]
    assert all("actor = critic" in title for title in titles)  # identical histories: said, not drawn twice


def test_every_figure_has_a_caption():
    assert set(CAPTIONS) == {
        "fig2_trajectories.png",
        "fig3_errors.png",
        "fig4_weights.png",
        "fig5_identifier.png",
        "fig6_inputs.png",
    }
    assert all(len(c) > 60 for c in CAPTIONS.values())
