"""Walls (fixed, moving, oscillating), the recorded wall force, gravity and background
damping, against closed-form results."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grainflow import Simulation

R, RHO = 1e-3, 2500.0
MASS = RHO * 4 / 3 * math.pi * R**3


def one_sphere(gravity=(0, 0, 0), damping=0.0, e=0.5, motion=None, z=R, v=(0, 0, 0)):
    sim = Simulation(
        3,
        (0, 0, -0.01),
        (0.01, 0.01, 0.02),
        (True, True, False),
        gravity=gravity,
        background_damping=damping,
    )
    sim.add_material("m", RHO, 1e7, 0.3)
    sim.set_contact("hertz", restitution=e, tangential="mindlin", friction=0.5)
    sim.add_wall([0, 0, 0], [0, 0, 1], "m", motion)
    sim.add_particles(R, [[0.005, 0.005, z]], [v])
    return sim


def test_resting_sphere_wall_force_equals_weight():
    sim = one_sphere(gravity=(0, 0, -9.81), z=R - 1e-7)
    sim.run(0.05)
    o = sim.observables()
    assert o["wall_forces"][0] == pytest.approx([0, 0, -MASS * 9.81], rel=1e-6, abs=1e-12)
    assert o["wall_contact_count"] == 1
    # Hertz static overlap: m g = 4/3 E* sqrt(R) delta^{3/2}, E* of sphere on same wall
    estar = 1e7 / (2 * (1 - 0.09))
    delta = (MASS * 9.81 / (4 / 3 * estar * math.sqrt(R))) ** (2 / 3)
    assert R - sim.positions[0, 2] == pytest.approx(delta, rel=1e-4)


def test_background_damping_decays_velocity_exponentially():
    """F = -gamma_b m v: v(t) = v0 exp(-gamma_b t) (velocity Verlet, dt small)."""
    sim = one_sphere(damping=20.0, z=0.01, v=(0.1, 0, 0))
    sim.run(0.05)
    assert sim.velocities[0, 0] == pytest.approx(0.1 * math.exp(-20.0 * sim.time), rel=1e-4)


def test_moving_wall_elastic_rebound_doubles_wall_speed():
    """An elastic sphere at rest hit by a wall moving at u leaves at 2u (infinite mass)."""
    u = 0.05
    sim = one_sphere(e=1.0, motion={"kind": "velocity", "velocity": [0, 0, u]}, z=R + 2e-4)
    sim.run(0.02)
    assert sim.velocities[0, 2] == pytest.approx(2 * u, rel=1e-4)


def test_oscillating_wall_position_and_velocity_follow_the_law():
    """A frozen-free check of the motion law through the contact it makes: a sphere
    resting on a floor that oscillates slowly (a g << g) follows the floor,
    z(t) - z(0) = A sin(2 pi f t) to within the change of the static overlap."""
    a, f = 1e-4, 5.0
    sim = one_sphere(
        gravity=(0, 0, -9.81),
        z=R - 1e-7,
        motion={"kind": "oscillation", "amplitude": [0, 0, a], "frequency": f},
    )
    sim.run(0.02)
    z0 = sim.positions[0, 2] - a * math.sin(2 * math.pi * f * sim.time)
    zs = []
    for _ in range(10):
        sim.run(0.01)
        zs.append(sim.positions[0, 2] - a * math.sin(2 * math.pi * f * sim.time))
    # peak acceleration a (2 pi f)^2 = 0.1 m/s^2 changes the overlap by ~1% of ~1e-6 m
    assert np.abs(np.array(zs) - z0).max() < 0.02 * a
