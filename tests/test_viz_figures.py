"""Figure builders of drinklib.viz: colours that match their legend, limits named for their joint,
colour bars, distinct categorical colours, unclipped labels, p-values as text."""

import numpy as np
import pytest
from drinklib.analysis.latent import adjacency_summary
from drinklib.viz.analysis_plots import adjacency_figure, latent_figure
from drinklib.viz.evaluation_plots import _merged_labels, tradeoff_figure
from drinklib.viz.plots import (
    WIDTH_3D,
    arm_figure,
    joint_trajectory_figure,
    p_value_text,
    paths_figure,
)

NAMES = ("pan", "lift", "elbow", "w1", "w2", "w3")


def _joint_figure():
    t = np.linspace(0.0, 2.0, 50)
    q = np.outer(np.sin(t), np.arange(1, 7) * 0.5)
    lower, upper = np.full(6, -2 * np.pi), np.full(6, 2 * np.pi)
    lower[2], upper[2] = -np.pi, np.pi
    return joint_trajectory_figure(
        t,
        q,
        np.gradient(q, t, axis=0),
        names=NAMES,
        lower=lower,
        upper=upper,
        speed_limit=np.pi,
        title="SYNTHETIC",
    )


def test_joint_figure_one_colour_per_joint_in_both_panels():
    fig = _joint_figure()
    angle, speed = fig.data[0:12:2], fig.data[1:12:2]
    colours = [tr.line.color for tr in angle]
    assert len(set(colours)) == 6  # no two joints share a colour
    assert [tr.line.color for tr in speed] == colours  # speed panel matches the legend
    assert [tr.name for tr in angle] == list(NAMES) and not any(tr.showlegend for tr in speed)


def test_joint_figure_names_each_limit_for_its_joint():
    fig = _joint_figure()
    limits = [tr for tr in fig.data[12:] if tr.showlegend is not False]
    by_name = {tr.name: tr for tr in limits}
    elbow = next(tr for name, tr in by_name.items() if name.startswith("elbow limit"))
    assert elbow.line.color == fig.data[4].line.color  # the elbow's own colour
    assert elbow.y[0] == pytest.approx(-np.pi)
    shared = next(tr for name, tr in by_name.items() if name.startswith("limit of 5 joints"))
    assert shared.line.color == "#888888"
    assert any(name.startswith("speed limit") for name in by_name)


def test_adjacency_heatmaps_each_have_a_colour_bar_beside_their_panel():
    rng = np.random.default_rng(0)
    adj = [
        {"spatial": rng.random((30, 4, 4)) * 10.0**-k, "temporal": rng.random((4, 30, 30))}
        for k in range(2)
    ]
    fig = adjacency_figure(adjacency_summary(adj), title="SYNTHETIC")
    assert len(fig.data) == 4 and all(tr.showscale is not False for tr in fig.data)
    for k, tr in enumerate(fig.data):
        axis = "" if k == 0 else str(k + 1)
        xd, yd = fig.layout[f"xaxis{axis}"].domain, fig.layout[f"yaxis{axis}"].domain
        assert xd[1] < tr.colorbar.x < xd[1] + 0.05
        assert tr.colorbar.len == pytest.approx(yd[1] - yd[0])


def test_latent_figure_twelve_participants_get_twelve_colours_and_the_menu_clears_the_plot():
    coords = np.random.default_rng(1).normal(size=(24, 2))
    fig = latent_figure(
        coords, {"participant": np.repeat([f"P{i:02d}" for i in range(12)], 2)}, title="SYNTHETIC"
    )
    assert len({tr.marker.color for tr in fig.data}) == 12
    menu = fig.layout.updatemenus[0]
    assert menu.yanchor == "bottom" and menu.y >= 1.0  # above the plot area, not on it
    assert fig.layout.yaxis.scaleanchor == "x"  # equal scales: no squashed panel


def _rows(points):
    return {
        "rows": [
            {"texture": t, "mpjpe_mm": m, "discriminator_balanced_accuracy": d}
            for t, m, d in points
        ]
    }


def test_tradeoff_figure_keeps_every_point_inside_the_axis_and_merges_coinciding_labels():
    result = {
        "texture_tradeoff": _rows([(0, 51.8, 0.910), (0.2, 51.9, 0.913), (1, 63.4, 0.664)]),
        "template_texture_tradeoff": _rows([(0, 54.9, 0.983), (1, 68.4, 0.546)]),
        "baselines": {
            "paper": {"name": "paper", "mpjpe_mm": 91.6, "discriminator_balanced_accuracy": 1.0},
            "hold": {"name": "hold", "mpjpe_mm": 150.0, "discriminator_balanced_accuracy": None},
        },
        "model": {"mpjpe_mm": 53.6, "discriminator_balanced_accuracy": 0.781},
        "data": {"synthetic": True},
    }
    fig = tradeoff_figure(result)
    lo, hi = fig.layout.xaxis.range
    xs = [x for tr in fig.data for x in tr.x]
    assert lo < min(xs) and max(xs) < hi
    assert list(fig.data[0].text) == ["0, 0.2", "", "1"]
    assert [tr.name for tr in fig.data[2:-1]] == ["paper"]  # named in the legend, no hold
    assert fig.layout.title.text.startswith("SYNTHETIC")


@pytest.mark.parametrize(
    "x, y, expected",
    [
        ([1.0, 1.1, 5.0], [0.5, 0.505, 0.2], ["0, 0.5", "", "1"]),  # first two coincide
        ([1.0, 3.0, 5.0], [0.5, 0.5, 0.5], ["0", "0.5", "1"]),  # apart in mm
        ([1.0, 1.0, 1.0], [0.5, 0.52, 0.54], ["0", "0.5", "1"]),  # apart in accuracy
        ([1.0, 1.2, 1.4], [0.5, 0.5, 0.5], ["0, 0.5, 1", "", ""]),  # all within the last label
    ],
)
def test_merged_labels(x, y, expected):
    assert _merged_labels(x, y, [0, 0.5, 1]) == expected


def test_3d_views_are_a_fixed_width_cube_unless_told_otherwise():
    path = np.column_stack([np.linspace(0, 0.5, 20), np.zeros(20), np.linspace(0, 0.1, 20)])
    fig = paths_figure({"a": path}, title="SYNTHETIC")
    scene = fig.layout.scene
    assert fig.layout.width == WIDTH_3D and scene.aspectmode == "cube"
    spans = [np.diff(scene[f"{a}axis"].range)[0] for a in "xyz"]
    assert spans == pytest.approx([spans[0]] * 3) and spans[0] >= 0.5
    reach, drink = np.zeros((30, 4, 3)), np.ones((120, 4, 3)) * 0.1
    assert arm_figure(reach, drink, width=None).layout.width is None


@pytest.mark.parametrize(
    "p, text",
    [
        (0.6234, "0.62"),
        (0.034, "0.034"),
        (0.00049, "4.9e-04"),
        (1.2e-21, "1.2e-21"),
        (0.0, "< 1e-300"),
        (float("nan"), "-"),
        (None, "-"),
        (1.0, "1"),
    ],
)
def test_p_value_text(p, text):
    assert p_value_text(p) == text
