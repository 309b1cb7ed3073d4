"""The figures (sim.app.plots): the 3-D paths' obstacles as matplotlib draws and scales them."""

import warnings
from dataclasses import replace
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

from planners.geometry import Obstacle  # noqa: E402
from planners.scenario import demo_scenarios, load_scenario  # noqa: E402
from sim.app import plots  # noqa: E402

SHAPES = [
    Obstacle.make("box", [0.4, 0.0, 0.3], [0.05, 0.1, 0.2], [0.0, 0.3, 0.5]),
    Obstacle.make("sphere", [0.0, 0.4, 0.3], [0.06]),
    Obstacle.make("cylinder", [-0.3, 0.0, 0.3], [0.04, 0.2]),
    Obstacle.make("capsule", [0.0, -0.4, 0.3], [0.04, 0.1]),
]


def test_obstacles_are_drawn_as_polygons_of_one_size_per_collection():
    """Every face of every shape is drawn, and no collection holds polygons of mixed sizes: for
    a ragged list matplotlib pads the shorter ones with uninitialised vertices and autoscales
    on them (a run ended with 'Axis limits cannot be NaN or Inf' where memory held such bits)."""
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    plots._draw_obstacles(ax, SHAPES, np.zeros(3), 2.0)
    drawn = [c for c in ax.collections if isinstance(c, Poly3DCollection)]
    faces = [f for ob in SHAPES for f in plots._obstacle_faces(ob, 24)]
    assert sum(len(c._faces) for c in drawn) == len(faces)
    assert len({len(f) for f in faces}) > 1  # the shapes do mix polygon sizes
    for c in drawn:
        assert not np.any(c._invalid_vertices) and np.all(np.isfinite(c._faces))
    plt.close(fig)


def test_the_paths_figure_raises_no_numeric_warning(tmp_path):
    """The 3-D paths figure of a demo with every obstacle shape, with numpy's and matplotlib's
    warnings as errors (after freed memory was filled with NaN, where padding would be read)."""
    scenario = replace(load_scenario(demo_scenarios()[0]), obstacles=tuple(SHAPES))
    t = np.linspace(0.0, 1.0, 200)[:, None]
    plans = {name: SimpleNamespace(dense=SimpleNamespace(ee=np.hstack([0.4 * np.cos(3 * t + k),
                                                                      0.4 * np.sin(3 * t + k),
                                                                      0.2 + 0.2 * t])))
             for k, name in enumerate(("shortest", "avoiding"))}  # fmt: skip
    for size in (10, 1000, 100_000):
        np.full(size, np.nan)  # freed at once: its bits stay where the next arrays are made
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plots.paths_3d_plot(tmp_path / "paths.png", plans, scenario, "probe")
    assert (tmp_path / "paths.png").stat().st_size > 10_000



def test_log_axes_label_decades_in_plain_text():
    """Decades as 10 and a superscript exponent (plain text, not mathtext); anything else, and
    what no log axis holds, unlabelled."""
    from sim.app.plots import _power_of_ten

    assert [_power_of_ten(v) for v in (1e-3, 1.0, 10.0, 1e12)] == ["10⁻³", "10⁰", "10¹", "10¹²"]
    assert [_power_of_ten(v) for v in (2e-3, 0.0, -1.0, float("nan"), float("inf"))] == [""] * 5
