"""Tests for wcmps/io.py: VTU/PVD output, HDF5 snapshots, checkpoint/restart."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import meshio
import numpy as np
import pytest

import wcmps
from wcmps import CheckpointError, Every, Kind, Rectangle, Scene, Simulation, SolverParams
from wcmps import io

T_END = 10.0  # far beyond the steps run: max_steps decides where a run stops
FIELDS = ("x", "y", "u", "v", "p", "n", "xb", "yb", "kind", "surface", "id")


def dam_break_scene(width: float = 0.1) -> Scene:
    scene = Scene(spacing=0.01)
    scene.add_box(0.0, 0.0, 0.4, 0.3)
    scene.add_fluid(Rectangle(0.0, 0.0, width, 0.2))
    return scene


def dam_break_params(**changes) -> SolverParams:
    # one thread: fast on a loaded 2-core machine; the restart test also runs with 2
    kw = dict(spacing=0.01, re_ratio=3.1, c0=15.0, artificial_viscosity=0.05, threads=1)
    kw.update(changes)
    return SolverParams(**kw)


def make_sim(width: float = 0.1, **changes) -> Simulation:
    return Simulation(dam_break_scene(width), dam_break_params(**changes))


def internal(sim: Simulation) -> dict[str, np.ndarray]:
    return {k: np.array(sim.view(k)) for k in FIELDS}


@pytest.fixture(scope="module")
def running() -> Simulation:
    """A dam break after 40 steps (fluid moving, pressures and a free surface)."""
    sim = make_sim()
    sim.run(T_END, max_steps=40)
    assert sim.step == 40
    return sim


# ============================================================================ VTU / PVD
def test_vtu_points_fields_and_values(running: Simulation, tmp_path: Path) -> None:
    path = io.write_vtu(running, tmp_path / "a.vtu")
    m = meshio.read(path)
    st = running.state()
    n = running.n_active
    assert m.points.shape == (n, 3)
    assert [c.type for c in m.cells] == ["vertex"] and len(m.cells[0].data) == n
    assert set(m.point_data) == {"pressure", "velocity", "number_density", "kind", "free_surface", "id"}
    np.testing.assert_array_equal(m.points[:, 0], st.x)
    np.testing.assert_array_equal(m.points[:, 1], st.y)
    np.testing.assert_array_equal(m.points[:, 2], 0.0)
    np.testing.assert_array_equal(m.point_data["pressure"], st.p)
    assert m.point_data["velocity"].shape == (n, 3)
    np.testing.assert_array_equal(m.point_data["velocity"][:, 0], st.u)
    np.testing.assert_array_equal(m.point_data["velocity"][:, 1], st.v)
    np.testing.assert_array_equal(m.point_data["velocity"][:, 2], 0.0)
    np.testing.assert_array_equal(m.point_data["number_density"], st.n)
    np.testing.assert_array_equal(m.point_data["kind"], st.kind)
    np.testing.assert_array_equal(m.point_data["free_surface"], (st.surface != 0).astype(int))
    np.testing.assert_array_equal(m.point_data["id"], st.id)
    for k in ("kind", "free_surface", "id"):
        assert np.issubdtype(m.point_data[k].dtype, np.integer)
    # the state is a real one: pressures, a free surface, moving fluid, all kinds present
    assert st.p.max() > 100.0 and m.point_data["free_surface"].sum() > 0
    assert np.abs(st.u).max() > 0.0
    assert set(np.unique(m.point_data["kind"])) == {Kind.FLUID, Kind.WALL, Kind.GHOST}


def test_vtu_fluid_only_and_other_inputs(running: Simulation, tmp_path: Path) -> None:
    m = meshio.read(io.write_vtu(running, tmp_path / "f.vtu", fluid_only=True))
    assert len(m.points) == running.n_fluid == 200
    assert np.all(m.point_data["kind"] == Kind.FLUID)
    ref = meshio.read(io.write_vtu(running, tmp_path / "sim.vtu"))
    from_state = meshio.read(io.write_vtu(running.state(), tmp_path / "state.vtu"))
    io.write_snapshot(running, tmp_path / "s.h5")
    from_snap = meshio.read(io.write_vtu(io.read_snapshot(tmp_path / "s.h5"), tmp_path / "snap.vtu"))
    for other in (from_state, from_snap):
        np.testing.assert_array_equal(other.points, ref.points)
        for k in ref.point_data:
            np.testing.assert_array_equal(other.point_data[k], ref.point_data[k])
    with pytest.raises(TypeError):
        io.write_vtu(42, tmp_path / "bad.vtu")  # type: ignore[arg-type]


def test_vtu_output_callback_and_pvd(tmp_path: Path) -> None:
    sim = make_sim()
    out = io.VtuOutput(tmp_path / "out", Every(steps=10), name="dam").attach(sim)
    times: list[float] = []
    sim.add_callback(Every(steps=10), lambda s: times.append(s.time))
    sim.run(T_END, max_steps=30)
    out.close()
    files = sorted(p.name for p in (tmp_path / "out").glob("*.vtu"))
    assert files == [f"dam_{i:05d}.vtu" for i in range(4)]
    root = ET.parse(tmp_path / "out" / "dam.pvd").getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    ds = root.findall("./Collection/DataSet")
    assert [d.get("file") for d in ds] == files  # relative to the .pvd
    assert [float(d.get("timestep")) for d in ds] == times  # exact (repr) times
    assert times[0] == 0.0 and times[-1] == sim.time
    last = meshio.read(tmp_path / "out" / ds[-1].get("file"))
    np.testing.assert_array_equal(last.point_data["pressure"], sim.state().p)


def test_pvd_writer_relative_paths(running: Simulation, tmp_path: Path) -> None:
    with io.PvdWriter(tmp_path / "res" / "run.pvd") as pvd:
        pvd.add(0.5, io.write_vtu(running, tmp_path / "res" / "vtu" / "a.vtu"))
        pvd.add(1.25, io.write_vtu(running, tmp_path / "res" / "b.vtu"))
    assert io.read_pvd(tmp_path / "res" / "run.pvd") == [(0.5, "vtu/a.vtu"), (1.25, "b.vtu")]
    with pytest.raises(wcmps.ParameterError, match="closed"):  # a ValueError too
        pvd.add(2.0, tmp_path / "res" / "b.vtu")
    # append keeps the entries (restart), drop_from removes those after a checkpoint
    pvd2 = io.PvdWriter(tmp_path / "res" / "run.pvd", append=True)
    assert pvd2.drop_from(1.0) == ["b.vtu"]
    assert io.read_pvd(tmp_path / "res" / "run.pvd") == [(0.5, "vtu/a.vtu")]


# ============================================================================ snapshots
def test_snapshot_round_trip(running: Simulation, tmp_path: Path) -> None:
    path = io.write_snapshot(running, tmp_path / "snap.h5")
    snap = io.read_snapshot(path)
    for k, a in internal(running).items():
        assert snap["arrays"][k].dtype == a.dtype
        np.testing.assert_array_equal(snap["arrays"][k], a)
    assert snap["time"] == running.time and snap["dt"] == running.dt and snap["step"] == running.step == 40
    assert snap["n_active"] == running.n_active and snap["n_static"] == running.core.n_static
    assert snap["params"] == json.loads(json.dumps(running.params.to_dict()))
    assert snap["scene_fingerprint"] == running.scene.fingerprint()
    assert snap["wcmps_version"] == wcmps.__version__
    assert snap["format_version"] == io.FORMAT_VERSION == 2
    assert snap["open_boundaries"] is None  # a closed scene
    assert len(snap["checksum"]) == 64 and int(snap["checksum"], 16) >= 0
    st, ref = io.snapshot_state(snap), running.state()
    for k in ("id", "x", "y", "u", "v", "p", "n", "kind", "surface"):
        np.testing.assert_array_equal(getattr(st, k), getattr(ref, k))
    assert (st.time, st.step) == (ref.time, ref.step)
    with h5py.File(path, "r") as f:  # plain HDF5, readable by any tool
        assert f.attrs["format"] == "wcmps-snapshot"
        assert json.loads(f.attrs["params"])["c0"] == 15.0
        np.testing.assert_array_equal(f["particles/xb"][()], running.view("xb"))


def test_read_snapshot_rejects_other_files(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="does not exist"):
        io.read_snapshot(tmp_path / "nope.h5")
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(CheckpointError, match="text.h5"):
        io.read_snapshot(tmp_path / "text.h5")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(CheckpointError, match="not a wcmps snapshot"):
        io.read_snapshot(tmp_path / "other.h5")


# ============================================================================ restart
def test_kill_and_restart_is_bitwise_identical(tmp_path: Path) -> None:
    N, M = 150, 50
    ref = make_sim()
    ref.run(T_END, max_steps=N)
    ck = io.save_checkpoint(ref, tmp_path / "checkpoint.h5")
    t_ck, rebuilds_ck = ref.time, ref.core.rebuilds
    ref.run(T_END, max_steps=M)
    mid = internal(ref)
    ref.run(T_END, max_steps=N - M)
    assert ref.step == 2 * N
    # the continued part exercises neighbour-list rebuilds with reordering by cell
    assert ref.core.rebuilds >= rebuilds_ck + 3
    final = internal(ref)
    # what a fresh process does: build the same scene + params, load, continue
    sim = make_sim()
    snap = io.load_checkpoint(sim, ck)
    assert (sim.step, sim.time) == (N, t_ck) and snap["step"] == N
    sim.run(T_END, max_steps=N)
    assert sim.step == 2 * N and sim.time == ref.time and sim.dt == ref.dt
    got = internal(sim)
    for k in FIELDS:  # internal order included
        assert np.array_equal(got[k], final[k]), f"{k} differs after restart"
    for k in ("x", "y", "u", "v", "p"):
        assert np.array_equal(getattr(sim.state(), k), getattr(ref.state(), k))
    # restarting with another thread count (threads is not compared) is bitwise too
    sim2 = make_sim(threads=2)
    io.load_checkpoint(sim2, ck)
    before = sim2.core.rebuilds
    sim2.run(T_END, max_steps=M)
    assert sim2.core.rebuilds > before
    for k in FIELDS:
        assert np.array_equal(sim2.view(k), mid[k]), f"{k} differs after a restart on 2 threads"


def test_a_format_1_checkpoint_of_a_closed_scene_still_loads(running: Simulation, tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(io, "FORMAT_VERSION", 1)
    f = io.save_checkpoint(running, tmp_path / "v1.h5")
    monkeypatch.undo()
    sim = make_sim()
    snap = io.load_checkpoint(sim, f)
    assert snap["format_version"] == 1 and snap["open_boundaries"] is None
    for k, a in internal(running).items():
        np.testing.assert_array_equal(np.array(sim.view(k)), a)


def test_checkpoint_every_and_resume(tmp_path: Path) -> None:
    sim = make_sim()
    ck = io.CheckpointEvery(tmp_path, Every(steps=25), keep_previous=True).attach(sim)
    assert ck.path == tmp_path / "checkpoint.h5"
    sim.run(T_END, max_steps=60)
    assert ck.written == 3  # steps 0, 25, 50
    assert io.read_snapshot(ck.path)["step"] == 50
    assert io.read_snapshot(ck.previous)["step"] == 25
    assert ck.previous.name == "checkpoint.prev.h5"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.h5", "checkpoint.prev.h5"]
    # restart: resume, re-attach; the state just loaded is not written again
    sim2 = make_sim()
    ck2 = io.CheckpointEvery(tmp_path / "checkpoint.h5", Every(steps=25), keep_previous=True)
    ck2.resume(sim2)
    ck2.attach(sim2)
    assert sim2.step == 50
    sim2.run(T_END, max_steps=10)
    assert ck2.written == 0 and io.read_snapshot(ck.previous)["step"] == 25
    # a damaged latest falls back to the previous one, with a warning
    with open(ck.path, "r+b") as f:
        f.truncate(1000)
    sim3 = make_sim()
    with pytest.warns(RuntimeWarning, match="previous checkpoint"):
        io.CheckpointEvery(tmp_path, keep_previous=True).resume(sim3)
    assert sim3.step == 25


def test_a_restart_without_append_says_that_it_replaces_the_earlier_frames(tmp_path: Path) -> None:
    """A user audit: a restart with VtuOutput(append=False) wrote its frames over the first
    leg's from 00000 without a word (the CLI refuses this; the API did not even warn)."""
    first = make_sim()
    io.VtuOutput(tmp_path / "v", Every(steps=10)).attach(first)
    ck = io.CheckpointEvery(tmp_path / "v", Every(steps=20)).attach(first)
    first.run(T_END, max_steps=20)
    assert len(io.read_pvd(tmp_path / "v" / "particles.pvd")) == 3
    second = make_sim()
    io.VtuOutput(tmp_path / "v", Every(steps=10)).attach(second)
    ck.resume(second)
    with pytest.warns(wcmps.WcmpsWarning, match="whose particles.pvd listed 3 frame.* pass append=True"):
        second.run(T_END, max_steps=10)
    fresh = make_sim()  # a rerun from t = 0 into the same folder is a new series: no warning
    io.VtuOutput(tmp_path / "v", Every(steps=10)).attach(fresh)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fresh.run(T_END, max_steps=10)


def test_restart_with_output_callbacks_is_bitwise_identical(tmp_path: Path) -> None:
    """Every(dt=...) outputs shorten steps to land on their times: the restarted run,
    with the same callbacks registered before loading, takes the same steps and writes
    the same VTU series."""
    def attach(sim: Simulation, where: Path, append: bool = False) -> io.CheckpointEvery:
        io.VtuOutput(where, Every(dt=0.004), append=append).attach(sim)
        return io.CheckpointEvery(where, Every(steps=70)).attach(sim)

    ref = make_sim()
    attach(ref, tmp_path / "a")
    ref.run(T_END, max_steps=200)
    final = internal(ref)
    assert io.read_snapshot(tmp_path / "a" / "checkpoint.h5")["step"] == 140
    series = io.read_pvd(tmp_path / "a" / "particles.pvd")
    assert len(series) == 7  # t = 0, 0.004, ..., 0.024
    # the "crashed" run's folder, restarted
    import shutil

    shutil.copytree(tmp_path / "a", tmp_path / "b")
    sim = make_sim()
    ck = attach(sim, tmp_path / "b", append=True)
    ck.resume(sim)
    assert sim.step == 140
    sim.run(T_END, max_steps=200 - sim.step)
    assert sim.time == ref.time and ck.written == 0
    for k in FIELDS:
        assert np.array_equal(sim.view(k), final[k]), f"{k} differs after restart with callbacks"
    assert io.read_pvd(tmp_path / "b" / "particles.pvd") == series
    for _, f in series[-2:]:  # rewritten after the restart, same content
        a, b = meshio.read(tmp_path / "a" / f), meshio.read(tmp_path / "b" / f)
        np.testing.assert_array_equal(a.point_data["pressure"], b.point_data["pressure"])


# ============================================================================ atomicity
def _checkpoint_at(tmp_path: Path, steps: int) -> tuple[Simulation, Path, dict[str, np.ndarray]]:
    sim = make_sim()
    sim.run(T_END, max_steps=steps)
    path = io.save_checkpoint(sim, tmp_path / "checkpoint.h5")
    return sim, path, internal(sim)


def _assert_loads(path: Path, step: int, arrays: dict[str, np.ndarray]) -> None:
    fresh = make_sim()
    io.load_checkpoint(fresh, path)
    assert fresh.step == step
    for k in FIELDS:
        assert np.array_equal(fresh.view(k), arrays[k])


def _boom(*args, **kwargs):
    raise OSError("simulated crash")


def test_crash_before_rename_keeps_previous_checkpoint(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sim, path, good = _checkpoint_at(tmp_path, 20)
    sim.run(T_END, max_steps=10)
    with monkeypatch.context() as m:
        m.setattr(io.os, "replace", _boom)
        with pytest.raises(OSError, match="simulated crash"):
            io.save_checkpoint(sim, path)
    _assert_loads(path, 20, good)
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.h5"]  # no temporary left


def test_crash_while_writing_keeps_previous_checkpoint(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sim, path, good = _checkpoint_at(tmp_path, 20)
    sim.run(T_END, max_steps=10)
    real_write = io._write_h5

    def half_write(p, arrays, meta, checksum):
        with h5py.File(p, "w") as f:  # a partial file, then the crash
            f.create_dataset("particles/x", data=arrays["x"])
        raise OSError("simulated crash")

    with monkeypatch.context() as m:
        m.setattr(io, "_write_h5", half_write)
        with pytest.raises(OSError, match="simulated crash"):
            io.save_checkpoint(sim, path, keep_previous=True)
        m.setattr(io, "_write_h5", real_write)
        m.setattr(io, "_fsync_file", _boom)  # crash at the flush to disk
        with pytest.raises(OSError, match="simulated crash"):
            io.save_checkpoint(sim, path)
    _assert_loads(path, 20, good)
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.h5"]
    # a plain (non-atomic) write to the same name, interrupted, would have destroyed it
    io.save_checkpoint(sim, path)
    _assert_loads(path, 30, internal(sim))


def test_process_killed_while_writing(tmp_path: Path) -> None:
    """A real crash: the writing process dies (os._exit) half-way through the data."""
    script = textwrap.dedent(f"""
        import os, h5py, numpy as np, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_io import make_sim, T_END
        from wcmps import io
        sim = make_sim()
        sim.run(T_END, max_steps=20)
        io.save_checkpoint(sim, {str(tmp_path / 'checkpoint.h5')!r})
        sim.run(T_END, max_steps=10)
        def dying_write(p, arrays, meta, checksum):
            with h5py.File(p, "w") as f:
                f.create_dataset("particles/x", data=arrays["x"])
                f.flush()
                os._exit(9)
        io._write_h5 = dying_write
        io.save_checkpoint(sim, {str(tmp_path / 'checkpoint.h5')!r})
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                       cwd=str(tmp_path))
    assert r.returncode == 9, r.stderr
    names = sorted(p.name for p in tmp_path.iterdir())
    assert "checkpoint.h5" in names and any(n.endswith(".tmp") for n in names)  # the dead write's temp
    fresh = make_sim()
    io.load_checkpoint(fresh, tmp_path / "checkpoint.h5")
    assert fresh.step == 20


# ============================================================================ corruption
def test_a_checkpoint_or_snapshot_onto_a_folder_is_refused_before_writing(running: Simulation, tmp_path: Path) -> None:
    target = tmp_path / "runs"
    target.mkdir()
    for write in (io.save_checkpoint, io.write_snapshot):
        with pytest.raises(IsADirectoryError, match="is a folder"):
            write(running, target)
    assert [p.name for p in tmp_path.iterdir()] == ["runs"] and not any(target.iterdir())


def test_truncated_checkpoint_raises(running: Simulation, tmp_path: Path) -> None:
    path = io.save_checkpoint(running, tmp_path / "checkpoint.h5")
    size = path.stat().st_size
    for keep in (size - 1, size // 2, 100, 0):
        bad = tmp_path / f"trunc_{keep}.h5"
        bad.write_bytes(path.read_bytes()[:keep])
        sim = make_sim()
        with pytest.raises(CheckpointError, match=f"trunc_{keep}.h5"):
            io.load_checkpoint(sim, bad)
        assert sim.step == 0  # untouched


def _drop_file_hash(path: Path) -> None:
    """Blank the file-hash header in the user block: the file reads as one of a wcmps
    before 2026-12-25, which only the content checksum guards."""
    raw = bytearray(path.read_bytes())
    assert raw.startswith(io._FILE_HASH_MAGIC)
    raw[: io._USERBLOCK_BYTES] = bytes(io._USERBLOCK_BYTES)
    path.write_bytes(bytes(raw))


@pytest.mark.parametrize("file_hash", [True, False], ids=["file-hash", "content-checksum-only"])
@pytest.mark.parametrize("field", ["x", "u", "p", "xb", "kind", "id"])
def test_flipped_bytes_in_dataset_raise(running: Simulation, tmp_path: Path, field: str, file_hash: bool) -> None:
    """A damaged dataset is refused by the file hash, and without one (an older file) by the
    content checksum."""
    path = io.save_checkpoint(running, tmp_path / "checkpoint.h5")
    if not file_hash:
        _drop_file_hash(path)
    with h5py.File(path, "r") as f:
        ds = f[f"particles/{field}"]
        offset, nbytes = ds.id.get_offset(), ds.id.get_storage_size()
    assert offset is not None and nbytes > 0
    raw = bytearray(path.read_bytes())
    raw[offset + nbytes // 2] ^= 0x10
    path.write_bytes(bytes(raw))
    sim = make_sim()
    match = "do not match the SHA-256 written with it" if file_hash else "checkpoint.h5 fails its SHA-256 checksum"
    with pytest.raises(CheckpointError, match=match):
        io.load_checkpoint(sim, path)
    assert sim.step == 0


def test_damaged_hdf5_metadata_is_refused_before_hdf5_reads_it(running: Simulation, tmp_path: Path) -> None:
    """Bytes of the superblock and the object headers (the first 3 kB after the user block):
    h5py 3.16 / HDF5 2.0 crashed the process or hung on some of these before the file hash
    was checked ahead of it; each is now a CheckpointError, the simulation untouched."""
    path = io.save_checkpoint(running, tmp_path / "checkpoint.h5")
    good = path.read_bytes()
    assert good.startswith(io._FILE_HASH_MAGIC) and good[io._USERBLOCK_BYTES:].startswith(b"\x89HDF")
    for off in range(io._USERBLOCK_BYTES, io._USERBLOCK_BYTES + 3072, 37):
        raw = bytearray(good)
        raw[off] ^= 0xFF
        bad = tmp_path / "damaged.h5"
        bad.write_bytes(bytes(raw))
        sim = make_sim()
        with pytest.raises(CheckpointError, match="do not match the SHA-256"):
            io.load_checkpoint(sim, bad)
        assert sim.step == 0
    # and CheckpointEvery.resume falls back to the previous checkpoint, as documented
    sim = make_sim()
    ck = io.CheckpointEvery(tmp_path / "run", Every(steps=10), keep_previous=True).attach(sim)
    sim.run(T_END, max_steps=20)
    raw = bytearray(ck.path.read_bytes())
    raw[io._USERBLOCK_BYTES + 993] ^= 0xFF
    ck.path.write_bytes(bytes(raw))
    fresh = make_sim()
    rc = io.CheckpointEvery(tmp_path / "run", Every(steps=10), keep_previous=True).attach(fresh)
    with pytest.warns(io.CheckpointFallbackWarning, match="loaded the previous checkpoint"):
        rc.resume(fresh)
    assert rc.loaded_from == ck.previous and fresh.step == 10


def test_file_without_file_hash_still_loads(running: Simulation, tmp_path: Path) -> None:
    """A checkpoint whose user block holds no file hash (as one written before it existed)
    loads, bitwise, and a damaged byte in the header itself only costs that check."""
    path = io.save_checkpoint(running, tmp_path / "checkpoint.h5")
    _drop_file_hash(path)
    sim = make_sim()
    io.load_checkpoint(sim, path)
    for k, v in internal(running).items():
        np.testing.assert_array_equal(internal(sim)[k], v, err_msg=k)
    fresh = io.save_checkpoint(running, tmp_path / "fresh.h5")
    raw = bytearray(fresh.read_bytes())
    raw[3] ^= 0xFF  # the magic no longer reads: the file is read as one without a file hash
    fresh.write_bytes(bytes(raw))
    sim = make_sim()
    io.load_checkpoint(sim, fresh)
    assert sim.step == running.step


def test_random_byte_flips_never_load_garbage(running: Simulation, tmp_path: Path) -> None:
    path = io.save_checkpoint(running, tmp_path / "checkpoint.h5")
    good = path.read_bytes()
    ref = internal(running)
    rng = np.random.default_rng(7)
    for k, off in enumerate(rng.integers(0, len(good), size=24)):
        raw = bytearray(good)
        raw[off] ^= 1 << int(rng.integers(0, 8))
        bad = tmp_path / f"flip_{k}.h5"
        bad.write_bytes(bytes(raw))
        sim = make_sim()
        try:
            io.load_checkpoint(sim, bad)
        except CheckpointError as exc:
            assert bad.name in str(exc)
            assert sim.step == 0
        else:  # a flip in unused bytes: the state loaded must be the original one
            for name in FIELDS:
                assert np.array_equal(sim.view(name), ref[name])


# ============================================================================ mismatch
def test_mismatched_scene_or_params_raise(running: Simulation, tmp_path: Path) -> None:
    path = io.save_checkpoint(running, tmp_path / "checkpoint.h5")
    other = make_sim(width=0.12)
    with pytest.raises(CheckpointError, match="scene particles: checkpoint 632, simulation") as e:
        io.load_checkpoint(other, path)
    assert "scene fingerprint" in str(e.value) and "checkpoint.h5" in str(e.value)
    assert other.step == 0
    # same particle counts, different geometry (the column at the right wall)
    mirrored = Scene(spacing=0.01)
    mirrored.add_box(0.0, 0.0, 0.4, 0.3)
    mirrored.add_fluid(Rectangle(0.3, 0.0, 0.4, 0.2))
    sim = Simulation(mirrored, dam_break_params())
    assert len(sim.particles) == len(running.particles)
    with pytest.raises(CheckpointError, match="scene fingerprint") as e:
        io.load_checkpoint(sim, path)
    assert "scene particles" not in str(e.value) and "initial particle sets differ" in str(e.value)
    with pytest.raises(CheckpointError, match=r"parameters differ: c0: checkpoint 15\.0, simulation 20\.0"):
        io.load_checkpoint(make_sim(c0=20.0), path)
    with pytest.raises(CheckpointError, match="threads"):
        io.load_checkpoint(make_sim(threads=2), path, strict_threads=True)
    # a simulation from the same scene's ParticleSet: the particle fingerprint matches
    ps = dam_break_scene().build(3.1)
    sim = Simulation(ps, dam_break_params())
    io.load_checkpoint(sim, path)
    assert sim.step == running.step


@pytest.mark.parametrize(("name", "earlier", "other", "message"),
                         [("wall_roughness", 0.0, 1e-3, r"wall_roughness: checkpoint 0\.0, simulation 0\.001"),
                          ("wall_refinement", 1, 2, r"wall_refinement: checkpoint 1, simulation 2")])
def test_a_checkpoint_written_before_a_parameter_was_added_still_loads(running: Simulation, tmp_path: Path,
                                                                       name: str, earlier: object, other: object,
                                                                       message: str) -> None:
    # checkpoints written before SolverParams.wall_roughness (wall_refinement) existed lack
    # it; they ran with 0 (1)
    arrays, meta = io._state_of(running)  # written as the earlier writer did: without the field
    d = json.loads(meta["params"])
    assert d.pop(name) == earlier
    meta["params"] = json.dumps(d, sort_keys=True)
    path = tmp_path / "old.h5"
    io._write_h5(path, arrays, meta, io._checksum(arrays, meta))
    sim = make_sim()
    io.load_checkpoint(sim, path)
    assert sim.step == running.step
    with pytest.raises(CheckpointError, match=message):
        io.load_checkpoint(make_sim(**{name: other}), path)


# ============================================================================ self-contained files
def test_simulation_from_snapshot_continues_bitwise(tmp_path: Path) -> None:
    ref = make_sim()
    ref.run(T_END, max_steps=60)
    path = io.save_checkpoint(ref, tmp_path / "checkpoint.h5")
    snap = io.read_snapshot(path)
    ps = snap["initial_particles"]
    assert ps is not None and len(ps) == len(ref.particles) and ps.bounds == ref.particles.bounds
    np.testing.assert_array_equal(ps.x, ref.particles.x)
    with h5py.File(path, "r") as f:
        assert set(f["scene"]) == {"x", "y", "u", "v", "kind", "wall_of"}
    for bad in (-1, 1.5, True):  # the caller's value, not the file, is named
        with pytest.raises(wcmps.ParameterError, match="threads must be an integer"):
            io.simulation_from_snapshot(path, threads=bad)  # type: ignore[arg-type]
    with pytest.raises(wcmps.ParameterError, match="stored capacity"):
        io.simulation_from_snapshot(path, capacity=10**6)
    sim = io.simulation_from_snapshot(path, threads=2)
    assert sim.threads == 2 and sim.step == 60 and sim.scene is None
    ref.run(T_END, max_steps=60)
    sim.run(T_END, max_steps=60)
    for k in FIELDS:
        assert np.array_equal(sim.view(k), ref.view(k)), f"{k} differs"
    # a flipped byte in the stored scene is detected (by the file hash first; without one, as
    # in a file of a wcmps before it, by the scene's fingerprint)
    _drop_file_hash(path)
    with h5py.File(path, "r") as f:
        ds = f["scene/x"]
        offset, nbytes = ds.id.get_offset(), ds.id.get_storage_size()
    raw = bytearray(path.read_bytes())
    raw[offset + nbytes // 3] ^= 0x04
    path.write_bytes(bytes(raw))
    with pytest.raises(CheckpointError, match="scene particles fail their fingerprint"):
        io.simulation_from_snapshot(path)
    # an HDF5 snapshot without the scene group (older files) says what to do
    with h5py.File(path, "r+") as f:
        del f["scene"]
    with pytest.raises(CheckpointError, match="holds no scene particles"):
        io.simulation_from_snapshot(path)


def test_vtu_snapshot_counts_for_a_scene(tmp_path: Path) -> None:
    """Done-when (issue 8): a VTU written by wcmps opens with meshio with the right number of
    points and fields, for all particles and for the fluid only."""
    sim = make_sim()
    sim.run(T_END, max_steps=5)
    for fluid_only, n in ((False, sim.n_active), (True, sim.n_fluid)):
        m = meshio.read(io.write_vtu(sim, tmp_path / f"s{fluid_only}.vtu", fluid_only=fluid_only))
        assert len(m.points) == n and len(m.point_data) == 6
        assert all(len(v) == n for v in m.point_data.values())


def test_checkpoint_folder_without_a_slash_and_a_closed_vtu_output(tmp_path: Path) -> None:
    """``CheckpointEvery("run")`` with no such folder yet wrote a file named ``run``; a new
    path without a suffix is now a folder. A closed VtuOutput wrote its next VTU file and
    only then failed (a file the collection did not list): it now fails first."""
    ck = io.CheckpointEvery(tmp_path / "run", Every(steps=10))
    assert ck.path == tmp_path / "run" / "checkpoint.h5"
    (tmp_path / "plain").write_text("")  # an existing file without a suffix stays the file
    assert io.CheckpointEvery(tmp_path / "plain").path == tmp_path / "plain"
    assert io.CheckpointEvery(tmp_path / "ck.h5").path == tmp_path / "ck.h5"
    sim = make_sim()
    out = io.VtuOutput(tmp_path / "vtu", Every(steps=10)).attach(sim)
    sim.run(T_END, max_steps=10)
    n = len(list((tmp_path / "vtu").glob("*.vtu")))
    out.close()
    with pytest.raises(wcmps.ParameterError, match="closed"):
        sim.run(T_END, max_steps=10)
    with pytest.raises(wcmps.ParameterError, match="needs a schedule"):  # a user mistake: wcmps's error type
        io.VtuOutput(tmp_path / "vtu2").attach(sim)
    with pytest.raises(wcmps.ParameterError, match="needs a schedule"):
        io.CheckpointEvery(tmp_path / "ck2.h5").attach(sim)
    assert len(list((tmp_path / "vtu").glob("*.vtu"))) == n


# ============================================================================ failures found by an audit
def test_a_checkpoint_that_does_not_fit_is_refused_before_h5py_writes(tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """A full disk during a checkpoint write crashed the process (h5py 3.16 / HDF5 2.0: a
    segmentation fault, rc 139) and left a partial .checkpoint.h5.*.tmp. The free space is
    now checked first: OSError(ENOSPC), nothing written, the last checkpoint intact."""
    import errno
    import shutil
    from collections import namedtuple

    sim, path, good = _checkpoint_at(tmp_path, 20)
    sim.run(T_END, max_steps=10)
    size = path.stat().st_size
    usage = namedtuple("usage", "total used free")
    written: list[Path] = []
    monkeypatch.setattr(io, "_write_h5", lambda p, *a: written.append(p))  # h5py must not be reached
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - size + 1, size - 1))
    for write in (lambda: io.save_checkpoint(sim, path, keep_previous=True),
                  lambda: io.write_snapshot(sim, tmp_path / "snap.h5")):
        with pytest.raises(OSError) as e:
            write()
        assert e.value.errno == errno.ENOSPC and "MB are free in" in str(e.value)
    assert written == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.h5"]  # no temporary, no previous
    monkeypatch.undo()
    _assert_loads(path, 20, good)
    # with room (the real disk) it writes; a failed HDF5 write is an OSError, not h5py's RuntimeError
    assert io.save_checkpoint(sim, path, keep_previous=True) == path
    _assert_loads(path, 30, internal(sim))

    def failing(p, *a):
        with h5py.File(p, "w") as f:
            f.create_dataset("particles/x", data=np.zeros(3))
        raise RuntimeError("Can't destroy cache (slist already enabled?)")

    monkeypatch.setattr(io, "_write_h5", failing)
    with pytest.raises(OSError, match="HDF5 could not write checkpoint.h5"):
        io.save_checkpoint(sim, path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.h5", "checkpoint.prev.h5"]


def _flip_in_params(path: Path) -> None:
    """Flip bit 0x80 of a byte of the params attribute (JSON text): no longer UTF-8."""
    raw = bytearray(path.read_bytes())
    at = raw.find(b'"artificial_viscosity"')
    assert at > 0
    raw[at + 2] ^= 0x80
    path.write_bytes(bytes(raw))


def test_a_flipped_bit_in_a_text_attribute_is_a_checkpoint_error_and_resume_falls_back(tmp_path: Path) -> None:
    """A flipped bit in a string attribute escaped read_snapshot as UnicodeEncodeError (from
    the checksum), so CheckpointEvery.resume never tried checkpoint.prev.h5; when both files
    were damaged the error named only the latest."""
    sim = make_sim()
    ck = io.CheckpointEvery(tmp_path, Every(steps=10), keep_previous=True).attach(sim)
    sim.run(T_END, max_steps=20)
    prev_state = io.read_snapshot(ck.previous)
    assert prev_state["step"] == 10 and io.read_snapshot(ck.path)["step"] == 20
    _drop_file_hash(ck.path)  # the attribute's own check (the file hash would refuse it first)
    _flip_in_params(ck.path)
    with pytest.raises(CheckpointError, match=r"cannot verify snapshot .*checkpoint\.h5: the file is corrupt"):
        io.read_snapshot(ck.path)
    fresh = make_sim()
    rc = io.CheckpointEvery(tmp_path, Every(steps=10), keep_previous=True).attach(fresh)
    with pytest.warns(io.CheckpointFallbackWarning, match="loaded the previous checkpoint"):
        rc.resume(fresh)
    assert rc.loaded_from == ck.previous and fresh.step == 10
    _drop_file_hash(ck.previous)
    _flip_in_params(ck.previous)
    other = make_sim()
    with pytest.raises(CheckpointError) as e:
        io.CheckpointEvery(tmp_path, Every(steps=10), keep_previous=True).attach(other).resume(other)
    msg = str(e.value)
    assert str(ck.path) in msg and f"the previous checkpoint {ck.previous} cannot be loaded either" in msg
    assert other.step == 0


def test_a_checkpoint_with_nan_particles_and_a_valid_checksum_is_refused(tmp_path: Path) -> None:
    """A crafted (or miswritten) checkpoint with NaN in the particle arrays and a checksum
    that matches loaded; the next step tripped the non-finite guard, which "restored" the
    NaN state. Reading now refuses non-finite x, y, u, v, p, n."""
    sim = make_sim()
    ck = io.CheckpointEvery(tmp_path, Every(steps=10), keep_previous=True).attach(sim)
    sim.run(T_END, max_steps=20)
    for field in ("x", "u", "p", "n"):
        arrays, meta = io._state_of(sim)
        arrays[field][meta["n_static"] + 5] = np.nan if field != "n" else np.inf  # a fluid particle
        bad = tmp_path / f"nan_{field}.h5"
        io._write_h5(bad, arrays, meta, io._checksum(arrays, meta))  # a checksum that matches
        assert io.read_snapshot(bad, verify=False)["step"] == 20  # unchecked: what is stored
        fresh = make_sim()
        with pytest.raises(CheckpointError, match=f"particles/{field} holds 1 non-finite value"):
            io.load_checkpoint(fresh, bad)
        assert fresh.step == 0
    io._write_h5(ck.path, arrays, meta, io._checksum(arrays, meta))  # the latest one: resume falls back
    fresh = make_sim()
    rc = io.CheckpointEvery(tmp_path, Every(steps=10), keep_previous=True).attach(fresh)
    with pytest.warns(io.CheckpointFallbackWarning, match="non-finite"):
        rc.resume(fresh)
    assert fresh.step == 10 and np.all(np.isfinite(fresh.view("n")))


def test_a_nan_state_is_refused_by_save_checkpoint_and_warned_of_by_write_snapshot(tmp_path: Path) -> None:
    """An audit: save_checkpoint of a NaN state failed on reading its temporary file back,
    named that file and advised an older checkpoint; write_snapshot wrote it without a word."""
    sim = make_sim()
    names = ("x", "y", "u", "v", "p", "n", "xb", "yb", "kind", "surface", "id")
    st = {k: np.array(sim.core.view(k), copy=True) for k in names}
    st["p"][-1] = np.nan
    sim.core.set_state(0.0, sim.dt, 0, *(st[k] for k in names))
    with pytest.raises(CheckpointError, match=r"cannot checkpoint to .*ck\.h5: the state holds NaN or inf"):
        io.save_checkpoint(sim, tmp_path / "ck.h5")
    assert list(tmp_path.iterdir()) == []  # nothing written, no temporary file
    with pytest.warns(wcmps.WcmpsWarning, match="1 particle.s. with NaN or inf values written as they are"):
        io.write_snapshot(sim, tmp_path / "nan.h5")
    with pytest.raises(CheckpointError, match=r"holds 1 non-finite value.*verify=False\) returns it unchecked"):
        io.read_snapshot(tmp_path / "nan.h5")
    assert np.isnan(io.read_snapshot(tmp_path / "nan.h5", verify=False)["arrays"]["p"][-1])


def test_a_file_that_is_not_hdf5_is_named_as_such(tmp_path: Path) -> None:
    for name, content in (("a.npz", b"PK\x03\x04 not hdf5"), ("b.h5", b"some text")):
        (tmp_path / name).write_bytes(content)
        with pytest.raises(CheckpointError, match=f"{name} is not an HDF5 file"):
            io.read_snapshot(tmp_path / name)


def test_a_missing_latest_checkpoint_falls_back_to_the_previous_one(tmp_path: Path) -> None:
    sim = make_sim()
    ck = io.CheckpointEvery(tmp_path, Every(steps=10), keep_previous=True).attach(sim)
    sim.run(T_END, max_steps=20)
    ck.path.unlink()
    fresh = make_sim()
    rc = io.CheckpointEvery(tmp_path, Every(steps=10), keep_previous=True).attach(fresh)
    with pytest.warns(io.CheckpointFallbackWarning, match="does not exist; loaded the previous checkpoint"):
        rc.resume(fresh)
    assert fresh.step == 10 and rc.loaded_from == ck.previous


def test_a_pvd_that_cannot_be_appended_to_says_to_move_its_vtu_files_too(tmp_path: Path) -> None:
    """The message said "move it away", and a restart with the PVD moved away wrote its
    frames over the VTU files left behind: it now names them."""
    (tmp_path / "particles.pvd").write_text("<bad")
    with pytest.raises(wcmps.ParameterError, match=r"move it and the VTU files it lists \(particles_\*\.vtu\) away"):
        io.VtuOutput(tmp_path, append=True)


def test_a_frame_that_cannot_be_listed_is_not_left_behind(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """On a full disk the frame's VTU file was written and the collection's rewrite failed,
    leaving a file that no .pvd lists (and the space it holds, which the run's last
    run.json then lacked). The frame is removed and the collection stays as on disk."""
    import errno

    sim = make_sim()
    out = io.VtuOutput(tmp_path, Every(steps=5)).attach(sim)
    sim.run(T_END, max_steps=10)  # frames 0, 1, 2
    real = io._replace_text

    def full(path, text):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(io, "_replace_text", full)
    with pytest.raises(OSError, match="No space left"):
        sim.run(T_END, max_steps=5)
    monkeypatch.setattr(io, "_replace_text", real)
    assert sorted(p.name for p in tmp_path.glob("*.vtu")) == [f"particles_0000{i}.vtu" for i in range(3)]
    assert len(out.pvd.entries) == 3 and io.read_pvd(out.pvd.path) == out.pvd.entries


def test_write_vtu_warns_about_non_finite_values(running: Simulation, tmp_path: Path) -> None:
    """NaN and inf went into a VTU file without a word (ParaView then colours by a range
    that hides them, or shows nothing): they are still written, as stored, but with a
    WcmpsWarning that counts them per field and names particle ids."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a finite state: no warning
        io.write_vtu(running, tmp_path / "ok.vtu")
    st = running.state()
    fluid = np.nonzero(st.kind == Kind.FLUID)[0]
    st.p[fluid[3]] = np.nan
    st.u[fluid[5]] = np.inf
    st.v[fluid[5]] = -np.inf
    st.y[fluid[7]] = np.nan
    with pytest.warns(wcmps.WcmpsWarning) as rec:
        io.write_vtu(st, tmp_path / "bad.vtu")
    msg = str(rec[0].message)
    assert "bad.vtu" in msg and "3 particle(s)" in msg
    assert "pressure 1" in msg and "velocity 1" in msg and "position 1" in msg
    assert f"{st.id[fluid[3]]}" in msg and f"{st.id[fluid[7]]}" in msg
    m = meshio.read(tmp_path / "bad.vtu")  # written as they are
    assert np.isnan(m.point_data["pressure"]).sum() == 1 and np.isinf(m.point_data["velocity"]).sum() == 2
    good = running.state()
    good.n[np.nonzero(good.kind != Kind.FLUID)[0][0]] = np.nan  # a wall particle's, left out with fluid_only
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        io.write_vtu(good, tmp_path / "fluid.vtu", fluid_only=True)


def test_the_user_guide_documents_the_hdf5_layout_h5py_users_read(running: Simulation, tmp_path: Path) -> None:
    """The user guide said that a snapshot holds "the full state" but not where or in what
    units, so reading a checkpoint with h5py meant reading wcmps/io.py. Every group,
    dataset and root attribute of a checkpoint is named in the guide now, and the file
    holds them."""
    import re as _re

    guide = (Path(__file__).resolve().parents[1] / "docs" / "user_guide.md").read_text(encoding="utf-8")
    section = guide[guide.index("HDF5 snapshots hold"):guide.index("## 4. Probes")]
    path = io.save_checkpoint(running, tmp_path / "checkpoint.h5")
    with h5py.File(path, "r") as f:
        names: list[str] = []
        f.visit(names.append)
        attrs = list(f.attrs)
        assert f["particles/p"].shape == (running.n_active,)
    for name in names:
        assert f"`{name.split('/')[-1]}`" in section or f"`/{name}`" in section, name
    for a in attrs:
        assert f"`{a}`" in section, a
    assert _re.search(r"`p`[^.]*\[Pa\]", section) and "internal order" in section


def test_a_vtu_frame_carries_its_simulated_time(running: Simulation, tmp_path: Path) -> None:
    """A frame opened without its .pvd showed no time (meshio writes no field data): each
    VTU now holds ``TimeValue``, the simulated time ParaView reads, and stays readable."""
    import xml.etree.ElementTree as ET

    def time_value(path: Path) -> float:
        arrays = ET.parse(path).getroot().findall("./UnstructuredGrid/FieldData/DataArray")
        (tv,) = [a for a in arrays if a.get("Name") == "TimeValue"]
        assert tv.get("type") == "Float64" and tv.get("NumberOfTuples") == "1"
        return float(tv.text)

    assert running.time > 0
    p = io.write_vtu(running, tmp_path / "frame.vtu")
    assert time_value(p) == running.time                    # repr round-trips bitwise
    st = running.state()
    assert time_value(io.write_vtu(st, tmp_path / "state.vtu", fluid_only=True)) == st.time
    m = meshio.read(p)
    np.testing.assert_array_equal(m.point_data["pressure"], st.p)
    np.testing.assert_array_equal(m.points[:, 0], st.x)


def test_flags_given_as_text_are_refused(running: Simulation, tmp_path: Path) -> None:
    """A text such as "no" is truthy: fluid_only="no" wrote fluid only, keep_previous="no" kept."""
    from wcmps.errors import ParameterError

    for bad in ("no", 0, None):
        with pytest.raises(ParameterError, match="fluid_only must be True or False"):
            io.write_vtu(running, tmp_path / "a.vtu", fluid_only=bad)  # type: ignore[arg-type]
        with pytest.raises(ParameterError, match="keep_previous must be True or False"):
            io.save_checkpoint(running, tmp_path / "c.h5", keep_previous=bad)  # type: ignore[arg-type]
        with pytest.raises(ParameterError, match="keep_previous must be True or False"):
            io.CheckpointEvery(tmp_path / "c.h5", Every(steps=10), keep_previous=bad)  # type: ignore[arg-type]
        with pytest.raises(ParameterError, match="append must be True or False"):
            io.VtuOutput(tmp_path / "v", Every(steps=10), append=bad)  # type: ignore[arg-type]
    assert not any(tmp_path.glob("*.vtu")) and not any(tmp_path.glob("*.h5"))
    io.write_vtu(running, tmp_path / "a.vtu", fluid_only=np.bool_(True))  # a numpy bool is a bool


def test_a_snapshot_rebuilt_with_too_many_threads_blames_the_argument(running: Simulation, tmp_path: Path) -> None:
    from wcmps.errors import ParameterError

    path = io.save_checkpoint(running, tmp_path / "c.h5")
    with pytest.raises(ParameterError, match="threads must be an integer from 0"):
        io.simulation_from_snapshot(path, threads=10**6)
