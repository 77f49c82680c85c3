"""Tests of grainflow.io: H5MD, VTK (checked with meshio) and LAMMPS text formats."""

from __future__ import annotations

import gzip
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from grainflow.io import (
    H5MDWriter,
    VTKSeriesWriter,
    read_data,
    read_dump,
    read_h5md,
    read_pvd,
    read_vtu,
    summarize,
    write_data,
    write_dump,
)

BENCH_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "bench" / "settled80k.data.gz"
LO = np.array([0.0, -0.01, 0.0])
HI = np.array([0.048, 0.038, 0.07])


def random_frame(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    return {
        "position": rng.uniform(LO, HI, size=(n, 3)),
        "velocity": rng.normal(size=(n, 3)),
        "angular_velocity": rng.normal(size=(n, 3)) * 10,
        "radius": rng.uniform(4.5e-4, 5.5e-4, size=n),
        "id": rng.permutation(n).astype(np.int64) + 1,
    }


def random_obs(rng: np.random.Generator, t: float) -> dict[str, object]:
    return {
        "time": t,
        "kinetic_energy": float(rng.random()),
        "contact_count": int(rng.integers(0, 100)),
        "stress": rng.normal(size=(3, 3)),
        "wall_force_0": rng.normal(size=3),
    }


def random_contacts(rng: np.random.Generator, m: int) -> dict[str, np.ndarray]:
    out = {
        "i": rng.integers(1, 50, size=m),
        "j": rng.integers(-3, 50, size=m),
        "overlap": rng.random(m) * 1e-6,
    }
    for k in ("point", "normal", "force_normal", "force_tangential", "branch"):
        out[k] = rng.normal(size=(m, 3))
    return out


def write_run(
    path: Path, n: int = 40, steps: tuple[int, ...] = (0, 100, 200), seed: int = 1, mode: str = "w"
) -> list[tuple[dict, dict, dict]]:
    rng = np.random.default_rng(seed)
    written = []
    with H5MDWriter(
        path,
        dimension=3,
        box_lo=LO,
        box_hi=HI,
        periodic=[True, True, False],
        scenario_text="[run]\nsteps = 200\n",
        mode=mode,
    ) as w:
        for k, step in enumerate(steps):
            t = step * 2.5e-6
            frame, obs, con = random_frame(rng, n), random_obs(rng, t), random_contacts(rng, 5 * k)
            assert w.write_frame(step, t, frame)
            assert w.write_observables(step, t, obs)
            assert w.write_contacts(step, t, con)
            written.append((frame, obs, con))
    return written


def test_h5md_layout_and_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "run.h5"
    written = write_run(path)
    with h5py.File(path, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/author"].attrs["name"] == "grainflow"
        assert f["h5md/creator"].attrs["name"] == "grainflow"
        assert "version" in f["h5md/creator"].attrs
        assert f.attrs["scenario"] == "[run]\nsteps = 200\n"
        box = f["particles/all/box"]
        assert int(box.attrs["dimension"]) == 3
        assert list(box.attrs["boundary"]) == ["periodic", "periodic", "none"]
        np.testing.assert_array_equal(box["edges"][()], HI - LO)
        np.testing.assert_array_equal(box["lo"][()], LO)
        for name in ("position", "velocity", "angular_velocity", "radius", "id"):
            g = f[f"particles/all/{name}"]
            assert g["step"].dtype == np.int64 and g["step"].shape == (3,)
            assert g["time"].dtype == np.float64 and g["time"].shape == (3,)
            assert g["step"].maxshape == (None,) and g["value"].maxshape[0] is None
            assert g["value"].chunks is not None
            expect = (3, 40, 3) if name not in ("radius", "id") else (3, 40)
            assert g["value"].shape == expect
            assert g["value"].dtype == (np.int64 if name == "id" else np.float64)
            np.testing.assert_array_equal(g["step"][()], [0, 100, 200])
            np.testing.assert_array_equal(g["time"][()], [0.0, 100 * 2.5e-6, 200 * 2.5e-6])
            for k, (frame, _, _) in enumerate(written):
                np.testing.assert_array_equal(g["value"][k], frame[name])
        shapes = {
            "time": (3,),
            "kinetic_energy": (3,),
            "contact_count": (3,),
            "stress": (3, 3, 3),
            "wall_force_0": (3, 3),
        }
        for name, shape in shapes.items():
            g = f[f"observables/{name}"]
            assert g["value"].shape == shape and g["step"].shape == (3,)
            for k, (_, obs, _) in enumerate(written):
                np.testing.assert_array_equal(g["value"][k], obs[name])
        assert f["observables/contact_count/value"].dtype == np.int64
        assert sorted(f["contacts"]) == ["frame_000000", "frame_000001", "frame_000002"]
        for k, (_, _, con) in enumerate(written):
            g = f[f"contacts/frame_{k:06d}"]
            assert int(g.attrs["step"]) == 100 * k and float(g.attrs["time"]) == k * 2.5e-4
            for name, arr in con.items():
                np.testing.assert_array_equal(g[name][()], arr)
            assert g["i"].dtype == np.int64 and g["point"].shape == (5 * k, 3)

    data = read_h5md(path, contacts=True)
    assert data["scenario"] == "[run]\nsteps = 200\n"
    assert data["boundary"] == ["periodic", "periodic", "none"]
    np.testing.assert_array_equal(data["box_hi"], LO + (HI - LO))
    np.testing.assert_array_equal(data["position"][2], written[2][0]["position"])
    np.testing.assert_array_equal(data["observables"]["stress"][1], written[1][1]["stress"])
    np.testing.assert_array_equal(data["observable_steps"]["stress"], [0, 100, 200])
    assert [c["step"] for c in data["contacts"]] == [0, 100, 200]
    text = summarize(path)
    assert "frames: 3, particles: 40" in text
    assert "steps: 0 .. 200" in text and "kinetic_energy" in text


@pytest.mark.parametrize("compression", ["gzip", "lzf"])
def test_h5md_compressed_round_trip(tmp_path: Path, compression: str) -> None:
    """A compressed file reads back bit for bit (frames, observables, contact snapshots,
    also an empty one); its datasets carry the filter; a bed of equal spheres at rest
    takes less room than uncompressed; an unknown filter is refused by name."""
    rng = np.random.default_rng(5)
    n = 20000
    frame = random_frame(rng, n)
    frame["radius"] = np.full(n, 5e-4)  # equal spheres
    frame["velocity"] = np.zeros((n, 3))  # at rest
    sizes = {}
    for comp in ("none", compression):
        path = tmp_path / f"{comp}.h5"
        with H5MDWriter(
            path, dimension=3, box_lo=LO, box_hi=HI, periodic=False, compression=comp
        ) as w:
            for k in range(3):
                w.write_frame(10 * k, 1e-3 * k, frame)
                w.write_observables(10 * k, 1e-3 * k, random_obs(np.random.default_rng(k), k))
                w.write_contacts(
                    10 * k,
                    1e-3 * k,
                    random_contacts(np.random.default_rng(k), 0 if k == 0 else 500),
                )
        sizes[comp] = path.stat().st_size
        data = read_h5md(path, contacts=True)
        for key, v in frame.items():
            np.testing.assert_array_equal(data[key][-1], v)
        c = random_contacts(np.random.default_rng(2), 500)
        for key, v in c.items():
            np.testing.assert_array_equal(data["contacts"][-1][key], v)
        with h5py.File(path) as f:
            want = None if comp == "none" else compression
            assert f["particles/all/position/value"].compression == want
            assert f["observables/stress/value"].compression == want
            assert f["contacts/frame_000002/force_normal"].compression == want
    assert sizes[compression] < 0.8 * sizes["none"], sizes
    with pytest.raises(ValueError, match="compression: 'zip' is not one of"):
        H5MDWriter(
            tmp_path / "bad.h5",
            dimension=3,
            box_lo=LO,
            box_hi=HI,
            periodic=False,
            compression="zip",
        )


def test_h5md_append_skips_duplicates(tmp_path: Path) -> None:
    path = tmp_path / "run.h5"
    write_run(path, steps=(0, 100))
    rng = np.random.default_rng(7)
    frame = random_frame(rng, 40)
    with H5MDWriter(
        path,
        dimension=3,
        box_lo=LO,
        box_hi=HI,
        periodic=True,
        mode="a",
        scenario_text="ignored on append",
    ) as w:
        assert w.last_step == 100 and w.n_particles == 40
        assert not w.write_frame(100, 2.5e-4, frame)  # resume re-writes the last step
        assert not w.write_frame(50, 1.25e-4, frame)
        assert not w.write_observables(100, 2.5e-4, random_obs(rng, 2.5e-4))
        assert not w.write_contacts(100, 2.5e-4, random_contacts(rng, 3))
        assert w.write_frame(200, 5e-4, frame)
        assert w.write_observables(200, 5e-4, random_obs(rng, 5e-4))
        assert w.write_contacts(200, 5e-4, random_contacts(rng, 3))
    with h5py.File(path, "r") as f:
        assert f.attrs["scenario"] == "[run]\nsteps = 200\n"
        assert list(f["particles/all/box"].attrs["boundary"]) == ["periodic", "periodic", "none"]
        for name in ("position", "id"):
            np.testing.assert_array_equal(f[f"particles/all/{name}/step"][()], [0, 100, 200])
            assert f[f"particles/all/{name}/value"].shape[0] == 3
        np.testing.assert_array_equal(f["particles/all/position/value"][2], frame["position"])
        np.testing.assert_array_equal(f["observables/stress/step"][()], [0, 100, 200])
        assert max(f["contacts"]) == "frame_000002"
        assert f["contacts/frame_000002"].attrs["step"] == 200


def test_h5md_rejects_changing_particle_count(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    with H5MDWriter(tmp_path / "run.h5", dimension=3, box_lo=LO, box_hi=HI, periodic=False) as w:
        w.write_frame(0, 0.0, random_frame(rng, 10))
        bigger = random_frame(rng, 11)
        with pytest.raises(ValueError, match="N must stay constant"):
            w.write_frame(1, 1e-6, bigger)
        w.write_observables(0, 0.0, {"stress": np.eye(3), "contact_count": 4})
        with pytest.raises(ValueError, match="stress"):
            w.write_observables(1, 1e-6, {"kinetic_energy": 1.0, "stress": np.ones(3)})
        with pytest.raises(ValueError, match="contact_count"):
            w.write_observables(1, 1e-6, {"contact_count": 4.5})
        assert w.last_step == 0
    with h5py.File(tmp_path / "run.h5", "r") as f:
        assert "kinetic_energy" not in f["observables"]  # a refused record writes nothing
        assert f["particles/all/position/value"].shape == (1, 10, 3)
    with pytest.raises(ValueError, match="box_hi must exceed box_lo"):
        H5MDWriter(tmp_path / "bad.h5", dimension=3, box_lo=HI, box_hi=LO, periodic=True)


def test_h5md_readable_after_crash(tmp_path: Path) -> None:
    path = tmp_path / "crash.h5"
    script = textwrap.dedent(f"""
        import os, numpy as np
        from grainflow.io import H5MDWriter
        w = H5MDWriter({str(path)!r}, dimension=3, box_lo=[0, 0, 0], box_hi=[1, 1, 1],
                       periodic=True)
        for s in range(3):
            w.write_frame(s, s * 0.1, {{"position": np.full((5, 3), s / 10.0),
                                         "radius": np.ones(5)}})
            w.write_observables(s, s * 0.1, {{"kinetic_energy": float(s)}})
        w.write_contacts(2, 0.2, {{"i": np.arange(4), "overlap": np.ones(4)}})
        w.write_frame(3, 0.3, {{"position": np.full((5, 3), 0.3), "radius": np.ones(5)}})
        os._exit(3)  # no close, no flush at exit
    """)
    # the child imports grainflow the same way this process did
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, check=False)
    assert proc.returncode == 3, proc.stderr.decode()
    data = read_h5md(path, contacts=True)
    np.testing.assert_array_equal(data["step"], [0, 1, 2, 3])
    np.testing.assert_array_equal(data["position"][3], np.full((5, 3), 0.3))
    np.testing.assert_array_equal(data["observables"]["kinetic_energy"], [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(data["contacts"][0]["i"], np.arange(4))


def test_vtu_series_read_by_meshio(tmp_path: Path) -> None:
    meshio = pytest.importorskip("meshio")
    rng = np.random.default_rng(5)
    w = VTKSeriesWriter(tmp_path / "vtk")
    frames = []
    for k in range(3):
        frame = random_frame(rng, 25)
        frame["force"] = rng.normal(size=(25, 3))
        frame["coordination"] = rng.integers(0, 8, size=25)
        frames.append(frame)
        path = w.write(10 * k, 0.5 * k, frame)
        assert path == tmp_path / "vtk" / f"particles_{k:06d}.vtu"
        listed = read_pvd(tmp_path / "vtk" / "particles.pvd")
        assert [t for t, _ in listed] == [0.5 * i for i in range(k + 1)]
        assert [p.name for _, p in listed] == [f"particles_{i:06d}.vtu" for i in range(k + 1)]
    assert w.write(20, 1.0, frames[0]) is None  # a step already written is skipped
    for k, frame in enumerate(frames):
        mesh = meshio.read(tmp_path / "vtk" / f"particles_{k:06d}.vtu")
        np.testing.assert_array_equal(mesh.points, frame["position"])
        assert len(mesh.cells) == 1 and mesh.cells[0].type == "vertex"
        np.testing.assert_array_equal(mesh.cells[0].data.ravel(), np.arange(25))
        for name in ("radius", "id", "velocity", "angular_velocity", "force", "coordination"):
            np.testing.assert_array_equal(mesh.point_data[name], frame[name])
        ours = read_vtu(tmp_path / "vtk" / f"particles_{k:06d}.vtu")
        assert ours["step"] == 10 * k and ours["time"] == 0.5 * k
        np.testing.assert_array_equal(ours["points"], frame["position"])
        np.testing.assert_array_equal(ours["point_data"]["velocity"], frame["velocity"])
        assert ours["point_data"]["id"].dtype == np.int64


def test_vtu_append_and_2d(tmp_path: Path) -> None:
    meshio = pytest.importorskip("meshio")
    pos = np.array([[0.1, 0.2], [0.3, 0.4]])
    VTKSeriesWriter(tmp_path, prefix="disc").write(0, 0.0, {"position": pos, "radius": np.ones(2)})
    w = VTKSeriesWriter(tmp_path, prefix="disc", append=True)
    assert w.frames == 1
    assert w.write(0, 0.0, {"position": pos}) is None
    w.write(5, 0.25, {"position": pos, "stress": np.ones((2, 3, 3))})
    assert [p.name for _, p in read_pvd(w.pvd_path)] == ["disc_000000.vtu", "disc_000001.vtu"]
    mesh = meshio.read(tmp_path / "disc_000001.vtu")
    np.testing.assert_array_equal(mesh.points, np.column_stack([pos, np.zeros(2)]))
    assert mesh.point_data["stress"].shape == (2, 9)


def random_sphere_data(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    return {
        "ids": rng.permutation(np.arange(1, 3 * n + 1))[:n],  # sparse, shuffled ids
        "types": rng.integers(1, 4, size=n),
        "diameter": rng.uniform(0.9e-3, 1.1e-3, size=n),
        "density": rng.uniform(2000, 3000, size=n),
        "position": rng.uniform(LO, HI, size=(n, 3)),
        "box_lo": LO,
        "box_hi": HI,
    }


@pytest.mark.parametrize("suffix", ["data", "data.gz"])
def test_lammps_data_round_trip(tmp_path: Path, suffix: str) -> None:
    rng = np.random.default_rng(11)
    d = random_sphere_data(rng, 200)
    image = rng.integers(-2, 3, size=(200, 3))
    vel, omega = rng.normal(size=(200, 3)), rng.normal(size=(200, 3)) * 1e3
    path = tmp_path / f"bed.{suffix}"
    write_data(path, **d, image=image, velocity=vel, angular_velocity=omega, title="test bed")
    if suffix.endswith(".gz"):
        with gzip.open(path, "rt") as fh:
            assert fh.readline() == "test bed\n"
    back = read_data(path)
    assert back.natoms == 200 and back.has_velocities and back.title == "test bed"
    for name in ("ids", "types", "diameter", "density", "position", "box_lo", "box_hi"):
        np.testing.assert_array_equal(getattr(back, name), d[name])
    np.testing.assert_array_equal(back.image, image)
    np.testing.assert_array_equal(back.velocity, vel)
    np.testing.assert_array_equal(back.angular_velocity, omega)
    assert back.ids.dtype == np.int64 and back.image.dtype == np.int64

    write_data(path, **d)  # no image flags, no velocities
    back = read_data(path)
    assert not back.has_velocities
    np.testing.assert_array_equal(back.position, d["position"])
    assert not back.velocity.any() and not back.image.any()


def test_lammps_velocities_matched_by_id(tmp_path: Path) -> None:
    path = tmp_path / "small.data"
    path.write_text(
        textwrap.dedent("""\
        small test   # title with a hash
        3 atoms
        2 atom types
        0 0 0 xy xz yz
        -1.0 1.0 xlo xhi
        -1.0 1.0 ylo yhi
        0.0 2.0 zlo zhi

        Masses

        1 1.5
        2 2.5

        Atoms # sphere

        7 2 0.1 2500 0.5 0.5 0.5  # comment after a row
        3 1 0.2 2500 0.1 0.2 0.3 1 0 -1
        5 1 0.3 2500 -0.1 -0.2 0.3

        Velocities

        5 1 2 3 4 5 6
        7 7 8 9 10 11 12
        3 0 0 0 0 0 0
        """)
    )
    d = read_data(path)
    np.testing.assert_array_equal(d.ids, [7, 3, 5])
    np.testing.assert_array_equal(d.types, [2, 1, 1])
    np.testing.assert_array_equal(d.image, [[0, 0, 0], [1, 0, -1], [0, 0, 0]])
    np.testing.assert_array_equal(d.velocity, [[7, 8, 9], [0, 0, 0], [1, 2, 3]])
    np.testing.assert_array_equal(d.angular_velocity, [[10, 11, 12], [0, 0, 0], [4, 5, 6]])
    np.testing.assert_array_equal(d.box_lo, [-1, -1, 0])
    assert d.masses == {1: 1.5, 2: 2.5}


HEADER = "title\n2 atoms\n1 atom types\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\n"
GOOD = "Atoms # sphere\n\n1 1 0.1 1000 0.5 0.5 0.5\n2 1 0.1 1000 0.2 0.5 0.5\n"


@pytest.mark.parametrize(
    ("text", "line", "reason"),
    [
        (HEADER + GOOD.replace("0.2 0.5", "0.2 zz"), 11, "bad number"),
        (HEADER + GOOD.replace(" 0.2 0.5 0.5", " 0.2 0.5"), 11, "7 or 10 columns"),
        (HEADER + GOOD.replace("2 1 0.1", "1 1 0.1"), 11, "duplicate atom id 1"),
        (HEADER + GOOD.replace("2 1 0.1", "2 3 0.1"), 11, "atom type 3"),
        (
            HEADER + GOOD.splitlines(keepends=True)[0] + "\n1 1 0.1 1000 0.5 0.5 0.5\n",
            10,
            "1 of 2 lines",
        ),
        (HEADER.replace("0 1 zlo zhi", "0 1 zlo zhi\n0.5 0 0 xy xz yz") + GOOD, 7, "triclinic"),
        (HEADER.replace("0 1 ylo yhi", "1 0 ylo yhi") + GOOD, 5, "empty box"),
        (HEADER.replace("0 1 zlo zhi\n", "") + GOOD, 7, "box bounds for z"),
        (HEADER + GOOD.replace("# sphere", "# atomic"), 8, "atom style"),
        (HEADER + GOOD + "\nVelocities\n\n1 0 0 0 0 0 0\n9 0 0 0 0 0 0\n", 16, "unknown atom id 9"),
        (HEADER + GOOD + "\nBonds\n\n1 1 1 2\n", 13, "unsupported section"),
        (HEADER.replace("2 atoms", "2 atomz") + GOOD, 2, "unsupported header keyword"),
    ],
)
def test_lammps_malformed(tmp_path: Path, text: str, line: int, reason: str) -> None:
    path = tmp_path / "bad.data"
    path.write_text(text)
    with pytest.raises(ValueError, match=rf"bad\.data:{line}: .*{reason}"):
        read_data(path)


def test_lammps_good_minimal(tmp_path: Path) -> None:
    path = tmp_path / "ok.data"
    path.write_text(HEADER + GOOD)
    d = read_data(path)
    assert d.natoms == 2 and not d.has_velocities
    np.testing.assert_allclose(d.mass, 1000 * np.pi / 6 * 0.1**3)


@pytest.mark.skipif(not BENCH_DATA.exists(), reason="shared benchmark data not present")
def test_lammps_reads_benchmark_bed() -> None:
    d = read_data(BENCH_DATA)
    assert d.natoms == 80000 and len(np.unique(d.ids)) == 80000
    assert d.diameter.min() >= 0.9e-3 and d.diameter.max() <= 1.1e-3
    np.testing.assert_allclose(d.box_hi - d.box_lo, [0.048, 0.048, 0.07])
    assert np.all(d.position >= d.box_lo) and np.all(d.position <= d.box_hi)
    assert d.has_velocities and d.velocity.shape == (80000, 3)
    np.testing.assert_allclose(d.density, 2500, rtol=1e-12)


def test_text_rows_read_back_bit_for_bit_and_refuse_bad_columns() -> None:
    """The compiled row formatter behind the LAMMPS writers: every float reads back to
    the same bits (shortest form; tiny, huge, negative zero and non-finite values
    included), integers as written, one line per row; bad columns are refused."""
    from grainflow._core import format_rows

    rng = np.random.default_rng(5)
    x = rng.normal(size=5000) * 10.0 ** rng.integers(-30, 30, size=5000)
    x[:6] = [1e-5, 1e16, -0.0, 0.1 + 0.2, 5e-324, 1.7976931348623157e308]
    ids = rng.integers(-(2**62), 2**62, size=5000)
    text = bytes(format_rows([ids, x])).decode()
    lines = text.splitlines()
    assert len(lines) == 5000 and text.endswith("\n")
    back_ids = np.array([int(ln.split(" ")[0]) for ln in lines])
    back_x = np.array([float(ln.split(" ")[1]) for ln in lines])
    np.testing.assert_array_equal(back_ids, ids)
    assert back_x.view(np.int64).tolist() == x.view(np.int64).tolist()
    assert bytes(format_rows([np.array([np.nan, np.inf, -np.inf])])) == b"nan\ninf\n-inf\n"
    with pytest.raises(ValueError, match="length"):
        format_rows([np.arange(3), np.zeros(2)])
    with pytest.raises(ValueError, match=r"columns\[0\]"):
        format_rows([np.zeros((2, 2))])


def test_lammps_dump_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(13)
    path = tmp_path / "traj.dump"
    frames = []
    for k, step in enumerate((0, 1000)):
        d = random_sphere_data(rng, 30)
        vel = rng.normal(size=(30, 3))
        write_dump(
            path,
            step,
            d["ids"],
            d["types"],
            d["position"],
            vel,
            d["diameter"] / 2,
            LO,
            HI,
            append=k > 0,
            periodic=(True, True, False),
        )
        frames.append((d, vel))
    back = read_dump(path)
    assert [f.step for f in back] == [0, 1000]
    for f, (d, vel) in zip(back, frames, strict=True):
        assert f.boundary == ("pp", "pp", "ff")
        np.testing.assert_array_equal(f.box_lo, LO)
        np.testing.assert_array_equal(f.box_hi, HI)
        np.testing.assert_array_equal(f.ids, d["ids"])
        np.testing.assert_array_equal(f.types, d["types"])
        np.testing.assert_array_equal(f.position, d["position"])
        np.testing.assert_array_equal(f.velocity, vel)
        np.testing.assert_array_equal(f.radius, d["diameter"] / 2)
    write_dump(path, 5, [1], [1], [[0, 0, 0]], [[0, 0, 0]], [0.5], LO, HI, append=False)
    assert [f.step for f in read_dump(path)] == [5]
    path.write_text(path.read_text().replace("0.5\n", ""))  # truncate the last atom line
    with pytest.raises(ValueError, match=r"traj\.dump:\d+: atom line has 8 columns"):
        read_dump(path)
