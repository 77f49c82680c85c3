"""The adhesive and dissipative normal laws against theory: hysteretic (Walton-Braun /
Luding), Kuwabara-Kono, DMT, constant cohesion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grainflow import Simulation
from grainflow.scenario import parse_scenario
from helpers import measure_collision

RHO, R = 2700.0, 2.5e-3
M = RHO * 4 / 3 * math.pi * R**3


def pair(dt: float, v: float = 0.1, **contact) -> Simulation:
    sim = Simulation(3, (0, 0, 0), (0.02, 0.01, 0.01), dt=dt)
    sim.add_material("glass", RHO, 1e8, 0.3)
    sim.set_contact(**contact)
    sim.add_particles(
        R, [[0.007, 0.005, 0.005], [0.007 + 2 * R + 1e-5, 0.005, 0.005]], [[v, 0, 0], [-v, 0, 0]]
    )
    return sim


@pytest.mark.parametrize("v", [0.05, 0.5])
def test_hysteretic_restitution_is_sqrt_k1_over_k2(v: float):
    """Walton & Braun (1986): e = sqrt(k1/k2), independent of the impact speed."""
    k1, k2 = 2e5, 5e5
    tc2 = math.pi / math.sqrt(k2 / (M / 2))
    sim = pair(tc2 / 2000, v=v, normal="hysteretic", stiffness=k1, unloading_stiffness=k2)
    res = measure_collision(sim)
    assert -res["v_after"] / res["v_before"] == pytest.approx(math.sqrt(k1 / k2), rel=1e-3)
    # force acts for half a loading period plus half an unloading one; then the spheres
    # drift apart through the plastic overlap delta0 = (1 - k1/k2) delta_max at e v
    ms, e = M / 2, math.sqrt(k1 / k2)
    dmax = 2 * v * math.sqrt(ms / k1)
    t_theory = 0.5 * math.pi * (math.sqrt(ms / k1) + math.sqrt(ms / k2))
    t_theory += (1 - k1 / k2) * dmax / (e * 2 * v)
    assert res["contact_time"] == pytest.approx(t_theory, rel=2e-3)


def test_hysteretic_elastic_limit_conserves_energy():
    """k2 = k1: the law is the undamped linear spring, e = 1 to O(dt^2)."""
    k = 2e5
    tc = math.pi / math.sqrt(k / (M / 2))
    sim = pair(tc / 2000, normal="hysteretic", stiffness=k, unloading_stiffness=k)
    res = measure_collision(sim)
    assert -res["v_after"] / res["v_before"] == pytest.approx(1.0, abs=1e-5)


def kk_restitution(kh: float, a: float, rstar: float, mstar: float, v: float) -> float:
    """Integrate m* x'' = -K x^{3/2} - (3/2) A k_h sqrt(R*) sqrt(x) x' (force >= 0), RK4."""
    K = kh * math.sqrt(rstar)
    c = 1.5 * a * kh * math.sqrt(rstar)

    def acc(x: float, u: float) -> float:
        xp = max(x, 0.0)
        return -max(K * xp**1.5 + c * math.sqrt(xp) * u, 0.0) / mstar

    dmax = (1.25 * mstar * v * v / K) ** 0.4
    h = dmax / v / 4000
    x, u = 0.0, v
    while True:
        k1x, k1u = u, acc(x, u)
        k2x, k2u = u + 0.5 * h * k1u, acc(x + 0.5 * h * k1x, u + 0.5 * h * k1u)
        k3x, k3u = u + 0.5 * h * k2u, acc(x + 0.5 * h * k2x, u + 0.5 * h * k2u)
        k4x, k4u = u + h * k3u, acc(x + h * k3x, u + h * k3u)
        x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        u += h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u)
        if x <= 0:
            return -u / v


def test_kuwabara_kono_restitution_matches_its_equation_and_falls_with_speed():
    """Kuwabara & Kono (1987): dissipation ~ sqrt(delta) d(delta)/dt gives a restitution
    that decreases with the impact speed (1 - e ~ v^{1/5})."""
    E, nu, A = 1e8, 0.3, 2e-5
    estar = E / (2 * (1 - nu**2))
    kh = 4 / 3 * estar
    es = []
    for v in (0.05, 0.5):
        sim = pair(2e-7, v=v, normal="kuwabara_kono", dissipation_constant=A)
        res = measure_collision(sim)
        e = -res["v_after"] / res["v_before"]
        assert e == pytest.approx(kk_restitution(kh, A, R / 2, M / 2, 2 * v), rel=2e-3)
        es.append(e)
    assert es[1] < es[0] < 1.0


def resting_on_floor(**contact) -> Simulation:
    sim = Simulation(3, (0, 0, -0.01), (0.02, 0.02, 0.02), (True, True, False))
    sim.add_material("glass", RHO, 1e7, 0.3)
    sim.set_contact(**contact)
    sim.add_wall([0, 0, 0], [0, 0, 1], "glass")
    sim.add_particles(R, [[0.01, 0.01, R - 1e-7]])
    return sim


def test_dmt_equilibrium_overlap_and_pull_off():
    """No gravity: DMT holds the sphere at K delta^{3/2} = 4 pi gamma R (pull-off force
    4 pi gamma R*, Derjaguin-Muller-Toporov 1975; R* = R against a wall)."""
    gamma = 0.05
    sim = resting_on_floor(normal="dmt", surface_energy=gamma, restitution=0.3)
    sim.run(0.05)
    estar = 1e7 / (2 * (1 - 0.09))
    K = 4 / 3 * estar * math.sqrt(R)
    f_off = 4 * math.pi * gamma * R
    delta = (f_off / K) ** (2 / 3)
    assert R - sim.positions[0, 2] == pytest.approx(delta, rel=1e-3)
    assert abs(sim.velocities[0, 2]) < 1e-6
    # at the contact edge (delta -> 0+) the force is -f_off: elastic energy check instead
    o = sim.observables()
    assert o["wall_forces"][0][2] == pytest.approx(0.0, abs=1e-9 * f_off)


@pytest.mark.parametrize("normal", ["hertz", "linear"])
def test_constant_cohesion_holds_the_sphere_at_the_balance_overlap(normal: str):
    fc = 1e-3
    extra = {"stiffness": 1e4} if normal == "linear" else {}
    sim = resting_on_floor(normal=normal, cohesion_force=fc, restitution=0.3, **extra)
    sim.run(0.05)
    if normal == "linear":
        delta = fc / 1e4
    else:
        estar = 1e7 / (2 * (1 - 0.09))
        delta = (fc / (4 / 3 * estar * math.sqrt(R))) ** (2 / 3)
    assert R - sim.positions[0, 2] == pytest.approx(delta, rel=1e-3)


def test_cohesion_weight_ratio_in_scenarios():
    text = """
duration = 0.001
[domain]
lo = [0, 0, 0]
hi = [0.01, 0.01, 0.01]
[gravity]
acceleration = [0, 0, -9.81]
[[materials]]
name = "a"
density = 2500.0
youngs_modulus = 1e7
[contact]
normal = "hertz"
restitution = 0.5
cohesion_weight_ratio = 20
[[particles]]
kind = "list"
radius = [0.001]
position = [[0.005, 0.005, 0.005]]
"""
    sc = parse_scenario(text)
    m = 2500.0 * 4 / 3 * math.pi * 1e-9
    assert sc.sim.contact["cohesion_force"] == pytest.approx(20 * m * 9.81, rel=1e-12)


def test_hysteretic_needs_its_unloading_stiffness():
    from grainflow import ScenarioError

    sim = pair(1e-7, normal="hysteretic", stiffness=1e5)
    with pytest.raises(ScenarioError) as e:
        sim.prepare()
    assert e.value.key == "contact.unloading_stiffness"
    sim = pair(1e-7, normal="hysteretic", stiffness=1e5, unloading_stiffness=5e4)
    with pytest.raises(ScenarioError, match="at least the loading stiffness"):
        sim.prepare()
    assert np.isfinite(M)
