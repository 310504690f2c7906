"""Quick-look plots of a simulation: its particles coloured by a field.

A user's new case wants one look at the water after a run. The particles of a
:class:`~wcmps.Simulation` (or a :class:`~wcmps.State` it returned) drawn to scale, the
water coloured by pressure, speed, a velocity component or the number density, and the
walls in grey::

    import matplotlib.pyplot as plt
    from wcmps import plot

    sim.run(1.0)
    ax = plot.particles(sim, plot.Field.SPEED)
    ax.figure.savefig("t1.png", dpi=150)

Only the water is coloured: fluid and, with open boundaries, the inflow and outflow buffer
particles (drawn with the fluid; pass ``buffers=False`` to leave them out). Ghost particles
(the wall layers' outer rows) are not drawn. The figure is plain matplotlib: the returned
axes take any further ``ax.set(...)``.
"""

from __future__ import annotations

import enum
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ParameterError
from .scene import Kind
from .simulation import Simulation, State

if TYPE_CHECKING:
    from matplotlib.axes import Axes


class Field(str, enum.Enum):
    """What :func:`particles` colours the water by (each member's value is its name in
    :meth:`Simulation.view`, or ``speed``)."""

    PRESSURE = "p"
    SPEED = "speed"
    U = "u"
    V = "v"
    NUMBER_DENSITY = "n"


_LABELS = {
    Field.PRESSURE: "p [Pa]",
    Field.SPEED: "|u| [m/s]",
    Field.U: "u [m/s]",
    Field.V: "v [m/s]",
    Field.NUMBER_DENSITY: "n [-]",
}


def _field(field: object) -> Field:
    try:
        return Field(field)
    except ValueError:
        names = ", ".join(f"'{f.value}'" for f in Field)
        raise ParameterError(f"unknown field {field!r}: use a plot.Field or one of {names}") from None


def _state(source: object) -> State:
    if isinstance(source, Simulation):
        return source.state()
    if isinstance(source, State):
        return source
    raise ParameterError(f"plot.particles takes a Simulation or a State, got {type(source).__name__}")


def field_values(state: State, field: Field | str) -> np.ndarray:
    """The values :func:`particles` colours by, one per particle of ``state``."""
    f = _field(field)
    if f is Field.SPEED:
        return np.hypot(state.u, state.v)
    return np.asarray(getattr(state, f.value), dtype=float)


def particles(source: Simulation | State, field: Field | str = Field.PRESSURE, *, ax: "Axes | None" = None,
              size: float | None = None, walls: bool = True, buffers: bool = True, colorbar: bool = True,
              **scatter_kw: Any) -> "Axes":
    """Draw the particles of ``source`` to scale, the water coloured by ``field``.

    Args:
        source: a Simulation (its current state is read) or a State.
        field: a :class:`Field` (or its value: ``'p'``, ``'speed'``, ``'u'``, ``'v'``, ``'n'``).
        ax: the axes to draw on (None: a new figure).
        size: marker area [points^2] (None: from the particle count, smaller for more).
        walls: draw the wall particles in grey.
        buffers: colour the inflow and outflow buffer particles with the fluid.
        colorbar: add a colour bar labelled with the field and its unit.
        **scatter_kw: passed to ``Axes.scatter`` for the water (``cmap``, ``vmin``, ``vmax``...).

    Returns:
        The axes, titled with the state's time, equal in x and y.

    Raises:
        ParameterError: an unknown field, a source that is not a Simulation or a State, a
            size that is not a positive number, or no water to draw.
    """
    import matplotlib.pyplot as plt

    f = _field(field)
    st = _state(source)
    if size is not None and not (isinstance(size, (int, float)) and not isinstance(size, bool)
                                 and np.isfinite(size) and size > 0):
        raise ParameterError(f"size must be a positive number of points^2 or None, got {size!r}")
    water_kinds = (Kind.FLUID, Kind.INFLOW, Kind.OUTFLOW) if buffers else (Kind.FLUID,)
    water = np.isin(st.kind, water_kinds)
    if not np.any(water):
        raise ParameterError("no water to draw: the state has no fluid particles")
    if ax is None:
        _, ax = plt.subplots(layout="constrained")
    s = float(size) if size is not None else float(np.clip(3.0e4 / np.count_nonzero(water), 0.5, 20.0))
    wall = st.kind == Kind.WALL
    if walls and np.any(wall):
        ax.scatter(st.x[wall], st.y[wall], s=s, c="0.6", linewidths=0)
    values = field_values(st, f)
    sc = ax.scatter(st.x[water], st.y[water], s=s, c=values[water], linewidths=0, **scatter_kw)
    if colorbar:
        ax.figure.colorbar(sc, ax=ax, label=_LABELS[f])
    ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title=f"t = {st.time:.3g} s")
    return ax
