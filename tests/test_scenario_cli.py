"""Scenarios, the command line and bad input: every error names key, value and reason."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from grainflow import ScenarioError, Simulation
from grainflow.cli import main
from grainflow.io import read_pvd, read_vtu
from grainflow.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = (ROOT / "examples" / "two_spheres.toml").read_text()


def test_issue_example_runs_and_conserves_momentum(tmp_path):
    """The issue's scenario, as written: a head-on Hertz collision with e = 0.8."""
    assert (
        main(
            [
                "run",
                str(ROOT / "examples" / "two_spheres.toml"),
                "--out",
                str(tmp_path),
                "--no-progress",
            ]
        )
        == 0
    )
    with h5py.File(tmp_path / "run.h5", "r") as f:
        for name in ("position", "velocity", "angular_velocity", "radius", "id"):
            for part in ("step", "time", "value"):
                assert f"particles/all/{name}/{part}" in f
        for name in (
            "time",
            "kinetic_energy",
            "rotational_energy",
            "elastic_energy",
            "energy_ratio",
            "contact_count",
            "coordination_number",
            "pressure",
            "stress",
        ):
            assert f"observables/{name}/value" in f, name
        assert "wall_force_0" in f["observables"]
        assert "two glass spheres" in f.attrs["scenario"]
        v = f["particles/all/velocity/value"][()]
        m = f["observables/contact_count/value"][()]
        assert len(f["contacts"]) == len(m)
    assert v.shape[1:] == (2, 3)
    # the spheres met and came apart: contacts seen, then relative speed 0.8 * 0.2
    assert m.max() == 1 and m[-1] == 0
    assert (v[-1, 0, 0] - v[-1, 1, 0]) == pytest.approx(-0.8 * -0.2 * -1, rel=0.02)
    np.testing.assert_allclose(v[-1].sum(axis=0), 0.0, atol=1e-15)
    assert (tmp_path / "energy.png").stat().st_size > 1000
    assert (tmp_path / "checkpoint.h5").exists()


def test_resume_continues_the_run(tmp_path):
    text = EXAMPLE.replace("duration = 0.01", "duration = 0.002")
    sc = tmp_path / "s.toml"
    sc.write_text(text)
    assert main(["run", str(sc), "--out", str(tmp_path / "a"), "--no-progress"]) == 0
    # extend the run: the checkpoint says where it ends; rewrite its duration
    from grainflow.runner import resume

    sim, extra = Simulation.load_checkpoint(tmp_path / "a" / "checkpoint.h5")
    extra["duration"] = 0.004
    sim.save_checkpoint(tmp_path / "a" / "checkpoint.h5", extra)
    summary = resume(tmp_path / "a" / "checkpoint.h5", progress=False)
    assert summary.simulated_time == pytest.approx(0.004, rel=1e-3)
    with h5py.File(tmp_path / "a" / "run.h5", "r") as f:
        t = f["observables/kinetic_energy/time"][()]
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(0.004, rel=1e-3)


def test_vtk_series_reads_back(tmp_path):
    sc = tmp_path / "s.toml"
    sc.write_text(
        EXAMPLE.replace("vtk = false", "vtk = true").replace("duration = 0.01", "duration = 5e-5")
    )
    assert main(["run", str(sc), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    frames = read_pvd(tmp_path / "o" / "vtk" / "particles.pvd")
    assert len(frames) == 6
    last = read_vtu(frames[-1][1])
    assert last["points"].shape == (2, 3)
    assert last["point_data"]["radius"] == pytest.approx([0.0005, 0.0005])


@pytest.mark.parametrize(
    ("edit", "key", "reason"),
    [
        (
            ("radius = [0.0005, 0.0005]", "radius = [-0.0005, 0.0005]"),
            "particles[0].radius[0]",
            "positive",
        ),
        (("density = 2500.0", "density = 0.0"), "materials[0].density", "positive"),
        (
            ("[0.006, 0.005, 0.005]]", "[0.016, 0.005, 0.005]]"),
            "particles[0].position[1][0]",
            "outside the non-periodic box",
        ),
        (("[0.006, 0.005, 0.005]]", "[0.0045, 0.005, 0.005]]"), "particles", "overlap"),
        (("seed = 1", "seed = 1\ncolour = 3"), "colour", "unknown key"),
        (("friction = 0.5", "friction = 0.5\nfrction = 1"), "contact.frction", "unknown key"),
        (('dt = "auto"', "dt = 1e-3"), "dt", "too large"),
        (
            ("youngs_modulus = 1.0e8", "youngs_modulus = nan"),
            "materials[0].youngs_modulus",
            "finite",
        ),
        (
            ("velocity = [[0.1, 0.0, 0.0]", "velocity = [[inf, 0.0, 0.0]"),
            "particles[0].velocity[0][0]",
            "finite",
        ),
        (('normal = "hertz"', 'normal = "hooke"'), "contact.normal", "one of"),
        (("vtk = false", 'vtk = false\ncompression = "zip"'), "output.compression", "one of"),
        (
            ('material = "glass"\nradius', 'material = "steel"\nradius'),
            "particles[0].material",
            "no such material",
        ),
    ],
)
def test_bad_input_clear_error(edit, key, reason):
    text = EXAMPLE.replace(*edit, 1)
    assert text != EXAMPLE
    with pytest.raises(ScenarioError) as info:
        sc = parse_scenario(text)
        sc.sim.prepare()
    assert info.value.key == key, str(info.value)
    assert reason in str(info.value)


def test_cli_bad_input_exit_code_2_one_line(tmp_path):
    sc = tmp_path / "bad.toml"
    sc.write_text(EXAMPLE.replace("density = 2500.0", "density = -1.0"))
    p = subprocess.run(
        [sys.executable, "-m", "grainflow.cli", "run", str(sc), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "materials[0].density = -1.0: must be positive" in lines[0]


def test_random_placement_and_lattice_do_not_overlap():
    sim = Simulation(3, (0, 0, 0), (0.01, 0.01, 0.01), (True, False, False), seed=4)
    sim.add_material("m", 2500, 1e7, 0.3)
    sim.add_wall([0, 0, 0], [0, 0, 1], "m")
    sim.add_random(400, (2e-4, 6e-4))
    x, r = sim.positions, sim.radii
    d = x[:, None, :] - x[None, :, :]
    d[..., 0] -= 0.01 * np.round(d[..., 0] / 0.01)
    dist = np.linalg.norm(d, axis=-1) + np.eye(len(r)) * 1
    assert (dist >= r[:, None] + r[None, :]).all()
    assert (x[:, 2] >= r).all()
    assert r.min() >= 2e-4 and r.max() <= 6e-4


def test_lattice_fills_region():
    sim = Simulation(2, (0, 0), (0.01, 0.01))
    sim.add_material("m", 2500, 1e7, 0.3)
    n = sim.add_lattice(2.5e-4, (0, 0), (0.005, 0.0025))
    assert n == 10 * 5
    x = sim.positions
    assert x[:, 0].min() == pytest.approx(2.5e-4) and x[:, 2].max() == 0.0


def test_lammps_data_round_trip_into_simulation(tmp_path):
    from grainflow.io import read_data, write_data

    rng = np.random.default_rng(2)
    pos = (np.indices((4, 4, 2)).reshape(3, -1).T + 0.5) * 1.2e-3
    n = len(pos)
    write_data(
        tmp_path / "s.data",
        ids=np.arange(1, n + 1) * 3,
        types=np.ones(n, int),
        diameter=rng.uniform(0.9e-3, 1.1e-3, n),
        density=np.full(n, 2500.0),
        position=pos,
        box_lo=[0, 0, 0],
        box_hi=[4.8e-3, 4.8e-3, 5e-3],
    )
    sim = Simulation(3, (0, 0, 0), (4.8e-3, 4.8e-3, 5e-3), (True, True, False))
    sim.add_material("m", 2500, 1e7, 0.3)
    sim.add_lammps_data(tmp_path / "s.data")
    d = read_data(tmp_path / "s.data")
    np.testing.assert_array_equal(sim.ids, np.sort(d.ids))
    np.testing.assert_array_equal(sim.positions, d.position[np.argsort(d.ids)])
    m = 2500 * np.pi / 6 * d.diameter**3
    np.testing.assert_allclose(sim.array("mass"), m[np.argsort(d.ids)], rtol=1e-14)


def test_lammps_dump_output(tmp_path):
    from grainflow.io import read_dump

    sc = tmp_path / "s.toml"
    sc.write_text(
        EXAMPLE.replace("vtk = false", "vtk = false\nlammps_dump = true").replace(
            "duration = 0.01", "duration = 5e-5"
        )
    )
    assert main(["run", str(sc), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    frames = read_dump(tmp_path / "o" / "particles.dump")
    assert len(frames) == 6
    assert frames[-1].position.shape == (2, 3)


def test_compressed_run_file(tmp_path):
    """``[output] compression = "gzip"`` writes run.h5 with gzip (and shuffle) on the
    particle values and observables; the frames read back as the frames of an
    uncompressed run of the same scenario."""
    import h5py

    from grainflow.io import read_h5md

    runs = {}
    for comp in ("none", "gzip"):
        sc = tmp_path / f"{comp}.toml"
        sc.write_text(
            EXAMPLE.replace("vtk = false", f'vtk = false\ncompression = "{comp}"').replace(
                "duration = 0.01", "duration = 5e-5"
            )
        )
        out = tmp_path / comp
        assert main(["run", str(sc), "--out", str(out), "--no-progress"]) == 0
        runs[comp] = read_h5md(out / "run.h5", contacts=True)
        with h5py.File(out / "run.h5") as f:
            # (this scenario's two spheres never touch: contact snapshots with
            # contacts are checked in test_io)
            ds = [f["particles/all/position/value"], f["observables/kinetic_energy/value"]]
            want = None if comp == "none" else "gzip"
            assert all(d.compression == want for d in ds), [d.compression for d in ds]
            assert all(d.shuffle == (comp != "none") for d in ds)
    a, b = runs["none"], runs["gzip"]
    for k in ("position", "velocity", "id"):
        np.testing.assert_array_equal(a[k], b[k])
    np.testing.assert_array_equal(
        a["observables"]["kinetic_energy"], b["observables"]["kinetic_energy"]
    )


def test_particles_added_after_a_run_keep_dt_and_contact_history():
    """Adding particles later must not reset the clock nor the tangential springs."""
    sim = Simulation(3, (0, 0, 0), (0.02, 0.02, 0.02), (True, True, False), gravity=(0, 0, -9.81))
    sim.add_material("m", 2500.0, 1e7, 0.3)
    sim.set_contact("hertz", tangential="mindlin", friction=0.5, restitution=0.5)
    sim.add_wall([0, 0, 0], [0, 0, 1], "m")
    sim.add_lattice(5e-4, (0, 0, 0), (0.01, 0.01, 0.0011), spacing=9.9e-4)
    sim.run(0.01)
    dt, t = sim.dt, sim.time
    hist_before = np.abs(sim.engine.contacts()["force_tangential"]).sum()
    sim.add_particles(5e-4, [[0.015, 0.015, 0.01]])
    sim.prepare()
    assert sim.dt == dt and sim.time == t
    assert np.abs(sim.engine.contacts()["force_tangential"]).sum() == pytest.approx(
        hist_before, rel=1e-6
    )


def test_failed_run_leaves_readable_files_and_checkpoints(tmp_path, monkeypatch):
    """A run that blows up mid-way keeps run.h5 readable and leaves the last good
    checkpoint plus the failed state; the CLI exits with code 1 and one line."""
    from grainflow.runner import run_scenario
    from grainflow.scenario import load

    sc = tmp_path / "s.toml"
    sc.write_text(
        EXAMPLE.replace("duration = 0.01", "duration = 2e-4").replace(
            "vtk = false", "vtk = false\ncheckpoint_every = 2"
        )
    )
    scenario = load(sc)
    engine = scenario.sim.engine
    calls = {"n": 0}
    real = engine.run_steps

    class Wrapped:
        def __getattr__(self, name):
            return getattr(engine, name)

        def run_steps(self, n):
            calls["n"] += 1
            if calls["n"] == 5:
                raise FloatingPointError("non-finite position or velocity of particle id 0")
            return real(n)

    scenario.sim._engine = Wrapped()
    with pytest.raises(FloatingPointError):
        run_scenario(scenario, tmp_path / "o", progress=False)
    with h5py.File(tmp_path / "o" / "run.h5", "r") as f:
        assert len(f["observables/kinetic_energy/time"]) == 5  # frame 0 + 4 frames
    good, _ = Simulation.load_checkpoint(tmp_path / "o" / "checkpoint.h5")
    failed, _ = Simulation.load_checkpoint(tmp_path / "o" / "failed_checkpoint.h5")
    assert good.step <= failed.step


def test_state_written_as_lammps_data_reads_back_exactly(tmp_path):
    sim = Simulation(3, (0, 0, 0), (0.01, 0.01, 0.01), (True, True, False), seed=3)
    sim.add_material("m", 2500.0, 1e7, 0.3)
    sim.add_random(50, (2e-4, 4e-4), velocity=[0.01, 0.0, 0.0])
    sim.run_steps(50)
    sim.write_lammps_data(tmp_path / "state.data")
    back = Simulation(3, (0, 0, 0), (0.01, 0.01, 0.01), (True, True, False))
    back.add_material("m", 2500.0, 1e7, 0.3)
    back.add_lammps_data(tmp_path / "state.data")
    for k in ("id", "position", "velocity", "angular_velocity", "radius", "mass"):
        np.testing.assert_array_equal(sim.array(k), back.array(k), err_msg=k)


def test_run_calls_back_at_each_multiple_of_every_and_at_the_end():
    """Frames fall on the step nearest each multiple of ``every`` (not on multiples of a
    rounded step count, which drift), plus the end; a multiple within half an interval
    of the end is the end."""
    sim = Simulation(3, (0, 0, 0), (0.01, 0.01, 0.01), (True, True, True), dt=1e-6)
    sim.add_material("m", 2500.0, 1e8, 0.3)
    sim.set_contact("hertz", restitution=0.8)
    sim.add_particles(5e-4, [[0.002, 0.005, 0.005], [0.008, 0.005, 0.005]])
    steps: list[int] = []

    def cb(s: Simulation) -> None:
        steps.append(s.step)

    # every = 19.4 steps: rounding it to 19 would give a 6th frame at step 95 and a
    # 7th at 97
    sim.run(97e-6, every=19.44e-6, callback=cb)
    assert steps == [19, 39, 58, 78, 97]
    steps.clear()
    sim.run(107e-6, every=19.44e-6, callback=cb)
    assert [s - 97 for s in steps] == [19, 39, 58, 78, 97, 107]
