"""Figures of a dof > 1 run: the projected trajectory with its walls, normal forces, energy."""

import pytest
from matplotlib.patches import Circle, Rectangle
from tests.unit.nd.embedded import embed, paper_run

from telepass.config.loading import load_scenario
from telepass.plotting.trajectory_nd import (
    _clip,
    plot_normal_forces,
    plot_port_energy,
    plot_trajectory,
    views,
)

WALLS = "tests/unit/nd/walls_nd.toml"


@pytest.fixture(scope="module")
def result():
    return embed(paper_run(), (1.0, 0.0, 0.0), scenario=load_scenario(WALLS, []))


def test_clip_keeps_the_solid_side():
    # the unit square cut by x + y <= 1: the triangle under the diagonal (hand)
    square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    assert _clip(square, 1.0, 1.0, 1.0) == [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
    assert _clip(square, 1.0, 0.0, -1.0) == []


def test_trajectory_draws_every_wall_in_each_view(result, tmp_path):
    fig = plot_trajectory(result, tmp_path / "trajectory.png")
    axes = fig.axes
    assert len(axes) == len(views(3)) == 2
    for ax in axes:
        assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() in ("y [m]", "z [m]")
        patches = ax.patches
        assert sum(isinstance(p, Circle) for p in patches) == 1  # the sphere
        assert sum(isinstance(p, Rectangle) for p in patches) == 1  # the box
        # the sphere's outline in projection: its radius, about its centre (0.2, 0)
        circle = next(p for p in patches if isinstance(p, Circle))
        assert circle.get_radius() == 0.05 and tuple(circle.center) == (0.2, 0.0)
    # the paper wall, a plane of normal x at -0.2 m: a vertical line in the x-y view
    wall = next(line for line in axes[0].lines if line.get_label() == "wall $q_w$")
    assert set(wall.get_xdata()) == {-0.2}
    assert fig.get_suptitle().startswith("paper-walls-nd: trajectory in 3-D")
    assert (tmp_path / "trajectory.png").stat().st_size > 0


def test_forces_and_energy_panels(result, tmp_path):
    forces = plot_normal_forces(result, tmp_path / "forces.png")
    labels = [line.get_label() for line in forces.axes[0].lines]
    assert labels == ["wall (paper), plane", "walls.0, sphere", "walls.1, box"]
    assert forces.axes[0].get_ylabel() == "normal force [N]"
    sphere = forces.axes[0].lines[1].get_ydata()
    # the curve is the force the metrics report (both from telepass.metrics.contact_nd)
    assert sphere.max() == result.metrics["walls"][0]["peak_force"] > 0.0
    assert forces.axes[1].get_ylabel() == "penetration [mm]"
    energy = plot_port_energy(result, tmp_path / "energy.png")
    assert [a.get_title() for a in energy.axes] == ["master port", "slave port"]
    assert energy.axes[0].get_ylabel() == "energy [J]"
