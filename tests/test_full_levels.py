"""Every rung's cases build at the resolutions of its ``--full`` level (the level CI never
runs): a scene that does not fit its domain box or an inlet outside it is a clear error
before a long run starts, and this keeps such errors out of the full level (the ogee's
Hd/l0 = 20 once stopped at the start with a GeometryError). Builds only, no steps."""

from __future__ import annotations

import pytest

from wcmps.benchmarks.dahan_ghaleh import case as dahan_ghaleh
from wcmps.benchmarks.dam_break import case as dam_break
from wcmps.benchmarks.hydrostatic import case as hydrostatic
from wcmps.benchmarks.ogee import case as ogee
from wcmps.benchmarks.open_channel import case as open_channel
from wcmps.benchmarks.weirs import broad_crested
from wcmps.validation import Level

FULL = Level.FULL


def _cases():
    for res, _, _ in hydrostatic._levels(FULL):
        yield f"hydrostatic H/l0={res}", lambda r=res: hydrostatic.setup(resolution=r, threads=1)
    for res, _ in dam_break._levels(FULL):
        yield f"dam_break a/l0={res}", lambda r=res: dam_break.setup(resolution=r, threads=1)
    lv = open_channel._levels(FULL)
    for name in lv["cases"]:
        c = open_channel.CASES[name]
        yield (f"open_channel {name}", lambda c=c, res=lv["resolution"]: open_channel.setup(
            velocity=c["U"], slope=c["slope"], resolution=res,
            imposed_level=c.get("imposed_level", False), threads=1))
    lv = broad_crested._levels(FULL)
    for h, L in lv["cases"]:
        yield (f"broad_crested h={h} L={L}",
               lambda h=h, L=L, dx=broad_crested.case_spacing(h, lv["spacing"], lv.get("min_head_cells")):
               broad_crested.setup(head=h, spacing=dx, crest_length=L, threads=1))
    for hr, res in ogee._levels(FULL)["runs"]:
        yield f"ogee He/Hd={hr} Hd/l0={res}", lambda hr=hr, res=res: ogee.setup(head_ratio=hr, resolution=res,
                                                                               threads=1)
    for q, dx, scale in dahan_ghaleh._levels(FULL)["runs"]:
        yield (f"dahan_ghaleh Q={q} dx={dx} 1:{scale:g}",
               lambda q=q, dx=dx, scale=scale: dahan_ghaleh.setup(discharge=q, spacing=dx, scale=scale, threads=1))


CASES = list(_cases())


@pytest.mark.parametrize("build", [c[1] for c in CASES], ids=[c[0] for c in CASES])
def test_full_level_case_builds(build) -> None:
    sim = build()
    assert sim.n_fluid > 0
    assert sim.step == 0
