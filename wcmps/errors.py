"""Exception types raised by wcmps. Every message says what is wrong and what to change."""

from __future__ import annotations

__all__ = [
    "WcmpsError",
    "ParameterError",
    "GeometryError",
    "InputArrayError",
    "SimulationDiverged",
    "CheckpointError",
]


class WcmpsError(Exception):
    """Base class of all wcmps errors."""


class ParameterError(WcmpsError, ValueError):
    """A solver or case parameter is invalid."""


class GeometryError(WcmpsError, ValueError):
    """A scene or shape is invalid (empty, overlapping, too few wall layers, ...)."""


class InputArrayError(WcmpsError, ValueError):
    """An array passed to the API has the wrong shape or dtype, or holds NaN/inf."""


class CheckpointError(WcmpsError, ValueError):
    """A checkpoint or results file is missing, truncated, corrupt or does not match."""


class SimulationDiverged(WcmpsError, RuntimeError):
    """The divergence guard stopped a run.

    The simulation keeps its last good state (the state at ``good_step``), so it can be
    inspected, written out or continued with different parameters.

    Attributes: ``reason`` (what tripped, in words), ``status`` (the guard's code:
    ``non_finite``, ``velocity_bound``, ``left_domain``, ``neighbor_overflow``,
    ``store_empty`` (an open-boundary store ran out) or ``density_collapse``), ``step``
    and ``time`` where the guard detected it (for ``density_collapse`` the end of the
    checked chunk of up to 50 steps), ``particle_ids`` (the offending particles, at most
    16; empty for ``neighbor_overflow`` and ``store_empty``), ``good_step`` /
    ``good_time`` of the restored state and ``saved`` (the files the last good state was
    written to, when the simulation was given an ``on_divergence`` folder).
    """

    def __init__(self, reason: str, *, step: int, time: float, particle_ids: list[int],
                 good_step: int, good_time: float, status: str, saved: list[str] | None = None) -> None:
        self.reason = reason
        self.step = step
        self.time = time
        self.particle_ids = list(particle_ids)
        self.good_step = good_step
        self.good_time = good_time
        self.status = status
        self.saved = list(saved or [])
        super().__init__(self._message())

    def _message(self) -> str:
        ids = ", ".join(str(i) for i in self.particle_ids[:8])
        more = f" (+{len(self.particle_ids) - 8} more)" if len(self.particle_ids) > 8 else ""
        return (
            f"simulation diverged at step {self.step} (t = {self.time:.6g} s): {self.reason} [{self.status}]"
            + (f"; particle ids {ids}{more}" if ids else "")
            + f". The state was restored to the last good step {self.good_step} (t = {self.good_time:.6g} s)"
            + (f" and saved to {', '.join(self.saved)}" if self.saved else "")
            + ". " + self._advice()
        )

    def _advice(self) -> str:
        blow_up = "lower the Courant number (or fixed_dt), raise c0 or refine the spacing"
        if self.status == "left_domain":
            # a splash or a jet may leave the box without anything being wrong with the numerics
            return ("If the particle is a splash or a jet that really leaves the scene, enlarge the domain box"
                    " (taller walls, or Scene(domain=...)) or take the water out with an Outlet (y_min);"
                    f" if the run was blowing up, {blow_up}.")
        if self.status == "store_empty":
            # not a blow-up: the inflow needs more particles than the scene set aside
            return ("Build the simulation again with a larger store (open_simulation(..., store=...), or a"
                    " longer run's estimate) and resume from a checkpoint (CheckpointEvery.resume).")
        if self.status == "neighbor_overflow":
            return ("Particles have crowded together more than the neighbour list allows: usually a run"
                    f" blowing up, so {blow_up}.")
        return blow_up[0].upper() + blow_up[1:] + "."

    def add_saved(self, paths: list[str]) -> None:
        """Record where the last good state was written (updates the message)."""
        self.saved.extend(paths)
        self.args = (self._message(),)

    def __reduce__(self):  # picklable (e.g. across processes of a sweep)
        return (_rebuild_diverged, (self.reason, self.step, self.time, self.particle_ids, self.good_step,
                                    self.good_time, self.status, self.saved))


def _rebuild_diverged(reason, step, time, ids, good_step, good_time, status, saved):
    return SimulationDiverged(reason, step=step, time=time, particle_ids=ids, good_step=good_step,
                              good_time=good_time, status=status, saved=saved)
