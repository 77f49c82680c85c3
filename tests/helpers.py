"""Shared helpers of the physics tests: two-body collisions measured step by step, and
the bench's contact law.

The stepping logic lives in :mod:`grainflow.verify` (``grainflow verify`` uses it too).
"""

from __future__ import annotations

from grainflow import Simulation
from grainflow.verify import measure_collision

__all__ = ["bench_law", "measure_collision"]


def bench_law(sim: Simulation) -> None:
    """Material "bead" and the contact law of the 80k bench (bench/settled80k.toml:
    LAMMPS gran/hertz/history's numbers, Hertz with Mindlin history, friction 0.5)."""
    sim.add_material("bead", 2500.0, 1e8, 0.3)
    sim.set_contact(
        "hertz",
        stiffness=7.3e7,
        damping=2e5,
        tangential="mindlin",
        tangential_stiffness=2.1e7,
        tangential_damping=1e5,
        friction=0.5,
    )
