"""The solver defaults used by every rung, in one place.

Values chosen by measurement on the ladder (see the validation report): re/l0 = 3.1,
Courant 0.2, beta = 0.97, c0 = 15 u_scale (the dam-break stability map: with c0 = 10 u_scale
the default Courant number sits next to runs that diverge at the wall impact; with 15 every
Courant number and re/l0 tried was stable and the wall-pressure noise halved), the Koshizuka min-pressure gradient and a
numerical (artificial) viscosity alpha = 0.01 (nu_art = alpha c0 l0, between fluid particles):
without it the plain scheme's acoustic noise grows until the still-water tank blows up and
the dam break diverges at the wall impact. alpha was 0.05 until measured on the weirs: with
c0 = 15 u_scale that viscosity is nu_art = 0.75 u_scale l0, a numerical Reynolds number of
order 1-10 over a weir crest, and it raised the upstream head (broad-crested weir, h = 0.15 m,
l0 = 0.01 m, 2.5 s: head +9.9 % / +3.6 % / +1.4 % and C error 13.8 % / 4.3 % / 2.1 % at
alpha = 0.05 / 0.02 / 0.01). The price of 0.01, also measured: the still tank keeps a bounded
residual kinetic energy E_k/E_p of about 3e-4 (1.7e-5 at 0.05) and the dam-break stability
region shrinks (c0 = 10 u_scale with re/l0 = 4.0 diverges at the impact; the default c0 = 15
u_scale, re/l0 = 3.1 is stable at every Courant number tried). Wall pressure
is extrapolated from the fluid (``WallPressure.EXTRAPOLATED``, the SolverParams default)
and Fickian particle shifting kappa = 0.01 keeps the particle distribution regular.
Measured on the hydrostatic tank at H/l0 = 20 over 10 sqrt(H/g) (1 thread):
pressure RMS / bottom error 3.2 % / 10.3 % (EOS walls, no shifting), 2.3 % / 3.4 %
(extrapolated walls), 1.6 % / 1.8 % (extrapolated walls + shifting 0.01).
"""

from __future__ import annotations

from typing import Any

from .params import SolverParams

__all__ = ["default_params"]

DEFAULTS: dict[str, Any] = {
    "re_ratio": 3.1,
    "courant": 0.2,
    "beta": 0.97,
    "sound_speed_factor": 15.0,
    "artificial_viscosity": 0.01,
    "viscosity": 1.0e-6,
    "shifting": 0.01,
}


def default_params(spacing: float, *, velocity_scale: float, **overrides: Any) -> SolverParams:
    """SolverParams with the ladder's defaults for a spacing and a velocity scale."""
    kw = dict(DEFAULTS)
    kw.update(overrides)
    return SolverParams(spacing=spacing, velocity_scale=velocity_scale, **kw)
