"""wcmps.plot: the quick-look particle plot draws what the state holds."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import wcmps  # noqa: E402
from wcmps import plot  # noqa: E402
from wcmps.defaults import default_params  # noqa: E402
from wcmps.errors import ParameterError  # noqa: E402
from wcmps.open_boundary import Inlet, Outlet, open_simulation  # noqa: E402
from wcmps.scene import Kind  # noqa: E402


@pytest.fixture(scope="module")
def sim() -> wcmps.Simulation:
    scene = wcmps.Scene(spacing=0.02)
    scene.add_wall(np.array([[0.0, 0.6], [0.0, 0.0], [0.6, 0.0], [0.6, 0.6]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.2, 0.2))
    s = wcmps.Simulation(scene, default_params(0.02, velocity_scale=2.0, threads=1))
    s.run(0.05)
    return s


def _water_collection(ax):
    return ax.collections[-1]  # the water is drawn last, over the walls


@pytest.mark.parametrize("field", list(plot.Field))
def test_the_water_is_coloured_by_the_field_and_the_walls_are_grey(sim: wcmps.Simulation, field: plot.Field) -> None:
    st = sim.state()
    ax = plot.particles(st, field)
    water = _water_collection(ax)
    fluid = st.kind == Kind.FLUID
    expected = {"p": st.p, "u": st.u, "v": st.v, "n": st.n, "speed": np.hypot(st.u, st.v)}[field.value]
    np.testing.assert_array_equal(np.asarray(water.get_array()), expected[fluid])
    np.testing.assert_array_equal(water.get_offsets(), np.column_stack([st.x[fluid], st.y[fluid]]))
    walls = ax.collections[0]
    assert len(walls.get_offsets()) == np.count_nonzero(st.kind == Kind.WALL)  # ghosts are not drawn
    assert ax.get_aspect() == 1.0 and ax.get_title() == f"t = {st.time:.3g} s"
    assert ax.figure.axes[-1].get_ylabel().split(" ")[0] in ("p", "u", "v", "n", "|u|")  # the colour bar
    plt.close(ax.figure)


def test_a_simulation_is_read_as_its_state_and_options_apply(sim: wcmps.Simulation) -> None:
    fig, ax = plt.subplots()
    out = plot.particles(sim, "speed", ax=ax, walls=False, colorbar=False, size=3.0, vmin=0.0, vmax=1.0)
    assert out is ax and len(ax.collections) == 1 and len(fig.axes) == 1
    water = ax.collections[0]
    assert water.get_sizes()[0] == 3.0 and water.norm.vmax == 1.0
    assert len(water.get_offsets()) == sim.n_fluid
    plt.close(fig)


def test_buffer_particles_are_drawn_with_the_water_unless_asked_not_to() -> None:
    l0 = 0.02
    scene = wcmps.Scene(spacing=l0)
    scene.add_wall(np.array([[-0.3, 0.0], [1.0, 0.0], [1.0, -0.2]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.98, 0.08, velocity=(0.5, 0.0)))
    sim = open_simulation(scene, default_params(l0, velocity_scale=1.0, threads=1),
                          inlets=[Inlet(x=0.0, bed=0.0, depth=0.08, velocity=0.5)], outlets=[Outlet(x=1.0, y_min=-0.15)])
    st = sim.state()
    n_in = np.count_nonzero(st.kind == Kind.INFLOW)
    assert n_in > 0
    with_buffers = plot.particles(st, colorbar=False)
    without = plot.particles(st, colorbar=False, buffers=False)
    assert len(_water_collection(with_buffers).get_offsets()) == len(_water_collection(without).get_offsets()) + n_in
    plt.close("all")


def test_bad_input_is_a_clear_error(sim: wcmps.Simulation) -> None:
    with pytest.raises(ParameterError, match="unknown field 'pressure'.*'p', 'speed'"):
        plot.particles(sim, "pressure")
    with pytest.raises(ParameterError, match="Simulation or a State"):
        plot.particles({"x": [0.0]})
    for bad in (0.0, -1.0, float("nan"), "3", True):
        with pytest.raises(ParameterError, match="size"):
            plot.particles(sim, size=bad)
    st = sim.state()
    dry = wcmps.State(**{**st.__dict__, "kind": np.where(st.kind == Kind.FLUID, Kind.WALL, st.kind).astype(np.int8)})
    with pytest.raises(ParameterError, match="no water"):
        plot.particles(dry)
    plt.close("all")
