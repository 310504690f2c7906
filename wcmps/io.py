"""Input/output: VTU/PVD output for ParaView, HDF5 snapshots, checkpoints and restart.

VTU output
    :func:`write_vtu` writes one particle cloud as a VTK XML unstructured grid of
    ``vertex`` cells, :class:`PvdWriter` a ParaView ``.pvd`` time collection, and
    :class:`VtuOutput` is a callback that does both on a schedule::

        sim.add_callback(Every(dt=0.01), VtuOutput("out"))      # out/particles_00000.vtu ...
                                                                # + out/particles.pvd
    The VTU files are written with `meshio <https://github.com/nschloe/meshio>`_: a
    well-kept, widely used library with a tested VTU writer *and reader* (the tests read
    every file back with it), instead of a hand-rolled XML writer. Point data: ``pressure``
    [Pa], ``velocity`` [m/s] (3 components, z = 0), ``number_density`` [-], ``kind`` (int,
    :class:`~wcmps.scene.Kind` codes), ``free_surface`` (int, 0/1), ``id`` (int).

HDF5 snapshots
    :func:`write_snapshot` / :func:`read_snapshot` (h5py): the full solver state in the
    core's internal order (``x y u v p n xb yb kind surface id``) with ``time``, ``step``,
    ``dt``, the :class:`~wcmps.params.SolverParams` (``params.to_dict()`` as a JSON
    attribute), the scene fingerprint, the wcmps version, a format version and a SHA-256
    checksum. Layout (format version 2)::

        /                      attrs: format = "wcmps-snapshot", format_version = 2,
                               wcmps_version, time, dt, step, n_active, n_static,
                               scene_particles, capacity, params (JSON),
                               scene_fingerprint (absent for a ParticleSet),
                               particles_fingerprint, checksum_algorithm = "sha256",
                               checksum (hex); format version 2 adds open_boundaries
                               (JSON: the inlets' rows and the outlets as laid out, the
                               inlets' travel since the last entry, the next particle id,
                               the entered / removed counts and whether the next step
                               rebuilds the neighbour list, ``list_dirty``, taken as
                               false when absent; absent for a closed scene)
        /particles/<field>     1-D datasets, internal order, float64 / int8 / int32
        /scene/<field>         the initial particle set the simulation was built from
                               (x y u v kind wall_of; attrs bounds, spacing, layers),
                               checked against particles_fingerprint on reading, so a
                               file is self-contained (:func:`simulation_from_snapshot`)

    The checksum covers every /particles array (name, dtype, shape and bytes, in a fixed
    order) and the attributes that define the state (time, dt, step, n_active, n_static,
    params, scene_fingerprint, particles_fingerprint, open_boundaries): see
    :func:`_checksum`. The /scene arrays are checked by ``particles_fingerprint``, which the
    checksum covers; a file without the /scene group still restores into a simulation built
    from its scene (:func:`load_checkpoint`), but :func:`simulation_from_snapshot` needs it.

Checkpoint / restart
    :func:`save_checkpoint` writes a snapshot atomically (a temporary file in the same
    directory, flushed and fsync'ed, verified, then ``os.replace``), so a crash while
    writing never leaves a corrupt or half-written latest checkpoint.
    :func:`load_checkpoint` restores it into a :class:`~wcmps.simulation.Simulation`
    built from the same scene and parameters; the continued run is bitwise identical to
    an uninterrupted one (the core's ``set_state`` restores the build positions ``xb,
    yb``, the internal particle order and whether the next step rebuilds the neighbour
    list, and rebuilds the same neighbour list).
    :class:`CheckpointEvery` is a callback that checkpoints on a schedule.

What a checkpoint does *not* hold: ``Simulation.stats`` (run cost counters),
``Simulation.energy_log``, the callbacks and their schedules, probes and any other
Python-side object. With open boundaries it holds their state (the inlets' travel, which
decides when the next particle enters, and the next particle id), and the simulation it is
loaded into must have the same inlets and outlets; its capacity may differ from the writing
run's (a bigger store) as long as it holds the active particles. The core's ``entered`` /
``removed`` counters restart at 0 on loading (the totals at the checkpoint are in the
``open_boundaries`` entry of :func:`read_snapshot`). Register the callbacks on the new
simulation *before* loading: their
schedules are then moved on to the restored time as if the run had not stopped, which
keeps the continuation bitwise identical (see :func:`load_checkpoint`).
"""

from __future__ import annotations

import errno
import contextlib
import hashlib
import json
import math
import os
import shutil
import tempfile
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Union

import numpy as np

from .errors import CheckpointError, ParameterError
from .params import MAX_THREADS, SolverParams, WcmpsWarning, flag, integer
from .scene import Kind
from .simulation import Every, Simulation, State

if TYPE_CHECKING:  # pragma: no cover
    from .scene import ParticleSet

__all__ = [
    "FORMAT_VERSION",
    "write_vtu",
    "PvdWriter",
    "VtuOutput",
    "write_snapshot",
    "read_snapshot",
    "snapshot_state",
    "save_checkpoint",
    "load_checkpoint",
    "simulation_from_snapshot",
    "CheckpointEvery",
    "CheckpointFallbackWarning",
]

PathLike = Union[str, "os.PathLike[str]"]

#: Version of the HDF5 snapshot/checkpoint layout written by this module.
FORMAT_VERSION = 2
_FORMAT_NAME = "wcmps-snapshot"

#: State arrays in internal order (the fields of ``Solver.set_state``) and their dtypes.
STATE_FIELDS: dict[str, np.dtype] = {
    "x": np.dtype(np.float64), "y": np.dtype(np.float64),
    "u": np.dtype(np.float64), "v": np.dtype(np.float64),
    "p": np.dtype(np.float64), "n": np.dtype(np.float64),
    "xb": np.dtype(np.float64), "yb": np.dtype(np.float64),
    "kind": np.dtype(np.int8), "surface": np.dtype(np.int8), "id": np.dtype(np.int32),
}

#: Parameters that do not change results (compared on load only if ``strict_threads``):
#: the core's parallel loops are deterministic and independent of the thread count.
_RESULT_NEUTRAL_PARAMS = frozenset({"threads"})


# ============================================================================ VTU / PVD

def _point_arrays(obj: Any) -> dict[str, np.ndarray]:
    """id-sorted x, y, u, v, p, n, kind, surface, id of a Simulation, State or snapshot."""
    if isinstance(obj, Simulation):
        obj = obj.state()
    if isinstance(obj, State):
        return {k: np.asarray(getattr(obj, k)) for k in ("x", "y", "u", "v", "p", "n", "kind", "surface", "id")}
    if isinstance(obj, Mapping) and "arrays" in obj:
        a = obj["arrays"]
        order = np.argsort(a["id"], kind="stable")
        return {k: np.asarray(a[k])[order] for k in ("x", "y", "u", "v", "p", "n", "kind", "surface", "id")}
    raise TypeError(f"write_vtu needs a Simulation, a State or a read_snapshot() dict, got {type(obj).__name__}")


def write_vtu(sim_or_state: Simulation | State | Mapping[str, Any], path: PathLike, *,
              fluid_only: bool = False) -> Path:
    """Write the particles as a VTU point cloud (``vertex`` cells), sorted by particle id.

    Args:
        sim_or_state: a :class:`Simulation` (its current state), a :class:`State` or a
            dict from :func:`read_snapshot`.
        path: the ``.vtu`` file to write (parent directories are created).
        fluid_only: write only fluid particles (default: all, walls and ghosts included).

    Point data: ``pressure`` [Pa], ``velocity`` [m/s] (N x 3, z = 0), ``number_density``,
    ``kind`` (int32 :class:`Kind` codes), ``free_surface`` (int32 0/1), ``id`` (int32).
    Field data: ``TimeValue``, the simulated time [s] (what ParaView shows for a frame opened
    without its ``.pvd``). Returns the path written. NaN or inf in a position, velocity, pressure or number density
    is written as it is, with a :class:`~wcmps.WcmpsWarning` counting the particles.
    """
    import meshio

    fluid_only = flag("fluid_only", fluid_only)
    a = _point_arrays(sim_or_state)
    if fluid_only:
        keep = a["kind"] == Kind.FLUID
        a = {k: v[keep] for k, v in a.items()}
    _warn_non_finite(a, path)
    n = len(a["x"])
    points = np.zeros((n, 3), dtype=np.float64)
    points[:, 0] = a["x"]
    points[:, 1] = a["y"]
    velocity = np.zeros((n, 3), dtype=np.float64)
    velocity[:, 0] = a["u"]
    velocity[:, 1] = a["v"]
    point_data = {
        "pressure": np.ascontiguousarray(a["p"], dtype=np.float64),
        "velocity": velocity,
        "number_density": np.ascontiguousarray(a["n"], dtype=np.float64),
        "kind": a["kind"].astype(np.int32),
        "free_surface": (a["surface"] != 0).astype(np.int32),
        "id": a["id"].astype(np.int32),
    }
    cells = [meshio.CellBlock("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meshio.Mesh(points, cells, point_data=point_data).write(path, file_format="vtu")
    t = _time_of(sim_or_state)
    if t is not None:
        _add_time_value(path, t)
    return path


def _time_of(obj: Any) -> float | None:
    """The simulated time of a Simulation, State or snapshot dict (None if it has none)."""
    if isinstance(obj, (Simulation, State)):
        return float(obj.time)
    if isinstance(obj, Mapping) and isinstance(obj.get("time"), (int, float)):
        return float(obj["time"])
    return None


def _add_time_value(path: Path, t: float) -> None:
    """Give a VTU file its simulated time as the ``TimeValue`` field data ParaView reads, so
    a frame opened on its own (without the ``.pvd``) shows its time. meshio 5 does not write
    field data: the block goes in after the ``<UnstructuredGrid>`` tag it writes."""
    text = path.read_text(encoding="ascii")
    tag = "<UnstructuredGrid>"
    i = text.find(tag)
    if i < 0:  # not the layout meshio writes: leave the file as it is
        return
    block = (f'\n<FieldData>\n<DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">'
             f"{t!r}</DataArray>\n</FieldData>")
    j = i + len(tag)
    path.write_text(text[:j] + block + text[j:], encoding="ascii")


def _warn_non_finite(a: Mapping[str, np.ndarray], path: PathLike) -> None:
    """A :class:`~wcmps.WcmpsWarning` when the particles about to be written hold NaN or inf
    (written as they are: a VTU file may show a broken state, but never silently)."""
    groups = {"position": ("x", "y"), "velocity": ("u", "v"), "pressure": ("p",), "number_density": ("n",)}
    bad_any = np.zeros(len(a["x"]), dtype=bool)
    counts = []
    for label, keys in groups.items():
        bad = np.zeros(len(a["x"]), dtype=bool)
        for k in keys:
            bad |= ~np.isfinite(np.asarray(a[k], dtype=np.float64))
        if bad.any():
            counts.append(f"{label} {int(bad.sum())}")
            bad_any |= bad
    if not bad_any.any():
        return
    ids = ", ".join(str(int(i)) for i in np.asarray(a["id"])[bad_any][:8])
    more = f" (+{int(bad_any.sum()) - 8} more)" if bad_any.sum() > 8 else ""
    warnings.warn(f"{path}: {int(bad_any.sum())} particle(s) with NaN or inf values written as they are"
                  f" ({', '.join(counts)}; particle ids {ids}{more})", WcmpsWarning, stacklevel=3)


def _give_mode(tmp: PathLike, dest: Path) -> None:
    """Give a temporary file (mkstemp: 0600) the mode of the file it replaces, or 0644."""
    try:
        mode = dest.stat().st_mode & 0o777
    except FileNotFoundError:
        mode = 0o644
    try:
        os.chmod(tmp, mode)
    except OSError:  # pragma: no cover - file systems without modes
        pass


def _replace_text(path: Path, text: str) -> None:
    """Write a small text file atomically (readers never see a half-written file)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        _give_mode(tmp, path)
        os.replace(tmp, path)
    except BaseException:
        _unlink_quietly(tmp)
        raise


class PvdWriter:
    """A ParaView ``.pvd`` collection of VTU files with their times.

    The collection file is rewritten (atomically) at every :meth:`add`, so it is valid
    and loadable in ParaView while the run goes on and after a crash. File names are
    stored relative to the ``.pvd`` file's directory.

    Args:
        path: the ``.pvd`` file.
        append: keep the entries of an existing file at ``path`` (e.g. after a restart);
            by default an existing file is started afresh (``replaced``: how many entries
            it listed). An existing file that is not a readable collection raises
            :class:`~wcmps.errors.ParameterError` when appending (it is not overwritten).

    Use as a context manager or call :meth:`close`::

        with PvdWriter("out/run.pvd") as pvd:
            pvd.add(sim.time, write_vtu(sim, "out/run_00000.vtu"))
    """

    def __init__(self, path: PathLike, *, append: bool = False) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.entries: list[tuple[float, str]] = []
        self.closed = False
        self.replaced = 0  # entries of an existing collection started afresh (append=False)
        if not append and self.path.exists():
            with contextlib.suppress(ET.ParseError, ValueError, OSError):
                self.replaced = len(read_pvd(self.path))
        if append and self.path.exists():
            try:
                self.entries = read_pvd(self.path)
            except (ET.ParseError, ValueError) as exc:
                raise ParameterError(f"cannot append to {self.path}: it is not a readable PVD collection ({exc});"
                                     f" move it and the VTU files it lists ({self.path.stem}_*.vtu) away, or"
                                     " write to another folder") from None
        self._write()

    def add(self, time: float, vtu_path: PathLike) -> None:
        """Add a file at a time [s] and rewrite the collection."""
        if self.closed:
            raise ParameterError(f"PvdWriter for {self.path} is closed")
        t = float(time)
        if not math.isfinite(t):
            raise ParameterError(f"time must be finite, got {time!r}")
        rel = Path(os.path.relpath(Path(vtu_path).resolve(), self.path.parent.resolve())).as_posix()
        self.entries.append((t, rel))
        try:
            self._write()
        except BaseException:  # not written (a full disk): the collection stays the one on disk
            self.entries.pop()
            raise

    def drop_from(self, time: float) -> list[str]:
        """Remove the entries at or after ``time`` (files written after a checkpoint by a
        run that crashed); returns their file names."""
        t = float(time)
        gone = [f for tt, f in self.entries if tt >= t]
        self.entries = [(tt, f) for tt, f in self.entries if tt < t]
        self._write()
        return gone

    def _write(self) -> None:
        root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
        coll = ET.SubElement(root, "Collection")
        for t, f in self.entries:
            ET.SubElement(coll, "DataSet", timestep=repr(t), group="", part="0", file=f)
        ET.indent(root)
        text = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
        _replace_text(self.path, text)

    def close(self) -> None:
        """Write the collection a last time (idempotent)."""
        if not self.closed:
            self._write()
            self.closed = True

    def __enter__(self) -> "PvdWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_pvd(path: PathLike) -> list[tuple[float, str]]:
    """The ``(time, file)`` entries of a ``.pvd`` collection (file names as stored). Raises
    ``ValueError`` for a file that is not one (``xml.etree.ElementTree.ParseError`` for one
    that is not XML)."""
    root = ET.parse(Path(path)).getroot()
    if root.tag != "VTKFile" or root.get("type") != "Collection" or root.find("Collection") is None:
        raise ValueError(f"the root element is <{root.tag} type={root.get('type')!r}>, not a VTKFile Collection")
    return [(float(d.get("timestep", "0")), d.get("file", "")) for d in root.iter("DataSet")]


class VtuOutput:
    """A callback writing ``<directory>/<name>_%05d.vtu`` and ``<directory>/<name>.pvd``.

    Args:
        directory: output folder (created).
        every: the schedule, used by :meth:`attach` (optional when the object is given
            to ``sim.add_callback(every, output)`` directly).
        name: file name stem.
        fluid_only: write only fluid particles.
        append: continue an existing ``<name>.pvd`` (after a restart from a checkpoint):
            the entries at or after the simulation time of the first write are dropped
            (their VTU files deleted) and their numbers reused, the others kept.

    Example::

        out = VtuOutput("out", Every(dt=0.02))
        out.attach(sim)            # same as sim.add_callback(Every(dt=0.02), out)
        sim.run(1.0)
        out.close()

    The output counter is not part of a checkpoint: use ``append=True`` when restarting.
    Without it, a first frame written after t = 0 into a folder whose ``<name>.pvd``
    listed frames gives a :class:`~wcmps.WcmpsWarning` (a restart that replaces the earlier
    series from ``<name>_00000.vtu``).
    """

    def __init__(self, directory: PathLike, every: Every | None = None, *, name: str = "particles",
                 fluid_only: bool = False, append: bool = False) -> None:
        if not isinstance(name, str) or not name or any(c in name for c in "/\\"):
            raise ParameterError(f"name must be a plain file name stem, got {name!r}")
        fluid_only, append = flag("fluid_only", fluid_only), flag("append", append)
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.every = every
        self.name = name
        self.fluid_only = fluid_only
        self._append = append
        self.pvd = PvdWriter(self.directory / f"{name}.pvd", append=append)
        self.index = len(self.pvd.entries)
        self.files: list[Path] = []

    def attach(self, sim: Simulation, every: Every | None = None) -> "VtuOutput":
        """Register on ``sim`` with ``every`` (or the schedule given at construction)."""
        ev = every if every is not None else self.every
        if ev is None:
            raise ParameterError("VtuOutput.attach needs a schedule: VtuOutput(dir, Every(...)) or attach(sim, every)")
        sim.add_callback(ev, self)
        return self

    def __call__(self, sim: Simulation) -> None:
        if self.pvd.closed:  # before writing: no VTU file that the collection does not list
            raise ParameterError(f"VtuOutput for {self.pvd.path} is closed: attach a new VtuOutput(..., append=True)")
        if self._append:
            gone = self.pvd.drop_from(sim.time * (1 - 1e-12))
            self.index = len(self.pvd.entries)
            self._append = False
            for f in gone:  # frames after the restored time (a run that went on past its checkpoint)
                q = self.pvd.path.parent / f
                if q.parent.resolve() == self.directory.resolve() and q.name.startswith(f"{self.name}_") \
                        and q.suffix == ".vtu":
                    _unlink_quietly(q)
        if self.pvd.replaced and self.index == 0 and sim.time > 0.0:
            warnings.warn(
                f"VtuOutput writes its first frame at t = {sim.time:.6g} s into {self.directory}, whose"
                f" {self.name}.pvd listed {self.pvd.replaced} frame(s) of an earlier run: they are replaced from"
                f" {self.name}_00000.vtu (a restart from a checkpoint?); pass append=True to continue that series",
                WcmpsWarning, stacklevel=2)
        path = self.directory / f"{self.name}_{self.index:05d}.vtu"
        try:
            write_vtu(sim, path, fluid_only=self.fluid_only)
            self.pvd.add(sim.time, path)
        except BaseException:  # a full disk, an interrupt: no (partial) file that the collection does not list
            try:
                os.unlink(path)
            except OSError:
                pass
            raise
        self.files.append(path)
        self.index += 1

    def close(self) -> None:
        self.pvd.close()


# ============================================================================ HDF5 snapshots
def _wcmps_version() -> str:
    import wcmps

    return str(getattr(wcmps, "__version__", "unknown"))


def _params_json(params_dict: Mapping[str, Any]) -> str:
    return json.dumps(params_dict, sort_keys=True, allow_nan=False)


def _particles_fingerprint(ps: "ParticleSet") -> str:
    """SHA-256 of the initial particle set a simulation was built from."""
    h = hashlib.sha256()
    for a in (ps.x, ps.y, ps.u, ps.v):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(ps.kind, dtype=np.int8).tobytes())
    h.update(np.ascontiguousarray(ps.wall_of, dtype=np.int32).tobytes())
    h.update(np.asarray(ps.bounds, dtype=np.float64).tobytes())
    extra = {"wall_refinement": int(ps.wall_refinement)} if ps.wall_refinement != 1 else {}  # files before it: m = 1
    h.update(json.dumps({"spacing": float(ps.spacing), "layers": int(ps.layers), **extra}).encode())
    return h.hexdigest()


def _checksum(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> str:
    """SHA-256 over the state arrays (fixed order: name, dtype, shape, little-endian
    bytes) and the state-defining attributes."""
    h = hashlib.sha256()
    for name, dt in STATE_FIELDS.items():
        a = np.ascontiguousarray(arrays[name], dtype=dt.newbyteorder("<"))
        h.update(name.encode() + b"\0" + dt.str.encode() + b"\0" + repr(tuple(a.shape)).encode() + b"\0")
        h.update(a.tobytes())
    h.update(np.array([meta["time"], meta["dt"]], dtype="<f8").tobytes())
    h.update(np.array([meta["step"], meta["n_active"], meta["n_static"]], dtype="<i8").tobytes())
    for key in ("params", "scene_fingerprint", "particles_fingerprint"):
        v = meta.get(key)
        h.update(key.encode() + b"\0" + ("" if v is None else str(v)).encode() + b"\0")
    if meta.get("open_boundaries") is not None:
        h.update(b"open_boundaries\0" + str(meta["open_boundaries"]).encode() + b"\0")
    return h.hexdigest()


def _open_boundary_layout(sim: Simulation) -> dict[str, Any]:
    """The inlets (section, rows and their velocities at the run's spacing, buffer length)
    and outlets of ``sim`` as plain numbers, for comparing a checkpoint with a simulation."""
    l0 = sim.params.spacing
    inlets = []
    for inl in getattr(sim, "inlets", ()) or ():
        ry, ru = inl.rows(l0)
        inlets.append({"x": float(inl.x), "buffer_length": inl.buffer_length,
                       "rows_y": [float(v) for v in ry], "rows_u": [float(v) for v in ru]})
    outlets = [{k: (None if v is None else float(v)) for k, v in vars(o).items()}
               for o in getattr(sim, "outlets", ()) or ()]
    return {"inlets": inlets, "outlets": outlets, "inlet_rows": len(sim.core.inlet_travel)}


def _layout_differences(saved: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """What differs between two :func:`_open_boundary_layout` dicts, in words."""
    out = []
    for what in ("inlets", "outlets"):
        a, b = saved.get(what, []), current.get(what, [])
        if len(a) != len(b):
            out.append(f"{what}: checkpoint {len(a)}, simulation {len(b)}")
            continue
        for i, (da, db) in enumerate(zip(a, b)):
            keys = sorted(k for k in set(da) | set(db) if da.get(k) != db.get(k))
            if keys:
                out.append(f"{what[:-1]} {i} differs in {', '.join(keys)}")
    if not out and saved.get("inlet_rows") != current.get("inlet_rows"):
        out.append(f"inlet rows: checkpoint {saved.get('inlet_rows')}, simulation {current.get('inlet_rows')}")
    return out


def _is_open(layout: Mapping[str, Any]) -> bool:
    """Whether an :func:`_open_boundary_layout` has any inlet or outlet."""
    return bool(layout["inlets"] or layout["outlets"] or layout["inlet_rows"])


def _open_boundary_state(sim: Simulation) -> str | None:
    """JSON of the open-boundary layout and state, or None for a scene without any."""
    layout = _open_boundary_layout(sim)
    if not _is_open(layout):
        return None
    state = {"layout": layout, "inlet_travel": [float(v) for v in sim.core.inlet_travel],
             "next_id": int(sim.core.next_id), "entered": int(sim.core.entered), "removed": int(sim.core.removed),
             # an entry or removal in the last step: the next step rebuilds the neighbour list
             "list_dirty": bool(sim.core.list_dirty)}
    return json.dumps(state, sort_keys=True, allow_nan=False)


def _state_of(sim: Simulation) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    arrays = {k: np.array(sim.core.view(k), dtype=dt, copy=True) for k, dt in STATE_FIELDS.items()}
    meta: dict[str, Any] = {
        "time": float(sim.core.time),
        "dt": float(sim.core.dt),
        "step": int(sim.core.step),
        "n_active": int(sim.core.n_active),
        "n_static": int(sim.core.n_static),
        "scene_particles": int(len(sim.particles)),
        "capacity": int(sim.core.capacity),
        "params": _params_json(sim.params.to_dict()),
        "scene_fingerprint": sim.scene.fingerprint() if sim.scene is not None else None,
        "particles_fingerprint": _particles_fingerprint(sim.particles),
        "open_boundaries": _open_boundary_state(sim),
        "initial_particles": sim.particles,
    }
    return arrays, meta


#: Every snapshot starts with an HDF5 user block (HDF5 skips it and finds its superblock
#: after it) holding ``_FILE_HASH_MAGIC`` and the SHA-256 of the rest of the file, so that
#: :func:`read_snapshot` can refuse a damaged file before HDF5 parses it: h5py 3.16 / HDF5
#: 2.0 can crash the process (a segmentation fault) or hang on one flipped byte of a
#: file's metadata. Files without it (written before 2026-12-25) are read as before.
_USERBLOCK_BYTES = 512
_FILE_HASH_MAGIC = b"wcmps snapshot, sha256 of the bytes after this block:"
_HASH_CHUNK = 1 << 20


def _file_hash(path: Path, start: int) -> str:
    """The SHA-256 (hex) of the bytes of ``path`` from ``start`` to its end."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        fh.seek(start)
        while chunk := fh.read(_HASH_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def _stamp_file_hash(path: Path) -> None:
    """Write the file-hash header into the user block of the closed HDF5 file ``path``."""
    header = _FILE_HASH_MAGIC + b" " + _file_hash(path, _USERBLOCK_BYTES).encode() + b"\n"
    with open(path, "r+b") as fh:
        fh.write(header.ljust(_USERBLOCK_BYTES, b"\0"))


def _check_file_hash(path: Path) -> None:
    """CheckpointError when ``path`` carries a file-hash header its bytes do not match (a
    file without one, of an older wcmps, passes: its content checksum is checked later)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(_USERBLOCK_BYTES)
    except OSError as exc:
        raise CheckpointError(f"cannot read snapshot {path}: {exc}") from None
    if not head.startswith(_FILE_HASH_MAGIC):
        return
    stored = head[len(_FILE_HASH_MAGIC):].split(b"\n", 1)[0].strip().decode("ascii", "replace")
    if _file_hash(path, _USERBLOCK_BYTES) != stored:
        raise CheckpointError(f"cannot read snapshot {path}: the file is truncated or corrupt (its bytes do not"
                              " match the SHA-256 written with it); use an older checkpoint")


def _write_h5(path: Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], checksum: str) -> None:
    _write_h5_body(path, arrays, meta, checksum)
    _stamp_file_hash(path)


def _write_h5_body(path: Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], checksum: str) -> None:
    import h5py

    with h5py.File(path, "w", userblock_size=_USERBLOCK_BYTES) as f:
        f.attrs["format"] = _FORMAT_NAME
        f.attrs["format_version"] = np.int64(FORMAT_VERSION)
        f.attrs["wcmps_version"] = _wcmps_version()
        f.attrs["time"] = np.float64(meta["time"])
        f.attrs["dt"] = np.float64(meta["dt"])
        for k in ("step", "n_active", "n_static", "scene_particles", "capacity"):
            f.attrs[k] = np.int64(meta[k])
        f.attrs["params"] = meta["params"]
        if meta.get("scene_fingerprint") is not None:
            f.attrs["scene_fingerprint"] = meta["scene_fingerprint"]
        f.attrs["particles_fingerprint"] = meta["particles_fingerprint"]
        if meta.get("open_boundaries") is not None:
            f.attrs["open_boundaries"] = meta["open_boundaries"]
        f.attrs["checksum_algorithm"] = "sha256"
        f.attrs["checksum"] = checksum
        g = f.create_group("particles")
        for name, dt in STATE_FIELDS.items():
            g.create_dataset(name, data=np.ascontiguousarray(arrays[name], dtype=dt))
        ps = meta.get("initial_particles")
        if ps is not None:  # the particle set the simulation was built from (self-contained file)
            sg = f.create_group("scene")
            for name, dt in _SCENE_FIELDS.items():
                sg.create_dataset(name, data=np.ascontiguousarray(getattr(ps, name), dtype=dt))
            sg.attrs["bounds"] = np.asarray(ps.bounds, dtype=np.float64)
            sg.attrs["spacing"] = np.float64(ps.spacing)
            sg.attrs["layers"] = np.int64(ps.layers)
            if ps.wall_refinement != 1:  # absent: walls at the fluid's spacing (files before the option)
                sg.attrs["wall_refinement"] = np.int64(ps.wall_refinement)
        f.flush()


#: The initial particle set stored under /scene (checked against particles_fingerprint).
_SCENE_FIELDS: dict[str, np.dtype] = {
    "x": np.dtype(np.float64), "y": np.dtype(np.float64), "u": np.dtype(np.float64), "v": np.dtype(np.float64),
    "kind": np.dtype(np.int8), "wall_of": np.dtype(np.int32),
}

#: Bytes added to a snapshot's array and attribute bytes for the HDF5 headers and the file
#: system's blocks (a 1568-particle checkpoint of 168 kB of arrays is a 182 kB file).
_H5_OVERHEAD_BYTES = 64 * 1024


def _h5_size_estimate(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> int:
    """An upper estimate of the bytes :func:`_write_h5` writes for ``arrays`` and ``meta``."""
    n = sum(len(np.asarray(arrays[k])) * dt.itemsize for k, dt in STATE_FIELDS.items())
    ps = meta.get("initial_particles")
    if ps is not None:
        n += len(ps.x) * sum(dt.itemsize for dt in _SCENE_FIELDS.values())
    n += sum(len(str(meta.get(k) or "")) for k in ("params", "scene_fingerprint", "particles_fingerprint",
                                                   "open_boundaries"))
    return int(1.05 * n) + _H5_OVERHEAD_BYTES


def _check_free_space(path: Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], *,
                      in_place: bool = False) -> None:
    """Raise ``OSError(ENOSPC)`` when the folder of ``path`` has less free space than the
    snapshot needs (the estimate, or the size of the file at ``path`` if larger: the last
    checkpoint of the same run), before h5py writes anything: HDF5 2.0 / h5py 3.16 may crash
    the process (a segmentation fault, leaving a partial file) when the disk fills up during
    a write. ``in_place``: the file at ``path`` is overwritten (its space counts as free);
    otherwise it stays while the new one is written (a checkpoint's temporary file). A
    quota below the free space is not seen here (the write then fails as it would have)."""
    need = _h5_size_estimate(arrays, meta)
    try:
        old = path.stat().st_size if path.is_file() else 0
    except OSError:
        old = 0
    need = max(need, old)
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:  # no figure to check against: the write will tell
        return
    if in_place:
        free += old
    if free < need:
        raise OSError(errno.ENOSPC, f"No space left on device: {path.name} needs up to {need / 1e6:.3g} MB,"
                                    f" {free / 1e6:.3g} MB are free in {path.parent} (free some space or write"
                                    " to another folder)", str(path))


def _write_h5_checked(path: Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], checksum: str, *,
                      dest: Path | None = None) -> None:
    """:func:`_write_h5`, with a failed HDF5 write or flush (h5py's RuntimeError, as on a
    full disk) raised as an OSError naming the file (``dest``, the file a temporary
    ``path`` is for)."""
    try:
        _write_h5(path, arrays, meta, checksum)
    except RuntimeError as exc:
        target = dest if dest is not None else path
        raise OSError(errno.EIO, f"HDF5 could not write {target.name}: {exc}", str(target)) from exc


def _read_scene_group(f: Any, path: Path) -> "ParticleSet | None":
    from .scene import ParticleSet

    if "scene" not in f:
        return None
    sg = f["scene"]
    a = {}
    for name, dt in _SCENE_FIELDS.items():
        if name not in sg:
            raise CheckpointError(f"{path} lacks the dataset scene/{name}: the file is incomplete")
        a[name] = sg[name][()]
        if a[name].dtype != dt or a[name].ndim != 1 or len(a[name]) != len(sg["x"]):
            raise CheckpointError(f"{path}: dataset scene/{name} has the wrong dtype or shape: the file is corrupt")
    b = tuple(float(v) for v in np.asarray(sg.attrs["bounds"], dtype=np.float64).ravel())
    if len(b) != 4:
        raise CheckpointError(f"{path}: scene bounds are corrupt")
    return ParticleSet(spacing=float(sg.attrs["spacing"]), bounds=b, layers=int(sg.attrs["layers"]),
                       wall_refinement=int(sg.attrs.get("wall_refinement", 1)), **a)


def _refuse_folder(path: Path, what: str) -> None:
    """An ``IsADirectoryError`` naming ``path`` before anything is written, when it is a
    folder (else the write fails late, naming a temporary file)."""
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, f"{what} path {path} is a folder: give a file name in it,"
                                f" e.g. {path / 'checkpoint.h5'}", str(path))


def write_snapshot(sim: Simulation, path: PathLike) -> Path:
    """Write the full state of ``sim`` to an HDF5 file (not atomically: use
    :func:`save_checkpoint` for restart files).

    Holds the arrays in internal order, time, step, dt, the parameters, the scene
    fingerprint, the wcmps and format versions and a SHA-256 checksum. A state with NaN or
    inf is written as it is, with a :class:`~wcmps.WcmpsWarning` (:func:`read_snapshot`
    refuses it unless ``verify=False``). Not included:
    ``sim.stats``, ``sim.energy_log`` and the callbacks. Returns the path. Raises
    ``IsADirectoryError`` when ``path`` is a folder, ``OSError`` (``errno.ENOSPC``) before
    writing when the folder has too little free space
    for the file, and ``OSError`` when HDF5 fails to write it.
    """
    path = Path(path)
    _refuse_folder(path, "snapshot")
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays, meta = _state_of(sim)
    _warn_non_finite(arrays, path)  # written as it is (to inspect a broken state), never silently
    _check_free_space(path, arrays, meta, in_place=True)  # before h5py writes: a full disk can crash it
    _write_h5_checked(path, arrays, meta, _checksum(arrays, meta))
    return path


def _attr_str(v: Any) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def read_snapshot(path: PathLike, *, verify: bool = True) -> dict[str, Any]:
    """Read a snapshot written by :func:`write_snapshot` / :func:`save_checkpoint`.

    Returns a dict with ``time, dt, step, n_active, n_static, scene_particles,
    capacity, params`` (dict), ``params_json``, ``scene_fingerprint`` (str or None),
    ``particles_fingerprint``, ``open_boundaries`` (a dict: the inlets and outlets, each
    inlet row's travel since its last entry, the next particle id and the entered / removed
    totals; None for a closed scene or a format-1 file), ``wcmps_version``,
    ``format_version``, ``checksum`` and ``arrays`` (the state arrays in internal order; see
    :func:`snapshot_state` for an id-sorted :class:`State`).

    Raises :class:`CheckpointError` (naming the file) when it is missing, not HDF5,
    truncated, of another format or a newer format version, damaged in a way that stops it
    being read or verified (an attribute that is not text), or, with ``verify``, when the
    checksum does not match the content or the particles' ``x, y, u, v, p, n`` are not all
    finite. A file written since 2026-12-25 also carries the SHA-256 of its bytes in its HDF5
    user block, checked (with ``verify``) before HDF5 opens it: HDF5 can crash the process
    on a damaged byte of a file's metadata, before any content check could run.
    ``verify=False`` returns what is stored, unchecked (to inspect a damaged file; HDF5
    itself may then fail on the damage).
    """
    import h5py

    path = Path(path)
    if path.is_dir():
        raise CheckpointError(f"snapshot file {path} is a folder, not a snapshot file")
    if not path.is_file():
        raise CheckpointError(f"snapshot file {path} does not exist")
    if verify:  # before HDF5 opens the file (is_hdf5 too): one damaged byte of its metadata can crash the process
        _check_file_hash(path)
    try:
        hdf5 = h5py.is_hdf5(path)
    except OSError as exc:
        raise CheckpointError(f"cannot read snapshot {path}: {exc}") from None
    if not hdf5:
        raise CheckpointError(f"{path} is not an HDF5 file: a wcmps snapshot or checkpoint is one (written by"
                              " write_snapshot / save_checkpoint, usually *.h5)")
    try:
        with h5py.File(path, "r") as f:
            fmt = _attr_str(f.attrs.get("format", ""))
            if fmt != _FORMAT_NAME:
                raise CheckpointError(f"{path} is not a wcmps snapshot (format attribute {fmt!r})")
            version = int(f.attrs["format_version"])
            if version > FORMAT_VERSION or version < 1:
                raise CheckpointError(
                    f"{path} has snapshot format version {version}; this wcmps ({_wcmps_version()}) reads"
                    f" versions 1..{FORMAT_VERSION}: use a matching wcmps version")
            meta: dict[str, Any] = {
                "time": float(f.attrs["time"]),
                "dt": float(f.attrs["dt"]),
                "step": int(f.attrs["step"]),
                "n_active": int(f.attrs["n_active"]),
                "n_static": int(f.attrs["n_static"]),
                "scene_particles": int(f.attrs["scene_particles"]),
                "capacity": int(f.attrs["capacity"]),
                "params": _attr_str(f.attrs["params"]),
                "scene_fingerprint": (_attr_str(f.attrs["scene_fingerprint"])
                                      if "scene_fingerprint" in f.attrs else None),
                "particles_fingerprint": _attr_str(f.attrs["particles_fingerprint"]),
                "open_boundaries": (_attr_str(f.attrs["open_boundaries"])
                                    if "open_boundaries" in f.attrs else None),
            }
            stored = _attr_str(f.attrs["checksum"])
            algo = _attr_str(f.attrs.get("checksum_algorithm", "sha256"))
            wversion = _attr_str(f.attrs.get("wcmps_version", "unknown"))
            g = f["particles"]
            arrays: dict[str, np.ndarray] = {}
            for name, dt in STATE_FIELDS.items():
                if name not in g:
                    raise CheckpointError(f"{path} lacks the dataset particles/{name}: the file is incomplete")
                a = g[name][()]
                if a.dtype != dt or a.shape != (meta["n_active"],):
                    raise CheckpointError(
                        f"{path}: dataset particles/{name} has dtype {a.dtype} and shape {a.shape},"
                        f" expected {dt} and ({meta['n_active']},): the file is corrupt")
                arrays[name] = a
            initial = _read_scene_group(f, path)
    except CheckpointError:
        raise
    except Exception as exc:  # h5py raises OSError/KeyError/ValueError/RuntimeError on damage
        raise CheckpointError(f"cannot read snapshot {path}: the file is truncated or corrupt ({exc})") from exc
    if algo != "sha256":
        raise CheckpointError(f"{path}: unknown checksum algorithm {algo!r}")
    try:
        if verify:
            _verify(path, arrays, meta, stored, initial)
        params = _json_attr(path, meta, "params")
        ob = None if meta["open_boundaries"] is None else _json_attr(path, meta, "open_boundaries")
    except CheckpointError:
        raise
    except Exception as exc:  # a damaged attribute (a flipped bit: text that is not UTF-8, ...)
        raise CheckpointError(f"cannot verify snapshot {path}: the file is corrupt ({type(exc).__name__}: {exc});"
                              " use an older checkpoint") from exc
    return {**meta, "open_boundaries": ob, "initial_particles": initial, "params_json": meta["params"],
            "params": params,
            "wcmps_version": wversion,
            "format_version": version, "checksum": stored, "arrays": arrays, "path": str(path)}


#: The state arrays a snapshot must hold finite values in (a step from NaN gives NaN).
_FINITE_FIELDS = ("x", "y", "u", "v", "p", "n")


def state_is_finite(sim: Simulation) -> bool:
    """Whether every particle's position, velocity, pressure and number density is finite:
    a state :func:`read_snapshot` would load (``wcmps run`` checks it before checkpointing
    an interrupted run)."""
    return all(bool(np.all(np.isfinite(sim.view(k)))) for k in _FINITE_FIELDS)


def _verify(path: Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], stored: str,
            initial: "ParticleSet | None") -> None:
    """The checks of :func:`read_snapshot` with ``verify``: the checksum, the scene
    particles' fingerprint and finite particle positions, velocities, pressures and number
    densities (a crafted or miswritten file with a valid checksum must not load a NaN state
    that the next step trips on)."""
    actual = _checksum(arrays, meta)
    if actual != stored:
        raise CheckpointError(
            f"{path} fails its SHA-256 checksum (stored {stored[:16]}..., content {actual[:16]}...):"
            " the file is corrupt; use an older checkpoint")
    if initial is not None and _particles_fingerprint(initial) != meta["particles_fingerprint"]:
        raise CheckpointError(f"{path}: the stored scene particles fail their fingerprint: the file is"
                              " corrupt; use an older checkpoint")
    for name in _FINITE_FIELDS:
        bad = int(np.count_nonzero(~np.isfinite(arrays[name])))
        if bad:
            raise CheckpointError(f"{path}: particles/{name} holds {bad} non-finite value(s) (NaN or inf): not a"
                                  " state to continue from; use an older checkpoint (read_snapshot(...,"
                                  " verify=False) returns it unchecked, to inspect it)")


def _json_attr(path: Path, meta: Mapping[str, Any], key: str) -> Any:
    try:
        return json.loads(meta[key])
    except ValueError as exc:
        raise CheckpointError(f"{path}: the {key} attribute is not valid JSON ({exc})") from exc


def snapshot_state(snapshot: Mapping[str, Any]) -> State:
    """The :class:`State` (copies sorted by particle id) of a :func:`read_snapshot` dict."""
    a = snapshot["arrays"]
    order = np.argsort(a["id"], kind="stable")
    g = lambda k: np.array(a[k][order])  # noqa: E731
    return State(time=float(snapshot["time"]), step=int(snapshot["step"]), id=g("id"), x=g("x"), y=g("y"),
                 u=g("u"), v=g("v"), p=g("p"), n=g("n"), kind=g("kind"), surface=g("surface"))


# ============================================================================ checkpoints
def _unlink_quietly(p: PathLike) -> None:
    try:
        os.unlink(p)
    except FileNotFoundError:
        pass


def _fsync_file(path: PathLike) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(directory: PathLike) -> None:
    """Make a rename durable (best effort: not every platform can open a directory)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def previous_path(path: PathLike) -> Path:
    """Where :func:`save_checkpoint` keeps the previous checkpoint (``name.prev.h5``)."""
    p = Path(path)
    return p.with_name(f"{p.stem}.prev{p.suffix or '.h5'}")


def save_checkpoint(sim: Simulation, path: PathLike, *, keep_previous: bool = False,
                    verify: bool = True) -> Path:
    """Write a restart file atomically.

    The snapshot goes to a temporary file in the destination directory, is flushed and
    fsync'ed, read back and checked against its checksum (``verify``), and only then
    renamed over ``path`` with ``os.replace``: at every moment ``path`` is either the old
    complete checkpoint or the new complete one. With ``keep_previous`` the old file is
    kept as ``<stem>.prev.h5`` (hard link, so ``path`` never goes missing).

    Not saved: ``sim.stats``, ``sim.energy_log``, callbacks and their schedules.
    Returns the path. Raises ``IsADirectoryError`` when ``path`` is a folder, and ``OSError``
    (``errno.ENOSPC``) before writing anything when the folder has less free space than the new file needs (about the size of the previous
    checkpoint: HDF5 can crash the process when the disk fills up during a write), and
    ``OSError`` for a write that fails; no temporary file is left behind either way. With
    ``verify``, raises :class:`CheckpointError` before writing for a state with NaN or inf
    (it could not be read back to continue from).
    """
    keep_previous, verify = flag("keep_previous", keep_previous), flag("verify", verify)
    path = Path(path)
    _refuse_folder(path, "checkpoint")
    if verify and not state_is_finite(sim):  # it would not read back: say so before writing anything
        raise CheckpointError(f"cannot checkpoint to {path}: the state holds NaN or inf (positions, velocities,"
                              " pressures or number densities), which no restart can continue from; write it"
                              " with write_snapshot to inspect it, or checkpoint a good state")
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays, meta = _state_of(sim)
    checksum = _checksum(arrays, meta)
    _check_free_space(path, arrays, meta)  # before h5py writes: a full disk can crash it
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        _write_h5_checked(tmp, arrays, meta, checksum, dest=path)
        _fsync_file(tmp)
        if verify:
            back = read_snapshot(tmp)
            if back["checksum"] != checksum:  # pragma: no cover - read_snapshot verified already
                raise CheckpointError(f"checkpoint {path} did not read back correctly")
        _give_mode(tmp, path)
        if keep_previous and path.exists():
            _keep_previous(path)
        os.replace(tmp, path)
    except BaseException:
        _unlink_quietly(tmp)
        raise
    _fsync_dir(path.parent)
    return path


def _keep_previous(path: Path) -> None:
    prev = previous_path(path)
    fd, link_tmp = tempfile.mkstemp(prefix=f".{prev.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.unlink(link_tmp)
    try:
        try:
            os.link(path, link_tmp)
        except OSError:  # no hard links on this file system: copy
            import shutil

            shutil.copyfile(path, link_tmp)
            _fsync_file(link_tmp)
        os.replace(link_tmp, prev)
    except BaseException:
        _unlink_quietly(link_tmp)
        raise


#: SolverParams fields added after checkpoints were first written, with the value that
#: reproduces the earlier behaviour: a checkpoint that lacks one ran with that value.
_ADDED_PARAMS: dict[str, Any] = {"wall_roughness": 0.0, "wall_refinement": 1}


def _with_added_defaults(saved: Mapping[str, Any]) -> dict[str, Any]:
    return {**_ADDED_PARAMS, **saved}


def _differences(saved: Mapping[str, Any], current: Mapping[str, Any], ignore: frozenset[str]) -> list[str]:
    out = []
    missing = object()
    for k in sorted(set(saved) | set(current)):
        if k in ignore:
            continue
        a, b = saved.get(k, missing), current.get(k, missing)
        if a != b:
            fa = "(absent)" if a is missing else repr(a)
            fb = "(absent)" if b is missing else repr(b)
            out.append(f"{k}: checkpoint {fa}, simulation {fb}")
    return out


def load_checkpoint(sim: Simulation, path: PathLike, *, strict_threads: bool = False) -> dict[str, Any]:
    """Restore a checkpoint into ``sim``, a Simulation built from the same scene and
    parameters as the one that wrote it.

    Checks, raising :class:`CheckpointError` that says what differs: the checksum (a
    truncated or corrupted file never loads), the particle counts (scene particles,
    static particles; the capacity must hold the active particles), the open boundaries
    (the same inlets and outlets; their state is restored), the parameters (``params.to_dict()``; ``threads`` is
    ignored unless ``strict_threads``, since results do not depend on it), the scene
    fingerprint (when both the checkpoint and ``sim`` were built from a :class:`Scene`),
    the fingerprint of the initial particle set (always), and that the static (wall,
    ghost) particles are where this simulation has them. ``sim`` is left untouched when a
    check fails.

    After loading, ``sim.time``, ``sim.step``, ``sim.dt`` and all particle arrays equal
    those at the checkpoint, and stepping on gives bitwise the same results as the
    uninterrupted run, except with ``SolverParams.wall_pressure = "dynamic"``: the fluid's
    last acceleration is not in a checkpoint, so the first step after loading carries the
    wall pressure with a = 0. Not restored: ``sim.stats``, ``sim.energy_log``, callbacks.
    Returns the :func:`read_snapshot` dict.

    Callbacks: register the run's callbacks on ``sim`` *before* loading. Their schedules
    are then moved on to the restored time as if the run had not stopped (a callback due
    exactly at the restored time fires at the next ``run()``, one due earlier does not),
    so the steps that ``run()`` shortens to land on ``Every(dt=...)`` times are the same as
    in the original run. A callback with an ``Every(dt=...)`` schedule registered *after*
    loading fires at once and starts its grid at the restored time, which changes those
    steps: the continuation is then no longer bitwise identical.
    """
    snap = read_snapshot(path)
    where = f"checkpoint {path}"
    problems: list[str] = []
    counts = {
        "scene particles": (snap["scene_particles"], len(sim.particles)),
        "static particles": (snap["n_static"], int(sim.core.n_static)),
    }
    for what, (a, b) in counts.items():
        if a != b:
            problems.append(f"{what}: checkpoint {a}, simulation {b}")
    if int(sim.core.capacity) < snap["n_active"]:
        problems.append(f"capacity: the simulation holds {int(sim.core.capacity)} particles, the checkpoint has"
                        f" {snap['n_active']} active (build it with a larger store)")
    ob = snap.get("open_boundaries")
    layout = _open_boundary_layout(sim)
    sim_open = _is_open(layout)
    if ob is None and sim_open:
        if snap.get("format_version", FORMAT_VERSION) < 2:
            problems.append("the checkpoint was written by a wcmps that did not save the open-boundary state"
                            " (format version 1): it cannot be continued exactly with inlets or outlets")
        else:
            problems.append("the simulation has inlets or outlets, the checkpoint's run had none")
    elif ob is not None and not sim_open:
        problems.append("the checkpoint's run had inlets or outlets, the simulation has none: build it with"
                        " open_simulation and the same inlets and outlets")
    elif ob is not None:
        problems += _layout_differences(ob["layout"], json.loads(json.dumps(layout)))
    current_params = json.loads(_params_json(sim.params.to_dict()))
    ignore = frozenset() if strict_threads else _RESULT_NEUTRAL_PARAMS
    diffs = _differences(_with_added_defaults(snap["params"]), current_params, ignore)
    if diffs:
        problems.append("parameters differ: " + "; ".join(diffs))
    fp = sim.scene.fingerprint() if sim.scene is not None else None
    if fp is not None and snap["scene_fingerprint"] is not None and snap["scene_fingerprint"] != fp:
        problems.append(f"scene fingerprint: checkpoint {snap['scene_fingerprint']}, simulation {fp}"
                        " (a different scene)")
    if snap["particles_fingerprint"] != _particles_fingerprint(sim.particles):
        problems.append("the initial particle sets differ (scene geometry or build options)")
    if problems:
        raise CheckpointError(f"{where} does not match this simulation: " + " | ".join(problems)
                              + ". Build the Simulation from the scene and parameters that wrote it.")
    a = snap["arrays"]
    ns, na = snap["n_static"], snap["n_active"]
    if not (ns <= na <= snap["capacity"]):
        raise CheckpointError(f"{where}: {na} active particles with {ns} static and capacity"
                              f" {snap['capacity']}: the file is inconsistent")
    static_ok = all(np.array_equal(a[k][:ns], sim.core.view(k)[:ns]) for k in ("x", "y", "kind", "id"))
    if not static_ok:
        raise CheckpointError(f"{where}: the wall/ghost particles differ from this simulation's")
    if not (math.isfinite(snap["time"]) and math.isfinite(snap["dt"]) and snap["dt"] > 0 and snap["step"] >= 0):
        raise CheckpointError(f"{where}: invalid time {snap['time']!r}, dt {snap['dt']!r} or step {snap['step']!r}")
    sim.core.set_state(snap["time"], snap["dt"], snap["step"], a["x"], a["y"], a["u"], a["v"], a["p"], a["n"],
                       a["xb"], a["yb"], a["kind"], a["surface"], a["id"],
                       bool(ob.get("list_dirty", False)) if ob is not None else False)  # older files: False
    if ob is not None:
        sim.core.inlet_travel = ob["inlet_travel"]   # when each inlet row takes its next particle
        sim.core.next_id = int(ob["next_id"])        # entering particles keep getting fresh ids
    _realign_schedules(sim)
    return snap


def simulation_from_snapshot(path: PathLike, *, threads: int | None = None, **sim_kwargs: Any) -> Simulation:
    """A new :class:`Simulation` rebuilt from a snapshot or checkpoint alone (its stored
    parameters and initial particle set), with the saved state loaded: continuing it is
    bitwise the same as continuing the run that wrote the file. ``threads`` overrides the
    stored thread count (results do not depend on it); ``sim_kwargs`` go to
    :class:`Simulation` (e.g. ``on_divergence``; not ``capacity``: the stored one is used).
    ``sim.scene`` is None (the scene definition is not stored, its fingerprint is).

    Only for closed scenes: a run with inlets or outlets is rebuilt with ``open_simulation``
    and continued with :func:`load_checkpoint` (this function raises CheckpointError for
    it). Raises CheckpointError for a file that cannot be read, holds no scene particles
    (an older wcmps) or parameters this wcmps does not accept; ParameterError for a bad
    ``threads`` or a ``capacity`` among ``sim_kwargs``."""
    if "capacity" in sim_kwargs:
        raise ParameterError("simulation_from_snapshot uses the stored capacity: do not pass capacity")
    if threads is not None and ((n := integer(threads)) is None or not 0 <= n <= MAX_THREADS):
        raise ParameterError(f"threads must be an integer from 0 (all processors) to {MAX_THREADS}, got {threads!r}")

    snap = read_snapshot(path)
    if snap["initial_particles"] is None:
        raise CheckpointError(f"{path} holds no scene particles (no /scene group: written by an older wcmps, or"
                              " removed): build the Simulation from its scene and use load_checkpoint")
    d = dict(snap["params"])
    if threads is not None:
        d["threads"] = int(threads)
    try:
        params = SolverParams(**d)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"{path}: the stored parameters are not valid for this wcmps ({exc})") from exc
    sim = Simulation(snap["initial_particles"], params, capacity=snap["capacity"], **sim_kwargs)
    load_checkpoint(sim, path)
    return sim


def _realign_schedules(sim: Simulation) -> None:
    """Move the callbacks registered before the load on to the restored time, as if the
    run had gone on uninterrupted (``Simulation._catch_up_schedules``)."""
    sim._catch_up_schedules()


class CheckpointFallbackWarning(RuntimeWarning):
    """:meth:`CheckpointEvery.resume` found the latest checkpoint damaged and loaded the
    previous one (``CheckpointEvery.loaded_from`` names it)."""


class CheckpointEvery:
    """A callback that writes a checkpoint on a schedule (atomically, see
    :func:`save_checkpoint`), keeping the latest and optionally the previous one.

    Args:
        path: the checkpoint file, or a directory (then ``<directory>/checkpoint.h5``):
            an existing directory, a path ending in ``/`` or a new path without a suffix
            (``"run"``); any other path is the file itself.
        every: the schedule, used by :meth:`attach`.
        keep_previous: also keep the one before as ``checkpoint.prev.h5``.

    Kill-and-restart (register callbacks first, then resume, see :func:`load_checkpoint`)::

        sim = Simulation(scene, params)
        out = VtuOutput("run/vtu", Every(dt=0.02), append=True).attach(sim)
        ck = CheckpointEvery("run/", Every(dt=0.1), keep_previous=True).attach(sim)
        if ck.path.exists():
            ck.resume(sim)          # the latest (or the previous if the latest is damaged)
        sim.run(t_end)

    ``sim.stats``, ``sim.energy_log`` and callbacks are not checkpointed.
    """

    def __init__(self, path: PathLike = "checkpoint.h5", every: Every | None = None, *,
                 keep_previous: bool = False) -> None:
        keep_previous = flag("keep_previous", keep_previous)
        p = Path(path)
        if p.is_dir() or str(path).endswith(("/", os.sep)) or (p.suffix == "" and not p.exists()):
            p = p / "checkpoint.h5"
        self.path = p
        self.every = every
        self.keep_previous = keep_previous
        self.written = 0
        self.loaded_from: Path | None = None  #: the file the last resume() loaded
        self._last: tuple[int, float] | None = None
        self._latest_bad = False  # resume() fell back: the file at path is missing or damaged

    @property
    def previous(self) -> Path:
        return previous_path(self.path)

    def attach(self, sim: Simulation, every: Every | None = None) -> "CheckpointEvery":
        ev = every if every is not None else self.every
        if ev is None:
            raise ParameterError("CheckpointEvery.attach needs a schedule: CheckpointEvery(path, Every(...))")
        sim.add_callback(ev, self)
        return self

    def __call__(self, sim: Simulation) -> None:
        key = (sim.step, sim.time)
        if key == self._last:  # the state just written or loaded from the latest: nothing new
            return
        # after a fallback the latest file is missing or damaged: replace it, and keep the
        # previous one (the good state just loaded) instead of rotating the damaged one over it
        keep = self.keep_previous and not self._latest_bad
        save_checkpoint(sim, self.path, keep_previous=keep)
        self._latest_bad = False
        self._last = key
        self.written += 1

    def resume(self, sim: Simulation) -> dict[str, Any]:
        """Load the latest checkpoint into ``sim``; if it is damaged or missing and a
        previous one is kept, load that one (with a :class:`CheckpointFallbackWarning`;
        ``loaded_from`` names the file loaded). Mismatch errors are not retried. When both
        fail, the :class:`CheckpointError` names both files and what is wrong with each.
        After a fallback the next call (a schedule due at the restored time, or the end of
        a run) writes the loaded state to the latest file, without moving the missing or
        damaged one over the previous."""
        try:
            snap = load_checkpoint(sim, self.path)
            loaded = self.path
        except CheckpointError as first:
            prev = self.previous
            if not (self.keep_previous and prev.exists()) or "does not match this simulation" in str(first):
                raise
            try:
                snap = load_checkpoint(sim, prev)
            except CheckpointError as second:
                raise CheckpointError(f"{first}; the previous checkpoint {prev} cannot be loaded either:"
                                      f" {second}") from None
            loaded = prev
            warnings.warn(f"{first}; loaded the previous checkpoint {prev} instead", CheckpointFallbackWarning,
                          stacklevel=2)
        self.loaded_from = loaded
        self._latest_bad = loaded != self.path
        # the state loaded is in the latest file: not written again; after a fallback the
        # next call writes it there (the latest file is missing or damaged)
        self._last = (sim.step, sim.time) if not self._latest_bad else None
        return snap
