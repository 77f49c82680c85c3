"""Two-body collisions against theory: linear spring-dashpot and Hertz.

Linear law (seed 000/004): contact time t_c = pi / sqrt(k/m* - eta^2), eta = c/(2 m*),
restitution e = exp(-eta t_c); tolerance 1e-3 relative.
Hertz (Johnson, Contact Mechanics, sec. 11.1): F = 4/3 E* sqrt(R*) delta^{3/2},
delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^{2/5}, F_max = 4/3 E* sqrt(R*) delta_max^{3/2},
t_c = 2.9432 delta_max / v with v the approach speed; tolerance 1%.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grainflow import Simulation
from helpers import measure_collision

RHO, R = 2700.0, 2.5e-3
K, C = 206221.61, 0.608  # seed 004, two glass spheres


def sphere_mass(r: float, rho: float = RHO) -> float:
    return rho * 4.0 / 3.0 * math.pi * r**3


def linear_theory(k: float, c: float, ms: float) -> tuple[float, float]:
    eta = c / (2 * ms)
    tc = math.pi / math.sqrt(k / ms - eta**2)
    return tc, math.exp(-eta * tc)


def two_spheres(dt: float, v: float = 0.1, **contact) -> Simulation:
    sim = Simulation(3, (0, 0, 0), (0.02, 0.01, 0.01), dt=dt)
    sim.add_material("glass", RHO, 1e8, 0.3)
    sim.set_contact(**contact)
    gap = 1e-5
    sim.add_particles(
        R, [[0.007, 0.005, 0.005], [0.007 + 2 * R + gap, 0.005, 0.005]], [[v, 0, 0], [-v, 0, 0]]
    )
    return sim


def test_linear_head_on_contact_time_and_restitution_seed004():
    ms = sphere_mass(R) / 2
    tc, e = linear_theory(K, C, ms)
    sim = two_spheres(tc / 2000, normal="linear", stiffness=K, damping=C)
    res = measure_collision(sim)
    assert res["contact_time"] == pytest.approx(tc, rel=1e-3)
    assert -res["v_after"] / res["v_before"] == pytest.approx(e, rel=1e-3)
    # seed 004 states these numbers give e = 0.80
    assert e == pytest.approx(0.80, abs=2e-3)


@pytest.mark.parametrize("e_target", [0.3, 0.8, 0.95])
def test_linear_restitution_mapping_exact(e_target: float):
    ms = sphere_mass(R) / 2
    eta_hat = -math.log(e_target) / math.sqrt(math.pi**2 + math.log(e_target) ** 2)
    c = 2 * eta_hat * math.sqrt(K * ms)
    tc, e = linear_theory(K, c, ms)
    assert e == pytest.approx(e_target, rel=1e-12)
    sim = two_spheres(tc / 5000, normal="linear", stiffness=K, restitution=e_target)
    res = measure_collision(sim)
    assert res["contact_time"] == pytest.approx(tc, rel=1e-3)
    assert -res["v_after"] / res["v_before"] == pytest.approx(e_target, rel=1e-3)


def hertz_theory(estar: float, rstar: float, mstar: float, v: float) -> tuple[float, float, float]:
    dmax = (15 * mstar * v**2 / (16 * estar * math.sqrt(rstar))) ** 0.4
    fmax = 4 / 3 * estar * math.sqrt(rstar) * dmax**1.5
    return 2.9432 * dmax / v, dmax, fmax


def test_hertz_particle_particle_elastic():
    E, nu, v = 1e8, 0.3, 0.1
    estar = 1 / (2 * (1 - nu**2) / E)
    tc, dmax, fmax = hertz_theory(estar, R / 2, sphere_mass(R) / 2, 2 * v)
    sim = two_spheres(tc / 2000, v=v, normal="hertz")
    res = measure_collision(sim)
    assert res["contact_time"] == pytest.approx(tc, rel=1e-2)
    assert res["max_overlap"] == pytest.approx(dmax, rel=1e-2)
    assert res["max_force"] == pytest.approx(fmax, rel=1e-2)
    assert -res["v_after"] / res["v_before"] == pytest.approx(1.0, abs=1e-4)


@pytest.mark.parametrize("e_target", [1.0, 0.8, 0.5])
def test_hertz_particle_wall(e_target: float):
    E, nu, v = 1e8, 0.3, 0.3
    estar = 1 / (2 * (1 - nu**2) / E)  # same material for the wall
    m = sphere_mass(R)
    tc, dmax, fmax = hertz_theory(estar, R, m, v)
    sim = Simulation(3, (0, 0, 0), (0.01, 0.01, 0.01), dt=tc / 2000)
    sim.add_material("glass", RHO, E, nu)
    sim.set_contact("hertz", restitution=e_target)
    sim.add_wall([0, 0, 0], [0, 0, 1], "glass")
    sim.add_particles(R, [[0.005, 0.005, R + 1e-6]], [[0, 0, -v]])
    res = measure_collision(sim, wall=True)
    assert -res["v_after"] / res["v_before"] == pytest.approx(e_target, rel=1e-2)
    if e_target == 1.0:
        assert res["contact_time"] == pytest.approx(tc, rel=1e-2)
        assert res["max_overlap"] == pytest.approx(dmax, rel=1e-2)
        assert res["max_force"] == pytest.approx(fmax, rel=1e-2)


def test_hertz_restitution_is_velocity_independent():
    """The Tsuji-type damping sqrt(m* k_h sqrt(R* delta)) keeps e fixed for all speeds."""
    es = []
    for v in (0.05, 0.5):
        sim = two_spheres(2e-7, v=v, normal="hertz", restitution=0.7)
        res = measure_collision(sim)
        es.append(-res["v_after"] / res["v_before"])
    assert es[0] == pytest.approx(0.7, rel=1e-2)
    assert es[1] == pytest.approx(0.7, rel=1e-2)


def test_discs_2d_linear_collision():
    """2D: disc mass rho pi r^2 per unit thickness, I = m r^2 / 2."""
    rho, r = 1000.0, 0.01
    m = rho * math.pi * r**2
    k = 1e4
    tc, _ = linear_theory(k, 0.0, m / 2)
    sim = Simulation(2, (0, 0), (1, 1), dt=tc / 2000)
    sim.add_material("disc", rho, 1e8, 0.3)
    sim.set_contact("linear", stiffness=k)
    sim.add_particles(r, [[0.4, 0.5], [0.4 + 2 * r + 1e-5, 0.5]], [[0.1, 0], [-0.1, 0]])
    assert sim.array("mass") == pytest.approx([m, m], rel=1e-14)
    assert sim.array("inertia") == pytest.approx([m * r**2 / 2] * 2, rel=1e-14)
    res = measure_collision(sim)
    assert res["contact_time"] == pytest.approx(tc, rel=1e-3)
    assert -res["v_after"] / res["v_before"] == pytest.approx(1.0, abs=1e-6)


def test_sphere_mass_and_inertia():
    sim = Simulation(3, (0, 0, 0), (1, 1, 1))
    sim.add_material("a", 2500.0, 1e8, 0.3)
    sim.add_particles([0.01, 0.02], [[0.2, 0.2, 0.2], [0.6, 0.6, 0.6]])
    m = 2500.0 * 4 / 3 * np.pi * np.array([0.01, 0.02]) ** 3
    assert sim.array("mass") == pytest.approx(m, rel=1e-14)
    assert sim.array("inertia") == pytest.approx(0.4 * m * np.array([0.01, 0.02]) ** 2, rel=1e-14)
