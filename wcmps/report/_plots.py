"""Figures of the validation report (matplotlib, object API, Agg canvas, no pyplot).

Every function here takes plain data (dicts, lists, paths) and writes one PNG, so
that figures can be rendered in worker processes.  They return ``(path, note)``:
``path`` is None when no figure could be drawn and ``note`` says why.
"""
from __future__ import annotations

import math
import re
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ._files import part_file

DPI = 150
WIDTH_IN = 6.4          # about the PDF frame width (17 cm) so fonts keep their size
LINE_HEIGHT_IN = 3.7

_RC: dict[Any, Any] = {  # matplotlib rcParams (its stubs type the keys as literals)
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.0,
    "legend.fontsize": 8.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
}

# markers used in turn for "markers" curves (reference data, experiments)
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">")


# fixed margins (inches) of the fast layout; widened once if something sticks out
_MARGIN_IN = {"left": 0.78, "right": 0.18, "bottom": 0.52, "top": 0.34}


def _figure(w: float, h: float, constrained: bool = False) -> Figure:
    fig = Figure(figsize=(w, h), dpi=DPI, layout="constrained" if constrained else None)
    FigureCanvasAgg(fig)
    if not constrained:
        m = _MARGIN_IN
        fig.subplots_adjust(left=m["left"] / w, right=1 - m["right"] / w,
                            bottom=m["bottom"] / h, top=1 - m["top"] / h)
    return fig


def _text_extents(fig: Figure, renderer) -> list:
    """Window extents of everything drawn around the axes (after a draw)."""
    out = []
    for ax in fig.axes:
        bb = ax.get_tightbbox(renderer)
        if bb is not None:
            out.append(bb)
    return out


def _agg(fig: Figure) -> FigureCanvasAgg:
    """The figure's Agg canvas (every figure here is made with one, :func:`_figure`)."""
    canvas = fig.canvas
    if not isinstance(canvas, FigureCanvasAgg):
        raise TypeError(f"a report figure needs an Agg canvas, got {type(canvas).__name__}")
    return canvas


def _draw(fig: Figure) -> None:
    """Draw the figure; with the fast layout, widen the margins and redraw once
    if a label or tick label would be cut off at the figure edge."""
    canvas = _agg(fig)
    canvas.draw()
    if fig.get_layout_engine() is not None:
        return
    renderer = canvas.get_renderer()
    wpx, hpx = canvas.get_width_height()
    pad = 4.0
    ext = _text_extents(fig, renderer)
    if not ext:
        return
    x0 = min(b.x0 for b in ext)
    x1 = max(b.x1 for b in ext)
    y0 = min(b.y0 for b in ext)
    y1 = max(b.y1 for b in ext)
    over = (max(0.0, pad - x0), max(0.0, x1 - (wpx - pad)),
            max(0.0, pad - y0), max(0.0, y1 - (hpx - pad)))
    if not any(o > 0.5 for o in over):
        return
    sp = fig.subplotpars
    left = min(sp.left + over[0] / wpx, 0.45)
    right = max(sp.right - over[1] / wpx, left + 0.3)
    bottom = min(sp.bottom + over[2] / hpx, 0.45)
    top = max(sp.top - over[3] / hpx, bottom + 0.3)
    fig.subplots_adjust(left=left, right=right, bottom=bottom, top=top)
    canvas.draw()


def _save(fig: Figure, out: Path) -> Path:
    """Draw and write an RGB PNG (no alpha channel: smaller, and the PDF writer
    needs no soft mask)."""
    from PIL import Image as PILImage

    out.parent.mkdir(parents=True, exist_ok=True)
    fig.patch.set_facecolor("white")
    _draw(fig)
    canvas = _agg(fig)
    w, h = canvas.get_width_height()
    img = PILImage.frombuffer("RGBA", (w, h), canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
    with part_file(out) as tmp:
        img.convert("RGB").save(tmp, format="PNG", dpi=(DPI, DPI), compress_level=6)
    return out


TITLE_WIDTH = 72
"""Plot titles longer than this many characters are wrapped onto further lines (the figure
is a fixed width; a long title would otherwise run off both edges)."""


def wrapped_title(title: str | None) -> str:
    """``title`` broken at spaces into lines of at most ``TITLE_WIDTH`` characters."""
    return "\n".join(textwrap.wrap(title, TITLE_WIDTH)) if title else ""


def _axes(fig: Figure, spec: dict[str, Any]):
    ax = fig.add_subplot(1, 1, 1)
    ax.set_title(wrapped_title(spec.get("title")), fontsize=_RC["axes.titlesize"])
    ax.set_xlabel(spec.get("xlabel") or "", fontsize=_RC["axes.labelsize"])
    ax.set_ylabel(spec.get("ylabel") or "", fontsize=_RC["axes.labelsize"])
    ax.tick_params(labelsize=_RC["xtick.labelsize"])
    ax.grid(True, which="major", alpha=0.35, linewidth=0.6)
    return ax


def _finite(a: np.ndarray) -> np.ndarray:
    return a[np.isfinite(a)]


LEGEND_INSIDE_MAX = 8
"""A line plot with more labelled entries than this gets its legend below the axes, in
columns, and a taller figure: inside, a legend that long covers the data."""
LEGEND_COLUMNS = 3
LEGEND_ROW_IN = 0.15     # height of one legend row below the axes [in]


def _legend(ax, *, below_columns: int = 0) -> None:
    """The axes' legend: inside them, or (``below_columns`` > 0) in that many columns in
    the band kept free at the foot of the figure."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    if below_columns:
        ax.figure.legend(handles, labels, fontsize=_RC["legend.fontsize"] - 0.5, framealpha=0.85,
                         loc="lower center", bbox_to_anchor=(0.5, 0.01), ncol=below_columns)
    else:
        ax.legend(handles, labels, fontsize=_RC["legend.fontsize"], framealpha=0.85)


def _palette(n_curves: int) -> tuple | None:
    """Colours for more curves than the default cycle's 10 (which would give two curves one
    colour): a 20-colour cycle; None (the default cycle) for 10 or fewer."""
    if n_curves <= 10:
        return None
    from matplotlib import colormaps

    return tuple(colormaps["tab20"].colors)  # type: ignore[attr-defined]  # a ListedColormap


def _legend_labels(spec: dict[str, Any]) -> list[str]:
    """The legend entries a line plot will have."""
    out = [str(c["label"]) for c in spec.get("curves") or [] if c.get("label")]
    out += [str(h["label"]) for h in spec.get("hlines") or [] if h.get("label")]
    out += [str(v["label"]) for v in spec.get("vlines") or [] if isinstance(v, dict) and v.get("label")]
    return out


def _apply_limits(ax, spec: dict[str, Any]) -> None:
    for key, setter in (("xlim", ax.set_xlim), ("ylim", ax.set_ylim)):
        lim = spec.get(key)
        if isinstance(lim, (list, tuple)) and len(lim) == 2:
            setter(*[None if v is None else float(v) for v in lim])


def _log_ok(arrays: list[np.ndarray]) -> bool:
    """Whether there is something positive to draw on a log axis."""
    return any(np.any(_finite(a) > 0) for a in arrays)


AUTO_LOG_RATIO = 20.0
"""A line plot that sets neither ``logy`` nor ``ylim`` is drawn on a log y axis when all its
values (and horizontal lines) are positive and the largest is at least this many times the
median: on a linear axis a few spikes then set the scale and the bulk of the data, with any
threshold line near it, sits squashed on the floor (the Dahan Ghaleh cavitation index: 0.5 to
205 with median 3.3 and the 1.8 line). The figure's note says so."""


def _auto_log_y(spec: dict[str, Any], ys: list[np.ndarray]) -> str | None:
    """The note for a y axis :data:`AUTO_LOG_RATIO` puts on a log scale, None to keep it linear."""
    if spec.get("logy") or spec.get("ylim") is not None:
        return None
    y = np.concatenate([_finite(a) for a in ys]) if ys else np.empty(0)
    lines = [float(h["y"]) for h in spec.get("hlines") or []]
    if y.size < 3 or np.any(y <= 0) or any(not v > 0 for v in lines):
        return None
    med = float(np.median(y))
    if float(y.max()) < AUTO_LOG_RATIO * med:
        return None
    return (f"log y axis: the values span {y.min():.3g} to {y.max():.3g} with median {med:.3g}, "
            f"so a linear axis would be set by a few peaks")


# ---------------------------------------------------------------------- line


def render_line(spec: dict[str, Any], out: Path) -> tuple[Path | None, str]:
    curves = spec.get("curves") or []
    if not curves:
        return None, "plot has no curves"
    labels = _legend_labels(spec)
    columns = 0
    extra = 0.0
    if len(labels) > LEGEND_INSIDE_MAX:  # the legend goes in a band under the axes and their labels
        columns = LEGEND_COLUMNS if max(len(t) for t in labels) <= 28 else 2
        extra = math.ceil(len(labels) / columns) * LEGEND_ROW_IN + 0.2
    fig = _figure(WIDTH_IN, LINE_HEIGHT_IN + extra)
    if columns:
        h = LINE_HEIGHT_IN + extra
        fig.subplots_adjust(bottom=(_MARGIN_IN["bottom"] + extra) / h, top=1 - _MARGIN_IN["top"] / h)
    ax = _axes(fig, spec)
    xs, ys = [], []
    nmark = 0
    notes = []
    palette = _palette(len(curves))
    for i, c in enumerate(curves):
        x = np.asarray([np.nan if v is None else v for v in c.get("x", [])], dtype=float)
        y = np.asarray([np.nan if v is None else v for v in c.get("y", [])], dtype=float)
        xs.append(x)
        ys.append(y)
        style = str(c.get("style") or "line")
        kw: dict[str, Any] = {"label": c.get("label") or None}
        if c.get("color"):
            kw["color"] = c["color"]
        elif palette is not None:
            kw["color"] = palette[i % len(palette)]
        if style == "markers":
            kw.update(linestyle="none", marker=_MARKERS[nmark % len(_MARKERS)],
                      markersize=4.5, markerfacecolor="none", markeredgewidth=1.0)
            nmark += 1
        elif style in ("line+markers", "linemarkers"):
            kw.update(linewidth=1.3, marker=_MARKERS[nmark % len(_MARKERS)], markersize=3.5)
            nmark += 1
        elif style == "dashed":
            kw.update(linewidth=1.3, linestyle="--")
        else:
            kw.update(linewidth=1.4)
        if palette is not None and i >= len(palette) and "linestyle" not in kw and "color" not in c:
            kw["linestyle"] = ":"  # past 20 curves the colours repeat: tell the second round apart
        ax.plot(x, y, **kw)
    for h in spec.get("hlines") or []:
        ax.axhline(float(h["y"]), color=h.get("color", "0.25"), linestyle="--", linewidth=1.0,
                   label=h.get("label") or None)
    for v in spec.get("vlines") or []:
        if isinstance(v, dict) and isinstance(v.get("x"), (int, float)):
            ax.axvline(float(v["x"]), color=v.get("color", "0.25"), linestyle=":",
                       linewidth=1.0, label=v.get("label") or None)
    if spec.get("logx"):
        if _log_ok(xs):
            ax.set_xscale("log")
        else:
            notes.append("no positive x values: linear x axis used")
    auto_log = _auto_log_y(spec, ys)
    if spec.get("logy"):
        if _log_ok(ys):
            ax.set_yscale("log")
        else:
            notes.append("no positive y values: linear y axis used")
    elif auto_log:
        ax.set_yscale("log")
        notes.append(auto_log)
    if spec.get("logx") or spec.get("logy") or auto_log:
        ax.grid(True, which="minor", alpha=0.15, linewidth=0.4)
    _apply_limits(ax, spec)
    _legend(ax, below_columns=columns)
    return _save(fig, out), "; ".join(notes)


# ---------------------------------------------------------------------- bar


def render_bar(spec: dict[str, Any], out: Path) -> tuple[Path | None, str]:
    cats = [str(c) for c in spec.get("categories") or []]
    series = spec.get("series")
    if series is None:
        series = [{"label": None, "values": spec.get("values") or []}]
    if not cats or not series:
        return None, "bar plot has no data"
    fig = _figure(WIDTH_IN, LINE_HEIGHT_IN)
    ax = _axes(fig, spec)
    n = len(series)
    width = 0.8 / n
    pos = np.arange(len(cats), dtype=float)
    for i, s in enumerate(series):
        vals = np.asarray([np.nan if v is None else v for v in s["values"]], dtype=float)
        ax.bar(pos + (i - (n - 1) / 2) * width, vals, width * 0.95,
               label=s.get("label") or None)
    ax.set_xticks(pos)
    rot = 30 if max(len(c) for c in cats) * len(cats) > 60 else 0
    ax.set_xticklabels(cats, rotation=rot, ha="right" if rot else "center")
    ax.grid(False, axis="x")
    for h in spec.get("hlines") or []:
        ax.axhline(float(h["y"]), color=h.get("color", "0.25"), linestyle="--", linewidth=1.0,
                   label=h.get("label") or None)
    if spec.get("logy"):
        ax.set_yscale("log")
    _apply_limits(ax, spec)
    _legend(ax)
    return _save(fig, out), ""


# ---------------------------------------------------------------------- scatter


def _marker_size(ax_width_in: float, xrange_: float, spacing: float) -> float:
    """Marker area (pt^2) so that a square marker about fills one particle spacing."""
    if not (xrange_ > 0 and spacing > 0):
        return 2.0
    side_pt = ax_width_in * 72.0 * spacing / xrange_
    return float(np.clip((0.95 * side_pt) ** 2, MIN_MARKER_PT2, 30.0))


MIN_MARKER_PT2 = (1.25 * 72.0 / DPI) ** 2
"""The smallest particle marker: 1.25 pixels a side. Below a pixel (a 180 m spillway at
0.1 m: 0.4 px per spacing) the squares drew as scattered dots and the walls vanished."""


def _spacing(x: np.ndarray, y: np.ndarray) -> float:
    """Typical particle spacing: median nearest-neighbour distance of a sample."""
    n = len(x)
    if n < 2:
        return 0.0
    try:
        from scipy.spatial import cKDTree
    except ImportError:  # pragma: no cover - scipy is a dependency in practice
        area = max(np.ptp(x), 1e-12) * max(np.ptp(y), 1e-12)
        return math.sqrt(area / n)
    pts = np.column_stack([x, y])
    tree = cKDTree(pts)
    rng = np.random.default_rng(0)
    sample = pts if n <= 2000 else pts[rng.choice(n, 2000, replace=False)]
    d, _ = tree.query(sample, k=2)
    nn = d[:, 1]
    nn = nn[nn > 0]
    return float(np.median(nn)) if nn.size else 0.0


def render_scatter(spec: dict[str, Any], results_dir: Path, out: Path) -> tuple[Path | None, str]:
    rel = spec.get("npz") or ""
    path = (results_dir / rel) if rel else None
    if path is None or not path.is_file():
        return None, f"snapshot file `{rel}` not found in the results directory; plot omitted"
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("x", "y", "c") if k not in z.files]
            if missing:
                return None, f"snapshot file `{rel}` lacks array(s) {', '.join(missing)}; plot omitted"
            x = np.asarray(z["x"], dtype=float).ravel()
            y = np.asarray(z["y"], dtype=float).ravel()
            c = np.asarray(z["c"], dtype=float).ravel()
            wx = np.asarray(z["wall_x"], dtype=float).ravel() if "wall_x" in z.files else None
            wy = np.asarray(z["wall_y"], dtype=float).ravel() if "wall_y" in z.files else None
    except Exception as e:  # corrupt zip, bad pickle, ... : note, never crash
        return None, (f"snapshot file `{rel}` could not be read as a NumPy .npz archive "
                      f"({type(e).__name__}); plot omitted")
    if not (len(x) == len(y) == len(c)):
        return None, f"snapshot file `{rel}`: x, y, c have different lengths; plot omitted"
    if wx is not None and (wy is None or len(wx) != len(wy)):
        wx = wy = None
    ok = np.isfinite(x) & np.isfinite(y)
    x, y, c = x[ok], y[ok], c[ok]
    allx = x if wx is None else np.concatenate([x, wx])
    ally = y if wy is None else np.concatenate([y, wy])
    if allx.size == 0:
        return None, f"snapshot file `{rel}` holds no particles; plot omitted"
    x0, x1 = float(allx.min()), float(allx.max())
    y0, y1 = float(ally.min()), float(ally.max())
    xr, yr = max(x1 - x0, 1e-12), max(y1 - y0, 1e-12)
    # figure height from the aspect ratio of the domain (plus title, labels, colorbar)
    ax_w = WIDTH_IN - 1.6
    ax_h = float(np.clip(ax_w * yr / xr, 1.2, 6.5))
    fig_w = WIDTH_IN
    if ax_w * yr / xr > 6.5:               # tall domain: narrow axes and figure
        ax_w = max(6.5 * xr / yr, 1.0)
        fig_w = min(WIDTH_IN, ax_w + 2.0)
    fig = _figure(fig_w, ax_h + 0.9, constrained=True)
    ax = _axes(fig, spec)
    ax.grid(True, alpha=0.2, linewidth=0.5)
    ax.set_axisbelow(True)
    dx = _spacing(allx, ally)
    s = _marker_size(ax_w, xr, dx)
    if wx is not None and wx.size:
        ax.scatter(wx, wy, s=s, c="0.45", marker="s", linewidths=0, label="wall")
    finite_c = _finite(c)
    vmin = spec.get("vmin")
    vmax = spec.get("vmax")
    if finite_c.size:
        vmin = float(finite_c.min()) if vmin is None else float(vmin)
        vmax = float(finite_c.max()) if vmax is None else float(vmax)
        if vmin == vmax:
            vmin, vmax = vmin - 0.5, vmax + 0.5
    else:
        vmin, vmax = 0.0, 1.0
    import matplotlib as mpl

    try:
        cmap = mpl.colormaps[str(spec.get("cmap") or "viridis")]
    except KeyError:
        cmap = mpl.colormaps["viridis"]
    cmap = cmap.with_extremes(bad="0.8")        # NaN values drawn light grey
    sc = ax.scatter(x, y, c=c, s=s, marker="s", linewidths=0, cmap=cmap, vmin=vmin,
                    vmax=vmax, plotnonfinite=True)
    ax.set_aspect("equal", adjustable="box")
    pad = 0.02 * max(xr, yr)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    _apply_limits(ax, spec)
    cb = fig.colorbar(sc, ax=ax, shrink=0.9, pad=0.02)
    cb.set_label(spec.get("clabel") or "", fontsize=_RC["axes.labelsize"])
    cb.ax.tick_params(labelsize=_RC["ytick.labelsize"])
    if wx is not None and wx.size:  # a legend marker of a readable size, whatever the particles' size
        ax.legend(fontsize=_RC["legend.fontsize"], framealpha=0.85, markerscale=max(1.0, (20.0 / s) ** 0.5))
    note = f"{x.size} fluid particles" + (f", {wx.size} wall particles" if wx is not None else "")
    return _save(fig, out), note


# ---------------------------------------------------------------------- pareto


_RESOLUTION_TOKEN = re.compile(r"^(?:[A-Za-z]+/l0|dx|l0|N|resolution|spacing)=", re.IGNORECASE)


def pareto_case(label: str) -> str:
    """The case a run's label names, without its resolution: ``He/Hd=1 Hd/l0=10`` ->
    ``He/Hd=1``, ``Q=600 dx=0.3 1:100`` -> ``Q=600 1:100``, ``a/l0=20`` -> ``''``. Runs
    of one case at several resolutions are one series of the run-time/error plot; lines
    never join different cases (heads, discharges, flow regimes)."""
    return " ".join(t for t in label.split() if not _RESOLUTION_TOKEN.match(t))


def render_pareto(points: list[tuple[str, float, float]], spec: dict[str, Any],
                  out: Path) -> tuple[Path | None, str]:
    """points: (label, cost, error). Log-log scatter, each point labelled; the runs of one
    case (:func:`pareto_case`) at several resolutions joined by a line, in their own colour."""
    good = [(lab, c, e) for lab, c, e in points
            if c is not None and e is not None and math.isfinite(c) and math.isfinite(e)
            and c > 0 and e > 0]
    dropped = len(points) - len(good)
    if len(good) < 2:
        return None, (f"fewer than 2 runs with a positive finite {spec['error_metric']} "
                      f"and {spec['cost_metric']}")
    fig = _figure(WIDTH_IN, LINE_HEIGHT_IN)
    ax = _axes(fig, spec)
    good.sort(key=lambda p: p[1])
    cx = np.array([p[1] for p in good])
    ey = np.array([p[2] for p in good])
    cases: dict[str, list[tuple[float, float]]] = {}
    for lab, c_, e_ in good:
        cases.setdefault(pareto_case(lab), []).append((c_, e_))
    many = len(cases) > 1
    for k, (case, pts) in enumerate(cases.items()):
        color = f"C{k % 10}" if many and len(cases) <= 10 else "C0"
        px = np.array([q[0] for q in pts])
        py = np.array([q[1] for q in pts])
        if len(pts) > 1:  # one case at several resolutions
            ax.plot(px, py, color=color, linewidth=0.9, alpha=0.6, zorder=1)
        label = (case or "runs") if many and len(cases) <= 10 else ("runs" if k == 0 else None)
        ax.scatter(px, py, s=28, zorder=3, color=color, edgecolors="k", linewidths=0.5, label=label)
    for lab, c_, e_ in good:
        ax.annotate(lab, (c_, e_), textcoords="offset points", xytext=(5, 4), fontsize=7.5)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(True, which="minor", alpha=0.15, linewidth=0.4)
    for h in spec.get("hlines") or []:
        if h["y"] > 0:
            ax.axhline(float(h["y"]), color="C3", linestyle="--", linewidth=1.0,
                       label=h.get("label"))
    # leave room for the labels on the right
    lo, hi = cx.min(), cx.max()
    ax.set_xlim(lo / 1.5, hi * 2.0)
    _legend(ax)
    note = f"{dropped} run(s) without a positive finite value not shown" if dropped else ""
    return _save(fig, out), note


# ---------------------------------------------------------------------- dispatch


def render_job(job: dict[str, Any]) -> tuple[str | None, str]:
    """Render one figure job (picklable dicts in and out)."""
    import matplotlib as mpl

    out = Path(job["out"])
    kind = job["kind"]
    try:
        with mpl.rc_context(_RC):
            return _render(kind, job, out)
    except Exception as e:  # a figure must never abort the whole report
        return None, f"figure could not be drawn ({type(e).__name__}: {e})"


def _render(kind: str, job: dict[str, Any], out: Path) -> tuple[str | None, str]:
    if kind == "line":
        p, note = render_line(job["spec"], out)
    elif kind == "scatter":
        p, note = render_scatter(job["spec"], Path(job["results_dir"]), out)
    elif kind == "bar":
        p, note = render_bar(job["spec"], out)
    elif kind == "pareto":
        p, note = render_pareto(job["points"], job["spec"], out)
    else:
        return None, f"plot kind {kind!r} is not supported by this report version"
    return (str(p) if p is not None else None), note
