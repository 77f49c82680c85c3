"""issue 4: the compact pair layout (``[neighbor] compact``, ``compact_pairs``).

Pairs within a block of 2048 neighbouring slots keep no force slot: the pair pass adds
their force to the partner's sums itself. These tests hold it to the full layout: the
same motion up to the order of the force sums, less memory, observers that agree, and a
restart that continues bit for bit in the same layout.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from grainflow import ScenarioError, Simulation
from grainflow.scenario import parse_scenario
from helpers import bench_law

ROOT = Path(__file__).resolve().parents[1]

D = 1e-3  # particle diameter (m)


def bed(compact: bool, threads: int = 1) -> Simulation:
    """A dense simple cubic stack (16 x 16 x 10 at 0.99 d, 2560 particles: a block of
    2048 rows and one of 512) on a floor, periodic in x and y, with gravity and the
    bench's Hertz + Mindlin law, shaken by random velocities."""
    a, side, layers = 0.99 * D, 16, 10
    sim = Simulation(
        3,
        (0, 0, 0),
        (side * a, side * a, layers * a + 0.01),
        (True, True, False),
        gravity=(0, 0, -9.81),
        dt=2.5e-6,
        skin=2e-4,
        threads=threads,
        compact_pairs=compact,
    )
    bench_law(sim)
    sim.add_wall([0, 0, 0], [0, 0, 1], "bead")
    g = (np.indices((side, side, layers)).reshape(3, -1).T + 0.5) * a
    v = np.random.default_rng(3).uniform(-0.05, 0.05, g.shape)
    sim.add_particles(0.5 * D, g, v)
    return sim


def test_compact_layout_moves_the_bed_as_the_full_one_with_less_memory() -> None:
    full, compact = bed(False), bed(True)
    full.run_steps(200)
    compact.run_steps(200)
    ef, ec = full.engine, compact.engine
    assert ec.memory_bytes < 0.9 * ef.memory_bytes, (ec.memory_bytes, ef.memory_bytes)
    # the same motion: 200 steps of a shaken dense bed leave the two layouts, whose force
    # sums differ in order only, within 1e-12 of a diameter
    dx = np.abs(ef.array("position") - ec.array("position")).max()
    assert dx < 1e-12 * D, dx
    assert np.abs(ef.array("velocity")).max() > 1e-3
    # the observers: contacts and stress agree (the slotless pairs' forces are
    # evaluated again at the current state)
    of, oc = full.observables(), compact.observables()
    assert of["contact_count"] == oc["contact_count"] > 5000
    assert abs(of["pressure"] - oc["pressure"]) < 1e-5 * abs(of["pressure"])
    cf, cc = full.contacts(), compact.contacts()
    np.testing.assert_array_equal(cf["i"], cc["i"])
    scale = np.abs(cf["force_normal"]).max()
    assert np.abs(cf["force_normal"] - cc["force_normal"]).max() < 1e-4 * scale


def test_compact_layout_restarts_bit_for_bit_on_any_thread_count(tmp_path: Path) -> None:
    ref = bed(True)
    ref.run_steps(120)
    sim = bed(True, threads=2)
    sim.run_steps(60)
    sim.save_checkpoint(tmp_path / "c.h5")
    back, _ = Simulation.load_checkpoint(tmp_path / "c.h5", threads=1)
    assert back.engine_config()["compact_pairs"] is True
    back.run_steps(60)
    for name in ("position", "velocity", "angular_velocity"):
        assert ref.engine.array(name).tobytes() == back.engine.array(name).tobytes(), name


@pytest.mark.parametrize("threads", [1, 2])
def test_streamed_row_sums_give_the_same_bits(threads: int) -> None:
    """The lane pass of the compact layout can write its row sums with streaming stores
    (the engine takes them on large beds: ``stream_sums`` None); forced on or off here,
    the bed moves bit for bit alike."""
    runs = []
    for stream in (False, True):
        sim = bed(True, threads)
        sim.prepare()
        sim.engine.stream_sums = stream
        assert sim.engine.stream_sums is stream
        sim.run_steps(150)
        runs.append({k: sim.engine.array(k).tobytes() for k in ("position", "velocity", "force")})
    assert runs[0] == runs[1]


def test_compact_layout_in_2d() -> None:
    """Discs: a 60 x 40 stack (2400, two blocks) on a floor, periodic in x, shaken."""
    runs = []
    for compact in (False, True):
        a = 0.99 * D
        sim = Simulation(
            2, (0, 0), (60 * a, 40 * a + 0.01), (True, False), gravity=(0, -9.81), dt=2.5e-6,
            skin=2e-4, compact_pairs=compact,
        )  # fmt: skip
        sim.add_material("disc", 2500.0, 1e8, 0.3)
        sim.set_contact("hertz", tangential="mindlin", friction=0.5, restitution=0.7)
        sim.add_wall([0, 0], [0, 1], "disc")
        g = (np.indices((60, 40)).reshape(2, -1).T + 0.5) * a
        v = np.random.default_rng(5).uniform(-0.05, 0.05, g.shape)
        sim.add_particles(0.5 * D, g, v)
        sim.run_steps(300)
        runs.append(sim)
    full, compact = (s.engine for s in runs)
    assert compact.memory_bytes < 0.9 * full.memory_bytes
    dx = np.abs(full.array("position") - compact.array("position")).max()
    assert dx < 1e-12 * D, dx
    of, oc = runs[0].observables(), runs[1].observables()
    assert of["contact_count"] == oc["contact_count"] > 3000
    # the slotless pairs' forces are evaluated again at the end of the step, not at its
    # half kick: with this strong damping (restitution 0.7) the pressure moves by 1.6e-4
    assert abs(of["pressure"] - oc["pressure"]) < 1e-3 * abs(of["pressure"])
    np.testing.assert_allclose(of["wall_forces"], oc["wall_forces"], rtol=1e-12)


def test_scenario_key_and_its_bad_value() -> None:
    example = (ROOT / "examples" / "two_spheres.toml").read_text()
    assert parse_scenario(example).sim.engine_config()["compact_pairs"] is None
    for value in (True, False):
        text = f"[neighbor]\ncompact = {str(value).lower()}\n\n[gravity]"
        sc = parse_scenario(example.replace("[gravity]", text, 1))
        assert sc.sim.engine_config()["compact_pairs"] is value
    with pytest.raises(ScenarioError) as info:
        parse_scenario(example.replace("[gravity]", '[neighbor]\ncompact = "yes"\n\n[gravity]', 1))
    assert info.value.key == "neighbor.compact"
    assert "true or false" in str(info.value)
