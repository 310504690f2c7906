"""Type stubs of the private compiled core (``csrc/bindings``). Use the ``wcmps`` package;
this module's interface may change between versions."""

from typing import Any

import numpy as np
import numpy.typing as npt

ArrayF = npt.NDArray[np.float64]
ArrayI8 = npt.NDArray[np.int8]
ArrayI32 = npt.NDArray[np.int32]

have_openmp: bool
core_source_hash: str

def hardware_threads() -> int: ...
def memory_bytes(config: Config, capacity: int) -> float: ...
def grid_cells(config: Config) -> float: ...
def max_grid_cells() -> float: ...

# ------------------------------------------------------------------ operators (bind_operators.cpp)
def kernel(r: npt.ArrayLike, re: float) -> ArrayF: ...
def lattice_constants(re: float, l0: float) -> tuple[float, float]: ...
def neighbor_pairs(x: npt.ArrayLike, y: npt.ArrayLike, radius: float) -> tuple[ArrayI32, ArrayI32]: ...
def neighbor_prefix_pairs(x: npt.ArrayLike, y: npt.ArrayLike, radius: float, inner: float,
                          reach: float) -> tuple[ArrayI32, ArrayI32]: ...
def number_density(x: npt.ArrayLike, y: npt.ArrayLike, re: float) -> ArrayF: ...
def gradient(x: npt.ArrayLike, y: npt.ArrayLike, f: npt.ArrayLike, re: float, n0: float) -> tuple[ArrayF, ArrayF]: ...
def laplacian(x: npt.ArrayLike, y: npt.ArrayLike, f: npt.ArrayLike, re: float, n0: float, lam: float) -> ArrayF: ...
def pressure_gradient(x: npt.ArrayLike, y: npt.ArrayLike, p: npt.ArrayLike, re: float, n0: float, rho: float,
                      variant: int) -> tuple[ArrayF, ArrayF]: ...

# ------------------------------------------------------------------ solver (bind_solver.cpp)
class PressureGradient:
    standard: PressureGradient
    min: PressureGradient
    symmetric: PressureGradient
    value: int
    name: str

class Status:
    ok: Status
    non_finite: Status
    velocity_bound: Status
    left_domain: Status
    neighbor_overflow: Status
    store_empty: Status
    max_steps: Status
    time_stalled: Status
    value: int
    name: str

class Config:
    l0: float
    re_ratio: float
    rho: float
    c0: float
    gamma: float
    beta: float
    courant: float
    viscosity: float
    smagorinsky_cs: float
    artificial_viscosity: float
    bulk_viscosity: float
    shifting: float
    wall_contact: float
    wall_roughness: float
    gx: float
    gy: float
    gravity_ramp: float
    dt_max: float
    fixed_dt: float
    clip_negative_pressure: bool
    free_slip: bool
    wall_pressure_extrapolated: bool
    wall_pressure_dynamic: bool
    wall_pressure_floor: float
    gradient: PressureGradient
    skin_ratio: float
    velocity_bound: float
    xmin: float
    xmax: float
    ymin: float
    ymax: float
    guard_interval: int
    reorder_interval: int
    def __init__(self) -> None: ...

class AdvanceResult:
    status: Status
    steps: int
    message: str
    ids: list[int]
    bad_step: int
    bad_time: float

class Solver:
    def __init__(self, config: Config, x: npt.ArrayLike, y: npt.ArrayLike, u: npt.ArrayLike, v: npt.ArrayLike,
                 kind: npt.ArrayLike, wall_of: npt.ArrayLike, capacity: int, threads: int = 0) -> None: ...
    def advance(self, t_end: float, max_steps: int) -> AdvanceResult: ...
    def restore_backup(self) -> bool: ...
    def add_inlet(self, x_start: float, x_end: float, row_y: npt.ArrayLike, row_u: npt.ArrayLike,
                  travel: npt.ArrayLike) -> None: ...
    def add_outlet(self, x_out: float, y_min: float, x_from: float = ..., level: float = ...,
                   length: float = ...) -> None: ...
    entered: int
    removed: int
    inlet_travel: list[float]
    next_id: int
    time: float
    step: int
    dt: float
    n0: float
    lam: float
    re: float
    u_max: float
    rebuilds: int
    wall_contacts: int
    viscous_on: bool
    turbulence_on: bool
    n_active: int
    n_static: int
    capacity: int
    threads: int
    def timers(self) -> dict[str, float]: ...
    def reset_timers(self) -> None: ...
    def gravity_factor(self, t: float) -> float: ...
    def view(self, name: str) -> Any: ...
    @property
    def list_dirty(self) -> bool: ...
    def set_state(self, t: float, dt: float, step: int, x: ArrayF, y: ArrayF, u: ArrayF, v: ArrayF, p: ArrayF,
                  n: ArrayF, xb: ArrayF, yb: ArrayF, kind: ArrayI8, surface: ArrayI8, id: ArrayI32,
                  list_dirty: bool = False) -> None: ...
