"""The figures: axes that fit the runs they show, diverged runs named and cut where they leave the axis, a
legend beside the data, titles with units, and one unit style ("[unit]") on every axis."""

from __future__ import annotations

import re

import numpy as np
import pytest

import pm_axis
from pm_axis.analysis import Finding

pytest.importorskip("matplotlib")

UNIT_STYLE = re.compile(r" / [A-Za-z%]|\((mm|bar|N|kg|s|m|Pa|kW|%)\)$")


def _labels(fig) -> list[str]:
    out = []
    for ax in fig.axes:
        out += [ax.get_xlabel(), ax.get_ylabel(), getattr(ax, "get_zlabel", lambda: "")()]
    return [t for t in out if t]


def _finding(monkeypatch) -> tuple[Finding, list]:
    from pm_axis import plots

    rig = pm_axis.Scenario.builtin("rig")
    runs = {"M = 15": pm_axis.simulate(rig), "M = 8": pm_axis.simulate(rig.replace(controller={"horizon": 8}))}
    assert pm_axis.simulation.divergence(runs["M = 8"].metrics)
    figs: list = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figs.append(fig) or path)
    f = Finding(title="Prediction horizon", paper="M = 15 works", runs=runs, verdict="")
    plots.finding_figure(f, "unused.png")
    return f, figs


def test_a_finding_figure_fits_its_axis_to_the_runs_that_did_not_diverge(monkeypatch):
    f, figs = _finding(monkeypatch)
    (fig,) = figs
    ax = fig.axes[0]
    ok = float(np.max(np.abs(f.runs["M = 15"].ex_mm)))
    lo, hi = ax.get_ylim()
    assert hi == pytest.approx(1.1 * ok) and lo == pytest.approx(-1.1 * ok)  # not a fixed +-20 mm
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("M = 8: diverged") for t in texts), texts
    assert not any("max diverged" in t for t in texts), texts
    # the diverged run stops where it leaves the axis: no wall of clipped square waves
    diverged = next(line for line in ax.get_lines() if line.get_label().startswith("M = 8"))
    assert np.all(np.abs(diverged.get_ydata()) <= hi)
    assert len(diverged.get_xdata()) < len(f.runs["M = 8"].t)
    # the legend sits beside the axes, not on the data
    assert ax.get_legend().get_bbox_to_anchor().x0 >= ax.get_window_extent().x1 - 1
    assert not [t for t in _labels(fig) if UNIT_STYLE.search(t)]
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_the_campaign_heatmap_has_a_title_with_the_metric_and_its_unit():
    pd = pytest.importorskip("pandas")
    import matplotlib.pyplot as plt

    from pm_axis.plots_campaign import heatmap

    worst = pd.DataFrame([[1.0, 2.0], [float("inf"), 0.5]], index=[0.7, 1.3], columns=[20.0, 45.0])
    fig = heatmap(worst, "plant.mass", "plant.valve.sonic_conductance", "max_abs_ex_mm")
    title = fig.axes[0].get_title()
    assert "max |e_x| [mm]" in title and "plant.mass" in title, title
    plt.close(fig)


def test_the_lukes_figure_uses_the_unit_style_of_the_others():
    import matplotlib.pyplot as plt

    from pm_axis.figures_lukes import plot_feedback_law

    fig = plot_feedback_law()
    labels = _labels(fig)
    assert labels and not [t for t in labels if UNIT_STYLE.search(t)], labels
    assert "p_Ml [bar]" in labels
    plt.close(fig)
