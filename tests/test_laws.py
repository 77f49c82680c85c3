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


def sphere_on_plane(angle: float, v0: float = 0.0, w0=(0.0, 0.0, 0.0), **contact):
    th = math.radians(angle)
    g = 9.81 * np.array([math.sin(th), 0.0, -math.cos(th)])
    sim = Simulation(3, (0, 0, 0), (0.1, 0.1, 0.1), (True, True, False), gravity=g)
    sim.add_material("m", 2500.0, 1e7, 0.3)
    sim.set_contact("hertz", tangential="mindlin", friction=0.5, restitution=0.5, **contact)
    sim.add_wall([0, 0, 0], [0, 0, 1], "m")
    r = 1e-3
    sim.add_particles(r, [[0.05, 0.05, r - 2e-7]], [[v0, 0, 0]], [w0])
    return sim


@pytest.mark.parametrize("rolling", ["constant", "spring"])
def test_rolling_resistance_decelerates_a_rolling_sphere_at_5_7_mu_r_g(rolling: str):
    """On a flat plane, a couple mu_r R F_n against rolling gives dv/dt = -(5/7) mu_r g
    for a sphere rolling without slip (Ai et al. 2011, model A; model C once plastic)."""
    mu_r = 0.05
    extra = {"rolling_stiffness": 1e-4} if rolling == "spring" else {}
    r = 1e-3
    sim = sphere_on_plane(
        0.0, v0=0.2, w0=(0.0, 0.2 / r, 0.0), rolling=rolling, rolling_friction=mu_r, **extra
    )
    sim.run(0.02)
    v1, t1 = sim.velocities[0, 0], sim.time
    sim.run(0.1)
    acc = (sim.velocities[0, 0] - v1) / (sim.time - t1)
    assert acc == pytest.approx(-5 / 7 * mu_r * 9.81, rel=0.02)


def test_spring_rolling_resistance_holds_a_sphere_on_a_gentle_incline():
    """Static when tan(theta) < mu_r; rolls at (5/7) g (sin - mu_r cos) above."""
    held = sphere_on_plane(5.0, rolling="spring", rolling_friction=0.2, rolling_stiffness=1e-4)
    held.run(0.05)
    x0 = held.positions[0, 0]
    held.run(0.1)
    # without rolling resistance it would roll 3 mm in this time (a = 5/7 g sin 5 deg);
    # it only oscillates on its (undamped) tangential and rolling springs
    assert abs(held.positions[0, 0] - x0) < 1e-5
    th = math.radians(20.0)
    rolls = sphere_on_plane(20.0, rolling="spring", rolling_friction=0.2, rolling_stiffness=1e-4)
    rolls.run(0.02)
    v1, t1 = rolls.velocities[0, 0], rolls.time
    rolls.run(0.05)
    acc = (rolls.velocities[0, 0] - v1) / (rolls.time - t1)
    assert acc == pytest.approx(5 / 7 * 9.81 * (math.sin(th) - 0.2 * math.cos(th)), rel=0.02)


def test_twisting_resistance_spins_down_at_constant_rate():
    """A sphere spinning about the normal of the floor: sliding twist couple
    mu_tw R m g gives dw/dt = -mu_tw m g R / I = -(5/2) mu_tw g / R."""
    mu_tw, r = 0.1, 1e-3
    sim = sphere_on_plane(
        0.0,
        w0=(0.0, 0.0, 50.0),
        twisting="spring",
        twisting_friction=mu_tw,
        twisting_stiffness=1e-5,
    )
    sim.run(0.005)
    w1, t1 = sim.angular_velocities[0, 2], sim.time
    sim.run(0.005)
    rate = (sim.angular_velocities[0, 2] - w1) / (sim.time - t1)
    assert rate == pytest.approx(-2.5 * mu_tw * 9.81 / r, rel=0.02)


def test_couples_conserve_angular_momentum_between_particles():
    """Rolling and twisting couples act equal and opposite on i and j: total angular
    momentum of a free pair (no walls, no gravity) is conserved to round-off. (The
    tangential force is left out: its torques use the radii as lever arms, as LAMMPS
    does, which breaks the balance by delta/(R_i + R_j).)"""
    sim = Simulation(3, (0, 0, 0), (0.02, 0.02, 0.02), (True, True, True))
    sim.add_material("m", 2500.0, 1e7, 0.3)
    sim.set_contact(
        "linear",
        stiffness=1e3,
        restitution=0.9,
        rolling="spring",
        rolling_friction=0.1,
        rolling_stiffness=1e-5,
        twisting="spring",
        twisting_friction=0.1,
        twisting_stiffness=1e-5,
        cohesion_force=1e-4,
    )
    sim.add_particles(
        1e-3,
        [[0.01, 0.01, 0.01], [0.01, 0.01, 0.012 - 1e-6]],
        angular_velocity=[[10.0, -5.0, 30.0], [0.0, 2.0, -3.0]],
    )

    def ang_mom():
        x, v, w = sim.positions, sim.velocities, sim.angular_velocities
        m, inertia = sim.array("mass"), sim.array("inertia")
        return (np.cross(x, m[:, None] * v) + inertia[:, None] * w).sum(axis=0)

    sim.prepare()
    l0 = ang_mom()
    sim.run_steps(2000)
    assert np.abs(ang_mom() - l0).max() < 1e-12 * np.abs(l0).max()


def frozen_pair(gap0: float, v_apart: float = 0.0, **contact) -> Simulation:
    """Two frozen spheres (they move at their given velocity, no force changes it), the
    second receding at v_apart; forces on them are the law's, nothing else."""
    sim = Simulation(3, (0, 0, 0), (0.02, 0.02, 0.02), dt=1e-6)
    sim.add_material("m", 2500.0, 1e7, 0.3)
    sim.set_contact("hertz", restitution=0.5, **contact)
    r = 1e-3
    sim.add_particles(
        r,
        [[0.008, 0.01, 0.01], [0.008 + 2 * r + gap0, 0.01, 0.01]],
        [[0, 0, 0], [v_apart, 0, 0]],
        frozen=True,
    )
    return sim


def rabinovich(s: float, rstar: float, gamma_cos: float, vol: float) -> float:
    if s == 0:
        return 4 * math.pi * rstar * gamma_cos
    d = 0.5 * s * (-1 + math.sqrt(1 + vol / (math.pi * rstar * s * s)))
    return 4 * math.pi * rstar * gamma_cos / (1 + s / (2 * d))


def test_capillary_bridge_forms_on_contact_follows_rabinovich_and_ruptures():
    """Rabinovich et al. (2005) force while stretched, rupture at (1 + theta/2) V^(1/3)
    (Lian et al. 1993); a pair that never touched has no bridge."""
    gamma, theta, vol = 0.0725, 20.0, 1e-12  # water, seed 004
    th = math.radians(theta)
    s_rupt = (1 + th / 2) * vol ** (1 / 3)
    v = 0.1
    sim = frozen_pair(
        -1e-6, v_apart=v, surface_tension=gamma, contact_angle=theta, bridge_volume=vol
    )
    sim.prepare()
    seen = []
    for _ in range(200):
        sim.run_steps(10)
        x = sim.positions
        s = float(np.linalg.norm(x[1] - x[0]) - 2e-3)
        f = sim.array("force")[0, 0]  # pull on sphere 0 towards sphere 1 (+x)
        seen.append((s, f))
    rstar = 0.5e-3
    for s, f in seen:
        if 0 < s < 0.95 * s_rupt:
            assert f == pytest.approx(rabinovich(s, rstar, gamma * math.cos(th), vol), rel=1e-9)
        if s > 1.05 * s_rupt:
            assert f == 0.0
    assert max(s for s, _ in seen) > 1.05 * s_rupt
    never = frozen_pair(0.5 * s_rupt, surface_tension=gamma, contact_angle=theta, bridge_volume=vol)
    never.run_steps(5)
    assert never.array("force")[0, 0] == 0.0


def test_van_der_waals_force_hamaker():
    """F = A R* / (6 s^2) between spheres (Hamaker 1937), zero beyond the cut-off."""
    a, cut = 1e-19, 1e-6
    for gap, expected in ((1e-7, a * 0.5e-3 / (6 * 1e-14)), (2e-6, 0.0)):
        sim = frozen_pair(gap, hamaker_constant=a, vdw_cutoff=cut)
        sim.run_steps(1)
        assert sim.array("force")[0, 0] == pytest.approx(expected, rel=1e-9, abs=1e-30)


def test_stress_counts_the_pull_of_pairs_apart_but_within_reach():
    """A van der Waals pair at a gap is no contact, but its pull is in the virial
    stress: p = -|x_i - x_j| F / (3 V) (tension), with no kinetic part (frozen, at rest)."""
    a, gap = 1e-19, 1e-7
    sim = frozen_pair(gap, hamaker_constant=a, vdw_cutoff=1e-6)
    sim.run_steps(1)
    o = sim.observables()
    f = a * 0.5e-3 / (6 * gap**2)
    assert o["contact_count"] == 0
    assert o["pressure"] == pytest.approx(-(2e-3 + gap) * f / (3 * 0.02**3), rel=1e-9)


def test_jkr_pull_off_force_and_separation_overlap():
    """JKR (Johnson, Kendall & Roberts 1971), w = 2 gamma: pulled away slowly under
    displacement control, the force passes its minimum -(3/2) pi w R* and the neck
    breaks at delta_c = -(3/4) (pi^2 w^2 R* / E*^2)^(1/3)."""
    gamma, r = 0.05, 1e-3
    sim = Simulation(3, (0, 0, -0.01), (0.02, 0.02, 0.02), (True, True, False), dt=1e-7)
    sim.add_material("m", 2500.0, 1e7, 0.3)
    sim.set_contact("jkr", surface_energy=gamma)  # no damping: the static JKR curve
    sim.add_wall([0, 0, 0], [0, 0, 1], "m")
    sim.add_particles(r, [[0.01, 0.01, r - 2e-6]], [[0, 0, 0.01]], frozen=True)
    sim.prepare()
    w = 2 * gamma
    estar = 1e7 / (2 * (1 - 0.09))
    d_c = -0.75 * (math.pi**2 * w**2 * r / estar**2) ** (1 / 3)
    path = []
    for _ in range(4000):
        sim.run_steps(1)
        path.append((r - sim.positions[0, 2], sim.array("force")[0, 2]))
    path = np.array(path)
    assert path[:, 1].min() == pytest.approx(-1.5 * math.pi * w * r, rel=1e-3)
    attached = path[path[:, 1] != 0.0]
    assert attached[:, 0].min() == pytest.approx(d_c, rel=5e-3)
    assert path[-1, 0] < 1.2 * d_c and path[-1, 1] == 0.0


def test_fractional_law_order_one_is_the_sqrt_delta_dashpot():
    """alpha = 1: the L1 Caputo derivative is the backward difference of the overlap, so
    the law is F = K delta^{3/2} + c_f sqrt(delta) d(delta)/dt, the Kuwabara-Kono form
    with (3/2) A k_h sqrt(R*) = c_f."""
    E, nu, A = 1e8, 0.3, 2e-5
    kh = 4 / 3 * E / (2 * (1 - nu**2))
    c_f = 1.5 * A * kh * math.sqrt(R / 2)
    dt = 2e-8
    frac = measure_collision(
        pair(dt, normal="fractional", fractional_order=1.0, fractional_damping=c_f)
    )
    kk = measure_collision(pair(dt, normal="kuwabara_kono", dissipation_constant=A))
    e_f = -frac["v_after"] / frac["v_before"]
    e_k = -kk["v_after"] / kk["v_before"]
    assert e_f == pytest.approx(e_k, rel=2e-3)
    assert e_f < 0.99


def test_fractional_memory_and_order():
    """A lower order keeps more memory and dissipates differently; truncating the memory
    far beyond the contact duration changes nothing."""
    base = {"normal": "fractional", "fractional_damping": 400.0}
    e = {}
    for alpha, mem in ((0.5, 4000), (0.5, 100000), (0.2, 4000)):
        res = measure_collision(pair(1e-7, fractional_order=alpha, fractional_memory=mem, **base))
        e[(alpha, mem)] = -res["v_after"] / res["v_before"]
    assert e[(0.5, 4000)] == e[(0.5, 100000)]  # a collision lasts < 4000 steps here
    assert 0 < e[(0.2, 4000)] < 1 and 0 < e[(0.5, 4000)] < 1
    assert e[(0.2, 4000)] != e[(0.5, 4000)]


def test_water_content_sets_the_bridge_volume():
    """V = 2 w m / (rho_l C): seed 004's peas at 10 % water content."""
    text = """
duration = 0.001
[domain]
lo = [0, 0, 0]
hi = [0.1, 0.1, 0.1]
[gravity]
acceleration = [0, 0, -9.81]
[[materials]]
name = "pea"
density = 1300.0
youngs_modulus = 4e6
poisson_ratio = 0.2
[contact]
normal = "hertz"
restitution = 0.5
surface_tension = 0.0725
water_content = 0.10
[[particles]]
kind = "list"
radius = [0.004]
position = [[0.05, 0.05, 0.05]]
"""
    sc = parse_scenario(text)
    m = 1300.0 * 4 / 3 * math.pi * 0.004**3
    assert sc.sim.contact["bridge_volume"] == pytest.approx(2 * 0.1 * m / (1000 * 6), rel=1e-12)
    sc.sim.prepare()  # the law accepts it
