"""issue 4: pruned neighbour lists (``[neighbor] prune``, ``prune_lists``).

A list build keeps its candidates (the pairs within the skin); between builds the list
that the pair pass scans is drawn again from them with a tenth of the skin, where that
pays. A dropped pair is apart by more than the inner skin, so it has no force and no
history to lose: the run must give the same bits with pruning on and off.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from grainflow import ScenarioError, Simulation
from grainflow.scenario import parse_scenario
from helpers import bench_law

ROOT = Path(__file__).resolve().parents[1]


def gas(prune: bool, threads: int = 1) -> Simulation:
    """1728 polydisperse spheres (R 0.4 to 0.6 mm) on a jittered 12^3 lattice of 1.5 mm
    (no overlaps, volume fraction 0.17) in a periodic box, random velocities of 0.1
    m/s, the bench's Hertz + Mindlin law and a wide skin: most listed pairs are apart,
    so prunes pay."""
    rng = np.random.default_rng(5)
    side, cells, a = 0.018, 12, 1.5e-3
    pts = (np.indices((cells,) * 3).reshape(3, -1).T + 0.5) * a
    pts += rng.uniform(-0.08e-3, 0.08e-3, pts.shape)
    n = len(pts)
    radii = rng.uniform(0.4e-3, 0.6e-3, n)
    sim = Simulation(
        3,
        (0, 0, 0),
        (side, side, side),
        (True, True, True),
        dt=2e-6,
        skin=4e-4,
        threads=threads,
        prune_lists=prune,
    )
    bench_law(sim)
    sim.add_particles(radii, pts, rng.normal(0.0, 0.1, (n, 3)))
    return sim


def test_pruned_and_unpruned_lists_give_the_same_bits() -> None:
    on, off = gas(True), gas(False, threads=2)
    on.run_steps(2400)
    off.run_steps(2400)
    assert on.engine.prune_lists and not off.engine.prune_lists
    # prunes happened, and the pruned list scans fewer pairs than the candidates
    assert on.engine.prunes > 10 and off.engine.prunes == 0
    assert on.engine.list_pairs < 0.5 * off.engine.list_pairs
    assert on.observables()["contact_count"] > 10
    for key in ("position", "velocity", "angular_velocity"):
        np.testing.assert_array_equal(on.array(key), off.array(key))
    # the candidates are kept only where the list is pruned
    assert on.engine.memory_breakdown()["nlist.outer_j"] > 0
    assert off.engine.memory_breakdown()["nlist.outer_j"] == 0


def test_prune_setting_survives_a_checkpoint(tmp_path: Path) -> None:
    sim = gas(False)
    sim.run_steps(50)
    sim.save_checkpoint(tmp_path / "c.h5")
    back, _ = Simulation.load_checkpoint(tmp_path / "c.h5")
    assert back.prune_lists is False
    assert not back.engine.prune_lists


def test_scenario_key_and_its_bad_value() -> None:
    example = (ROOT / "examples" / "two_spheres.toml").read_text()
    assert parse_scenario(example).sim.prune_lists is True
    for value in (True, False):
        text = f"[neighbor]\nprune = {str(value).lower()}\n\n[gravity]"
        sc = parse_scenario(example.replace("[gravity]", text, 1))
        assert sc.sim.prune_lists is value
        assert sc.sim.engine.prune_lists is value
    with pytest.raises(ScenarioError) as info:
        parse_scenario(example.replace("[gravity]", "[neighbor]\nprune = 1\n\n[gravity]", 1))
    assert info.value.key == "neighbor.prune"
    assert "true or false" in str(info.value)
