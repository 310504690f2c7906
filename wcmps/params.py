"""Solver parameters as a validated dataclass."""

from __future__ import annotations

import enum
import math
import warnings
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from .errors import ParameterError

__all__ = ["PressureGradient", "SolverParams", "WallPressure", "WcmpsWarning"]


class WcmpsWarning(UserWarning):
    """Warnings about parameters that run but may give poor results."""


COURANT_BOUND = 0.5
"""The scheme's Courant bound (Shakibaeinia & Jin 2010, eq. 21): SolverParams accepts up
to 1 and warns above this."""


class WallPressure(str, enum.Enum):
    """How wall particles get their pressure.

    ``EXTRAPOLATED``: kernel-weighted pressure of the neighbouring fluid carried to the
    wall particle with the hydrostatic term, ``p_w = sum W (p_j + rho g.(r_w - r_j)) / sum W``
    (Adami et al. 2012, static walls);
    ``DYNAMIC``: the same, carried with each fluid particle's own acceleration over the last
    step, ``g - a_j`` in place of ``g``. Fluid that follows a curved wall accelerates normal
    to it (``u^2 / R``); ``g`` alone misses that, so a convex crest reads too high and a
    concave bucket too low. Identical to ``EXTRAPOLATED`` in still water. With
    ``SolverParams.wall_pressure_floor < 0`` a convex crest can carry suction.
    ``EOS``: from the wall particle's own number density (classic MPS).
    """

    EXTRAPOLATED = "extrapolated"
    DYNAMIC = "dynamic"
    EOS = "eos"


class PressureGradient(str, enum.Enum):
    """Pressure-gradient form of the MPS gradient operator.

    ``STANDARD``: ``(p_j - p_i)``; ``MIN``: ``(p_j - min p)`` (Koshizuka & Oka 1996,
    always repulsive); ``SYMMETRIC``: ``(p_j + p_i)`` (conserves momentum).
    """

    STANDARD = "standard"
    MIN = "min"
    SYMMETRIC = "symmetric"


#: What ``float()`` would read as a number but is not one: a flag (``float(True)`` is 1), a
#: text (``float("0.3")`` would pass a typo), a complex number (NumPy's complex scalars drop
#: their imaginary part with only a warning).
_NOT_REAL = (bool, np.bool_, str, bytes, complex, np.complexfloating)


def real_number(name: str, value: object, error: type[Exception] = ParameterError) -> float:
    """``value`` as a float, or ``error`` saying that ``name`` must be a real number.

    The package's one check of a scalar input (``geometry``, ``scene``, ``simulation``,
    ``probes`` and ``open_boundary`` call it; ``builders`` and ``reference`` load without the package, by
    path, and keep their own). Refused: None, a bool, a text, a complex number and an array
    of more than one dimension; a 0-d array is read as its element. Finiteness and range are
    the caller's, with its own message."""
    if isinstance(value, np.ndarray):
        if value.ndim != 0:
            raise error(f"{name} must be a real number, got an array of shape {value.shape}")
        value = value[()]
    if value is None or isinstance(value, _NOT_REAL):
        raise error(f"{name} must be a real number, got {value!r}")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise error(f"{name} must be a real number, got {value!r}") from None


def flag(name: str, value: object, error: type[Exception] = ParameterError) -> bool:
    """``value`` as a bool, or ``error`` saying that ``name`` must be True or False.

    The package's one check of a keyword flag: a NumPy bool is read as the bool; anything
    else is refused, because a text such as ``"no"`` or a number would be truthy and do the
    opposite of what it says."""
    if not isinstance(value, (bool, np.bool_)):
        raise error(f"{name} must be True or False, got {value!r}")
    return bool(value)


def integer(value: object) -> int | None:
    """``value`` as an int if it is an integer (Python's or NumPy's), else None.

    The package's one reading of a count: a bool (NumPy's too) is not one, nor is a float
    such as ``2.0`` or a text. The caller checks the range and raises with its own message."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        return None
    return int(value)


def _finite_positive(name: str, value: float) -> float:
    v = real_number(name, value)
    if not math.isfinite(v) or v <= 0.0:
        raise ParameterError(f"{name} must be a positive finite number, got {value!r}")
    return v


def _finite(name: str, value: float) -> float:
    v = real_number(name, value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return v


MAX_WALL_REFINEMENT = 4  #: the finest wall lattice: spacing / 4 (16 times the wall particles)
MAX_THREADS = 1024  #: the most OpenMP threads a run may ask for (an OpenMP team far beyond the processors fails)

@dataclass(frozen=True)
class SolverParams:
    """Parameters of the WC-MPS scheme.

    Either ``c0`` (artificial sound speed, m/s) or ``velocity_scale`` (the largest flow
    speed expected, m/s, from which ``c0 = sound_speed_factor * velocity_scale``) must be
    given. When both are given, ``c0`` is used (``sound_speed_factor`` is then ignored
    and ``velocity_scale`` only feeds the warning): a ``c0`` below ten times a declared
    ``velocity_scale`` gives a :class:`WcmpsWarning` (density errors above 1 %). The enum
    fields also accept their string values (``"min"``, ``"dynamic"``, ...).

    Attributes:
        spacing: initial particle spacing l0 [m].
        re_ratio: effective radius re / l0 (2.1 to 4.0 usual).
        c0: artificial sound speed [m/s], or None to derive it from velocity_scale.
        velocity_scale: expected maximum flow speed [m/s].
        sound_speed_factor: c0 / velocity_scale when c0 is derived.
        courant: Courant number C, 0 < C <= 1 (a WcmpsWarning above 0.5, the scheme's
            bound). The time step is the smallest of
            C l0 / (c0 + u_max), the viscous limit 0.125 l0^2 / (nu + nu_art + zeta +
            max nu_t) and the gravity limit 0.25 sqrt(l0 / |g|) (then shortened to land
            on callback and end times).
        beta: free-surface threshold, a particle with n* < beta n0 gets p = 0.
        gamma: Tait exponent.
        density: reference density [kg/m3].
        viscosity: laminar kinematic viscosity [m2/s], >= 0 (the viscous pass is skipped
            only when viscosity, artificial_viscosity and smagorinsky_cs are all 0).
        smagorinsky_cs: Smagorinsky constant Cs of the sub-particle-scale model (0 = off).
        artificial_viscosity: alpha of a numerical viscosity nu_art = alpha c0 l0 added to the
            viscous pass (damps acoustic noise; 0 = off). It acts on every velocity difference,
            mean shear included.
        bulk_viscosity: alpha_b of a numerical bulk (volume) viscosity zeta = alpha_b c0 l0:
            the pressure gradient uses p - rho zeta div u, which damps compressive (acoustic)
            motion and leaves a divergence-free shear flow alone (0 = off).
        shifting: particle-shifting coefficient kappa, dr = -kappa l0^2 grad n / n0 per step
            (Fickian shifting; keeps the particle distribution regular; 0 = off).
        wall_contact: contact distance d_c / l0 of free-surface particles at walls (0 = off).
            A free-surface particle has p = 0 and gets no pressure force from a dry wall; one
            closer than d_c to a wall particle loses its velocity towards it and is put back
            to d_c (an inelastic contact that keeps spray out of the wall layers). 0.6 keeps
            it below the fluid's own spacing from walls (about l0) and above l0 / 2, so a
            particle is caught before it crosses a row of wall particles (for C <= 0.4).
            The number of contacts is ``Simulation.wall_contacts``.
        wall_roughness: equivalent sand roughness k_s of the walls [m] for a rough-wall
            friction (0 = off, the default: walls are smooth and no-slip only through the
            laminar viscosity). The fluid particles in the first layer at a wall (within
            1.5 l0 of the wall particles) feel the stress rho u*^2 of the fully rough law of
            the wall, U / u* = ln(30 y / k_s) / 0.41 (y to the wall surface, l0 / 2 for the
            first layer), against their velocity along the wall. At hydraulic scales the
            laminar shear of the no-slip walls is negligible and a chute is nearly
            frictionless without it; the stress is not calibrated against Manning's n (the
            Dahan Ghaleh what-if lost 1.4 times the 1D head with the same n). :func:`roughness_from_manning` converts a
            Manning n. 0 <= k_s <= spacing (the first layer must lie above the roughness);
            only with no-slip walls (``free_slip`` False).
        wall_refinement: wall and ghost particles at ``spacing / m`` (m = 1, the default:
            the fluid's spacing; 2 to 4), each weighted by ``1 / m^2`` in the pair sums (the
            number density, the pressure gradient, the viscous and Smagorinsky terms), in
            ``m`` times as many rows covering the same wall band (boundary particles at a
            fraction of the fluid spacing, as in Monaghan & Kajtar 2009). Flow sliding over
            a wall lattice of the fluid's own spacing feels its rows as a ripple of the
            number density at the row-passing frequency U / l0; at l0 / 2 that ripple is
            about a hundred times smaller (``scripts/refined_walls.py`` measures what it does
            to the pressure noise of a fast shallow flow). Costs ``m^2`` times the wall and
            ghost particles. The wall contact keeps its standoff from the wall surface
            (``wall_contact - 1/2`` spacings); not with ``wall_roughness`` > 0 nor with
            ``wall_pressure="eos"``.
        gravity: gravity vector [m/s2].
        gravity_ramp: time over which gravity is ramped smoothly from 0 [s] (0 = none).
        pressure_gradient: gradient form, see :class:`PressureGradient`.
        clip_negative_pressure: clip negative EOS pressures to 0 (True or False).
        free_slip: free-slip walls (no-slip by default; True or False).
        wall_pressure: how wall particles get pressure, see :class:`WallPressure`.
        wall_pressure_floor: the lowest pressure an extrapolated wall particle (and its
            ghosts) may take [Pa], <= 0. 0 (default): walls are never sub-atmospheric,
            the fluid's own pressure is clipped the same way (``clip_negative_pressure``);
            below 0 the walls may pull on the fluid (crest suction) while the fluid keeps
            its clip. Only with ``EXTRAPOLATED`` or ``DYNAMIC`` wall pressure.
        fixed_dt: a fixed time step [s] that replaces all three limits of ``courant``,
            stability unchecked (for tests; 0 = automatic).
        velocity_bound: divergence guard bound on |u| [m/s]; None = 0.5 c0.
        threads: OpenMP threads, an integer (0 = all the processors OpenMP sees).
        extra: free-form user data; ignored by the solver, by comparisons and by
            :meth:`to_dict` (so not stored in snapshots).

    Accepted values (anything else raises :class:`ParameterError`): spacing, gamma,
    density, sound_speed_factor, c0, velocity_scale, velocity_bound > 0 and finite;
    re_ratio in (1, 8]; courant in (0, 1]; beta in (0, 1); viscosity >= 0;
    smagorinsky_cs, artificial_viscosity, bulk_viscosity, shifting in [0, 1];
    wall_contact 0 or in [0.5, 1); wall_roughness in [0, spacing] (> 0 only without
    free_slip, and only with wall_refinement 1); wall_refinement an integer in [1, 4] (> 1 not with EOS
    wall pressure); gravity a pair of finite numbers; gravity_ramp, fixed_dt >= 0; wall_pressure_floor <= 0 (< 0 only with EXTRAPOLATED or DYNAMIC wall
    pressure); threads an integer in [0, MAX_THREADS] (a numpy integer is taken as the int); c0 or
    velocity_scale given; the flags clip_negative_pressure and free_slip True or False
    (a numpy bool is taken as the bool; 0, 1 or a string is refused); a derived c0
    (sound_speed_factor x velocity_scale) finite. A number given as a bool or a string is
    refused.
    """

    spacing: float
    re_ratio: float = 3.1
    c0: float | None = None
    velocity_scale: float | None = None
    sound_speed_factor: float = 10.0
    courant: float = 0.2
    beta: float = 0.97
    gamma: float = 7.0
    density: float = 1000.0
    viscosity: float = 1.0e-6
    smagorinsky_cs: float = 0.0
    artificial_viscosity: float = 0.0
    bulk_viscosity: float = 0.0
    shifting: float = 0.0
    wall_contact: float = 0.6
    wall_roughness: float = 0.0
    wall_refinement: int = 1
    gravity: tuple[float, float] = (0.0, -9.81)
    gravity_ramp: float = 0.0
    pressure_gradient: PressureGradient = PressureGradient.MIN
    clip_negative_pressure: bool = True
    free_slip: bool = False
    wall_pressure: WallPressure = WallPressure.EXTRAPOLATED
    wall_pressure_floor: float = 0.0
    fixed_dt: float = 0.0
    velocity_bound: float | None = None
    threads: int = 0
    extra: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "spacing", _finite_positive("spacing", self.spacing))
        re_ratio = _finite_positive("re_ratio", self.re_ratio)
        if re_ratio <= 1.0:  # at re = l0 no lattice neighbour lies inside the kernel: n0 = 0
            raise ParameterError(f"re_ratio = re/l0 must be > 1 (usual 2.1 to 4.0), got {re_ratio}")
        if re_ratio > 8.0:
            raise ParameterError(f"re_ratio = {re_ratio} is far above the usual 2.1-4.0; use <= 8")
        set_(self, "re_ratio", re_ratio)
        courant = _finite("courant", self.courant)
        if not (0.0 < courant <= 1.0):
            raise ParameterError(f"courant must be in (0, 1] (0.1-0.5 usual), got {courant}")
        if courant > COURANT_BOUND:
            warnings.warn(f"courant = {courant:g} is above the scheme's bound C <= {COURANT_BOUND:g} (Shakibaeinia &"
                          " Jin 2010, eq. 21); the dam-break stability map covers 0.1-0.5", WcmpsWarning,
                          stacklevel=3)
        set_(self, "courant", courant)
        beta = _finite("beta", self.beta)
        if not (0.0 < beta < 1.0):
            raise ParameterError(f"beta must be in (0, 1) (0.80-0.99, typical 0.97), got {beta}")
        set_(self, "beta", beta)
        set_(self, "gamma", _finite_positive("gamma", self.gamma))
        set_(self, "density", _finite_positive("density", self.density))
        set_(self, "sound_speed_factor", _finite_positive("sound_speed_factor", self.sound_speed_factor))
        visc = _finite("viscosity", self.viscosity)
        if visc < 0.0:
            raise ParameterError(f"viscosity must be >= 0, got {visc}")
        set_(self, "viscosity", visc)
        cs = _finite("smagorinsky_cs", self.smagorinsky_cs)
        if not (0.0 <= cs <= 1.0):
            raise ParameterError(f"smagorinsky_cs must be in [0, 1] (0.15 typical, 0 = off), got {cs}")
        set_(self, "smagorinsky_cs", cs)
        av = _finite("artificial_viscosity", self.artificial_viscosity)
        if not (0.0 <= av <= 1.0):
            raise ParameterError(f"artificial_viscosity must be in [0, 1] (0.01-0.1 usual), got {av}")
        set_(self, "artificial_viscosity", av)
        bv = _finite("bulk_viscosity", self.bulk_viscosity)
        if not (0.0 <= bv <= 1.0):
            raise ParameterError(f"bulk_viscosity must be in [0, 1] (0 = off), got {bv}")
        set_(self, "bulk_viscosity", bv)
        sh = _finite("shifting", self.shifting)
        if not (0.0 <= sh <= 1.0):
            raise ParameterError(f"shifting must be in [0, 1] (0.001-0.05 usual, 0 = off), got {sh}")
        set_(self, "shifting", sh)
        wc = _finite("wall_contact", self.wall_contact)
        if not (wc == 0.0 or 0.5 <= wc < 1.0):
            raise ParameterError(f"wall_contact must be 0 (off) or in [0.5, 1) (d_c / l0; 0.6 default), got {wc}")
        set_(self, "wall_contact", wc)
        ks = _finite("wall_roughness", self.wall_roughness)
        if not (0.0 <= ks <= self.spacing):
            raise ParameterError(f"wall_roughness must be in [0, spacing] (k_s [m], 0 = smooth walls; "
                                 f"spacing {self.spacing}), got {ks}")
        set_(self, "wall_roughness", ks)
        wr = integer(self.wall_refinement)
        if wr is None or not (1 <= wr <= MAX_WALL_REFINEMENT):
            raise ParameterError(f"wall_refinement must be an integer in [1, {MAX_WALL_REFINEMENT}] (wall particles at"
                                 f" spacing / m; 1 = the fluid's spacing), got {self.wall_refinement!r}")
        set_(self, "wall_refinement", wr)
        if wr > 1 and ks > 0.0:
            raise ParameterError("wall_roughness needs walls at the fluid's spacing: its wall function reads the"
                                 " first layer l0 / 2 from the wall particles (wall_refinement=1, or wall_roughness=0)")
        try:
            g = tuple(_finite("gravity", c) for c in self.gravity)
        except TypeError:
            raise ParameterError(f"gravity must be a pair (gx, gy), got {self.gravity!r}") from None
        if len(g) != 2:
            raise ParameterError(f"gravity must be a pair (gx, gy), got {self.gravity!r}")
        set_(self, "gravity", g)
        ramp = _finite("gravity_ramp", self.gravity_ramp)
        if ramp < 0:
            raise ParameterError(f"gravity_ramp must be >= 0, got {ramp}")
        set_(self, "gravity_ramp", ramp)
        fdt = _finite("fixed_dt", self.fixed_dt)
        if fdt < 0:
            raise ParameterError(f"fixed_dt must be >= 0 (0 = CFL time step), got {fdt}")
        set_(self, "fixed_dt", fdt)
        try:
            set_(self, "pressure_gradient", PressureGradient(self.pressure_gradient))
        except ValueError:
            opts = ", ".join(v.value for v in PressureGradient)
            raise ParameterError(f"pressure_gradient must be one of {opts}, got {self.pressure_gradient!r}") from None
        try:
            set_(self, "wall_pressure", WallPressure(self.wall_pressure))
        except ValueError:
            opts = ", ".join(v.value for v in WallPressure)
            raise ParameterError(f"wall_pressure must be one of {opts}, got {self.wall_pressure!r}") from None
        floor = _finite("wall_pressure_floor", self.wall_pressure_floor)
        if floor > 0.0:
            raise ParameterError(f"wall_pressure_floor must be <= 0 Pa (0 = walls never below atmospheric), got {floor}")
        if floor < 0.0 and self.wall_pressure == WallPressure.EOS:
            raise ParameterError("wall_pressure_floor applies to extrapolated wall pressures: use "
                                 "wall_pressure='extrapolated' or 'dynamic', or a floor of 0")
        if self.wall_refinement > 1 and self.wall_pressure == WallPressure.EOS:
            raise ParameterError("wall_refinement > 1 needs the extrapolated wall pressure: a refined wall"
                                 " particle's own number density is not the fluid's (n/n0 = 1.23 at m = 2 under"
                                 " still water), so its EOS pressure is meaningless (wall_pressure='extrapolated'"
                                 " or 'dynamic', or wall_refinement=1)")
        set_(self, "wall_pressure_floor", floor)
        threads = integer(self.threads)
        if threads is None or not 0 <= threads <= MAX_THREADS:
            raise ParameterError(f"threads must be an integer from 0 (all processors) to {MAX_THREADS},"
                                 f" got {self.threads!r}")
        set_(self, "threads", threads)
        for name in ("clip_negative_pressure", "free_slip"):
            set_(self, name, flag(name, getattr(self, name)))
        if self.free_slip and self.wall_roughness > 0.0:
            raise ParameterError("wall_roughness needs no-slip walls: a free-slip wall has no friction "
                                 "(free_slip=False, or wall_roughness=0)")
        if self.c0 is None and self.velocity_scale is None:
            raise ParameterError("give c0 (artificial sound speed) or velocity_scale (from which c0 follows)")
        if self.velocity_scale is not None:
            set_(self, "velocity_scale", _finite_positive("velocity_scale", self.velocity_scale))
        if self.c0 is not None:
            set_(self, "c0", _finite_positive("c0", self.c0))
            if self.velocity_scale is not None and self.c0 < 10.0 * self.velocity_scale:
                warnings.warn(
                    f"c0 = {self.c0:g} m/s is below 10 x velocity_scale = {10 * self.velocity_scale:g} m/s:"
                    " density errors will exceed about 1 %; raise c0",
                    WcmpsWarning,
                    stacklevel=3,
                )
        if self.velocity_bound is not None:
            set_(self, "velocity_bound", _finite_positive("velocity_bound", self.velocity_bound))
        if self.c0 is None and not math.isfinite(self.sound_speed):
            raise ParameterError(f"c0 = sound_speed_factor x velocity_scale = {self.sound_speed_factor:g} x"
                                 f" {self.velocity_scale:g} overflows to {self.sound_speed}: give smaller values")

    @property
    def sound_speed(self) -> float:
        """The artificial sound speed c0 in use [m/s]."""
        if self.c0 is not None:
            return float(self.c0)
        assert self.velocity_scale is not None
        return self.sound_speed_factor * self.velocity_scale

    @property
    def re(self) -> float:
        """Effective radius re [m]."""
        return self.re_ratio * self.spacing

    @property
    def wall_layers(self) -> int:
        """Layers of wall + ghost particles needed for a complete kernel support."""
        return max(2, math.ceil(self.re_ratio - 1e-9))

    def replace(self, **changes: Any) -> "SolverParams":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (JSON serialisable)."""
        d = asdict(self)
        d["pressure_gradient"] = self.pressure_gradient.value
        d["wall_pressure"] = self.wall_pressure.value
        d["gravity"] = list(self.gravity)
        d.pop("extra", None)
        return d


#: Coefficient of the Manning-Strickler form of the rough-wall law, V / u* = 8.25 (R / k_s)^(1/6).
MANNING_STRICKLER = 8.25


def roughness_from_manning(n: float, *, gravity: float = 9.81) -> float:
    """The equivalent sand roughness k_s [m] of a Manning coefficient n [s/m^(1/3)], for
    :attr:`SolverParams.wall_roughness`: k_s = (8.25 sqrt(g) n)^6, from the Manning-Strickler
    power law V / u* = 8.25 (R / k_s)^(1/6) of rough turbulent flow (n = 0.014, finished
    concrete: k_s = 2.2 mm). Raises :class:`ParameterError` for an n or g that is not a
    positive finite number."""
    nv = _finite_positive("Manning n", n)
    gv = _finite_positive("gravity", gravity)
    try:
        return (MANNING_STRICKLER * math.sqrt(gv) * nv) ** 6
    except OverflowError:  # n of about 1e50 or more: no channel's
        raise ParameterError(f"Manning n = {n!r} gives a roughness beyond floating point: n is about 0.01-0.1"
                             " s/m^(1/3)") from None
