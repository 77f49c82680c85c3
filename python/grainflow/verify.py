"""Verification of the contact laws: two-body impacts run with the engine against theory.

:func:`measure_impact` runs one sphere-sphere or sphere-plane impact at a small time step
and measures what comes out of it. :func:`run_suite` runs the verification suite (the
eight benchmark tests of Chung & Ooi, Granular Matter 13, 643-656 (2011), the seed
numbers, and checks per contact law) and returns one :class:`Row` per compared number.
``grainflow verify`` prints them. docs/verify.md describes every test.

Frame of every impact: the normal ``n`` is +z, body 1 (a sphere) is above, body 2 (a
sphere or the plane z = 0) below; tangential motion is along x, spins about y.
"""

from __future__ import annotations

import functools
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grainflow import _core
from grainflow.models import (
    effective_shear,
    effective_youngs,
    hertz_theory,
    linear_from_restitution,
    linear_restitution,
)
from grainflow.simulation import Simulation

__all__ = [
    "BENCHMARKS",
    "Impact",
    "LAW_CHECKS",
    "Material",
    "Plane",
    "ROW_KEYS",
    "Row",
    "Sphere",
    "benchmark",
    "check_name",
    "dissipation_measure",
    "fractional_l1_impact",
    "hysteretic_restitution",
    "impact_ode",
    "jkr_theory",
    "kuwabara_kono_beta",
    "law_check",
    "rabinovich_force",
    "reduced_kuwabara_kono",
    "pair_properties",
    "reduced_hertz",
    "sliding_solution",
    "format_table",
    "hertz_alpha",
    "measure_collision",
    "measure_impact",
    "noslip_ratio_hertz",
    "run_suite",
    "write_json",
]


# ====================================================================== set-up
@dataclass(frozen=True)
class Material:
    """An elastic material: density (kg/m^3), Young's modulus (Pa), Poisson's ratio."""

    name: str
    density: float
    youngs_modulus: float
    poisson_ratio: float

    def stiffer(self, factor: float, name: str | None = None) -> Material:
        """The same material with E times ``factor`` (a rigid plane: factor 1e6)."""
        return Material(
            name or f"{self.name}_x{factor:g}",
            self.density,
            self.youngs_modulus * factor,
            self.poisson_ratio,
        )


@dataclass(frozen=True)
class Sphere:
    """A sphere: material, radius (m), velocity (m/s), angular velocity (rad/s)."""

    material: Material
    radius: float
    velocity: Sequence[float] = (0.0, 0.0, 0.0)
    angular_velocity: Sequence[float] = (0.0, 0.0, 0.0)

    @property
    def mass(self) -> float:
        return self.material.density * 4.0 / 3.0 * math.pi * self.radius**3

    @property
    def inertia(self) -> float:
        return 0.4 * self.mass * self.radius**2


@dataclass(frozen=True)
class Plane:
    """The fixed plane z = 0 (normal +z) of a material."""

    material: Material


def pair_properties(body: Sphere, target: Sphere | Plane) -> dict[str, float]:
    """E*, G*, R*, m* of the pair, by the mixing rules of docs/laws/README.md."""
    a, b = body.material, target.material
    es = effective_youngs(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio)
    gs = effective_shear(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio)
    if isinstance(target, Plane):
        rs, ms = body.radius, body.mass
    else:
        rs = body.radius * target.radius / (body.radius + target.radius)
        ms = body.mass * target.mass / (body.mass + target.mass)
    return {"E_star": es, "G_star": gs, "R_star": rs, "m_star": ms}


def _approach_speed(body: Sphere, target: Sphere | Plane) -> float:
    v2 = np.zeros(3) if isinstance(target, Plane) else np.asarray(target.velocity, float)
    vn = float(v2[2] - np.asarray(body.velocity, float)[2])
    if vn <= 0:
        raise ValueError("body 1 must approach body 2 (its z velocity below body 2's)")
    return vn


def estimate_contact_time(
    contact: Mapping[str, Any], body: Sphere, target: Sphere | Plane
) -> float:
    """Contact time of this impact from the law's closed form (s): the undamped Hertz time
    at the impact speed (every Hertz-type law: hertz, kuwabara_kono, dmt, jkr,
    fractional), the damped linear oscillator's half period, or the hysteretic law's two
    quarter periods."""
    p = pair_properties(body, target)
    ms, rs = p["m_star"], p["R_star"]
    if contact.get("normal", "hertz") == "linear":
        k = float(contact["stiffness"])
        if contact.get("restitution") is not None:
            k, c = linear_from_restitution(float(contact["restitution"]), k=k, m_eff=ms)
        else:
            c = float(contact.get("damping") or 0.0)
        tc = linear_restitution(k, c, ms)[1]
        return tc if math.isfinite(tc) else math.pi / math.sqrt(k / ms)
    if contact.get("normal") == "hysteretic":
        # a quarter period on the loading branch k1 and one on the unloading branch k2
        k1, k2 = float(contact["stiffness"]), float(contact["unloading_stiffness"])
        return 0.5 * math.pi * (math.sqrt(ms / k1) + math.sqrt(ms / k2))
    kh = contact.get("stiffness")
    es = p["E_star"] if kh is None else 0.75 * float(kh)
    return hertz_theory(es, rs, ms, _approach_speed(body, target))["t_c"]


# ====================================================================== one impact
@dataclass
class Impact:
    """What one two-body impact gave (frame: n = +z from body 2 to body 1).

    Velocities are (3,) arrays. ``vn_*``: normal component of body 1's velocity relative
    to body 2 (negative before). ``slip_*``: tangential velocity of body 1's contact point
    relative to body 2's (rotation included). ``omega*_*``: angular velocities.
    ``normal_impulse``, ``tangential_impulse``: the contact impulses on body 1 (N s).
    ``time``, ``overlap``, ``force_normal``, ``force_tangential`` (N, 3): the contact
    history (time from the first touch), when recorded (empty otherwise).
    """

    dt: float
    steps: int
    contact_time: float
    max_overlap: float
    max_force: float
    vn_before: float
    vn_after: float
    velocity_before: np.ndarray
    velocity_after: np.ndarray
    omega_before: np.ndarray
    omega_after: np.ndarray
    omega2_before: np.ndarray
    omega2_after: np.ndarray
    velocity2_before: np.ndarray
    velocity2_after: np.ndarray
    slip_before: np.ndarray
    slip_after: np.ndarray
    energy_before: float
    energy_after: float
    normal_impulse: float
    tangential_impulse: np.ndarray
    time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    overlap: np.ndarray = field(default_factory=lambda: np.zeros(0))
    force_normal: np.ndarray = field(default_factory=lambda: np.zeros(0))
    force_tangential: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def restitution(self) -> float:
        """Normal restitution e = -vn_after / vn_before."""
        return -self.vn_after / self.vn_before

    @property
    def energy_ratio(self) -> float:
        """Kinetic energy (translation + rotation) after / before."""
        return self.energy_after / self.energy_before


def _slip(v1, w1, r1, v2, w2, r2) -> np.ndarray:
    """Tangential velocity of 1's contact point relative to 2's, n = +z."""
    n = np.array([0.0, 0.0, 1.0])
    vrel = v1 - v2 - np.cross(r1 * w1 + r2 * w2, n)
    return vrel - (vrel @ n) * n


def _collide(sim: Simulation, wall: bool, record: bool, max_steps: int) -> dict[str, Any]:
    """Step a prepared two-body (or body-plane) simulation through one collision.

    Particle 0 (id order) against particle 1, or against the plane z = 0. The normal is
    the initial line of centres (+z for the plane). The contact time is the time with
    overlap > 0, start and end interpolated linearly between steps; two more steps of
    free flight follow the end. Returns the contact data, impulses and series.
    """
    r = sim.radii
    x0 = sim.positions
    if wall:
        n = np.array([0.0, 0.0, 1.0])
    else:
        n = (x0[0] - x0[1]) / np.linalg.norm(x0[0] - x0[1])

    def overlap() -> float:
        x = sim.positions
        if wall:
            return float(r[0] - x[0, 2])
        return float(r[0] + r[1] - np.linalg.norm(x[0] - x[1]))

    dt = sim.dt
    d_prev, t_prev = overlap(), sim.time
    t_start = t_end = None
    ts: list[float] = []
    ds: list[float] = []
    fns: list[float] = []
    fts: list[np.ndarray] = []
    jn, jt, dmax, fmax = 0.0, np.zeros(3), 0.0, 0.0
    for _ in range(max_steps):
        sim.run_steps(1)
        d, t = overlap(), sim.time
        if t_start is None and d > 0 >= d_prev:
            t_start = t_prev + (t - t_prev) * (-d_prev) / (d - d_prev)
        if t_start is not None:
            f = sim.array("force")[0]
            fn = float(f @ n)
            ft = f - fn * n
            jn += fn * dt
            jt += ft * dt
            dmax = max(dmax, d)
            fmax = max(fmax, abs(fn))
            if record:
                ts.append(t - t_start)
                ds.append(d)
                fns.append(fn)
                fts.append(ft)
            if d <= 0 < d_prev:
                t_end = t_prev + (t - t_prev) * d_prev / (d_prev - d)
                break
        d_prev, t_prev = d, t
    if t_start is None or t_end is None:
        raise RuntimeError("the bodies did not separate within the step limit")
    sim.run_steps(2)
    return {
        "n": n,
        "contact_time": t_end - t_start,
        "max_overlap": dmax,
        "max_force": fmax,
        "normal_impulse": jn,
        "tangential_impulse": jt,
        "time": np.asarray(ts),
        "overlap": np.asarray(ds),
        "force_normal": np.asarray(fns),
        "force_tangential": np.asarray(fts) if fts else np.zeros((0, 3)),
    }


def measure_collision(sim: Simulation, wall: bool = False, max_steps: int = 200000) -> dict:
    """Step a two-body (or body-plane z = 0) collision set up in ``sim`` until separation.

    Returns the contact time, the largest overlap, the largest normal force and the normal
    velocities before and after (particle 0 relative to particle 1, or to the plane, along
    the initial line of centres)."""
    sim.prepare()

    def vrel() -> np.ndarray:
        v = sim.velocities
        return v[0] if wall else v[0] - v[1]

    v0 = vrel()
    c = _collide(sim, wall, record=False, max_steps=max_steps)
    return {
        "contact_time": c["contact_time"],
        "max_overlap": c["max_overlap"],
        "max_force": c["max_force"],
        "v_before": float(v0 @ c["n"]),
        "v_after": float(vrel() @ c["n"]),
    }


def measure_impact(
    contact: Mapping[str, Any],
    body: Sphere,
    target: Sphere | Plane,
    *,
    dt: float | None = None,
    steps_per_contact: int = 2000,
    record: bool = True,
    max_contact_times: float = 50.0,
) -> Impact:
    """Run one impact of sphere ``body`` on ``target`` (a sphere below it or the plane
    z = 0) with the engine, with the contact law ``contact`` (``Simulation.set_contact``
    keywords), and measure it.

    dt: the time step; default ``t_c / steps_per_contact`` with ``t_c`` from
    :func:`estimate_contact_time`. The bodies start three steps apart. The contact time is
    the time with overlap > 0 (start and end interpolated linearly between steps); the
    velocities after are read two steps after the overlap has ended (free flight).
    record: keep the force and overlap series (``Impact.time`` ...).
    """
    if dt is None:
        dt = estimate_contact_time(contact, body, target) / steps_per_contact
    vn0 = _approach_speed(body, target)
    wall = isinstance(target, Plane)
    r1 = body.radius
    r2 = target.radius if isinstance(target, Sphere) else 0.0
    size = 10.0 * (r1 + max(r2, r1))
    sim = Simulation(3, (-size,) * 3, (size,) * 3, dt=dt, threads=1)
    mats = [body.material] + ([] if target.material == body.material else [target.material])
    for m in mats:
        sim.add_material(m.name, m.density, m.youngs_modulus, m.poisson_ratio)
    sim.set_contact(**dict(contact))
    gap = 3.0 * vn0 * dt
    v1 = np.asarray(body.velocity, float)
    w1 = np.asarray(body.angular_velocity, float)
    if wall:
        v2 = w2 = np.zeros(3)
        sim.add_wall([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], target.material.name)
        sim.add_particles(r1, [[0.0, 0.0, r1 + gap]], [v1], [w1], material=body.material.name)
    else:
        assert isinstance(target, Sphere)
        v2 = np.asarray(target.velocity, float)
        w2 = np.asarray(target.angular_velocity, float)
        sim.add_particles(r1, [[0.0, 0.0, r1 + r2 + gap]], [v1], [w1], material=body.material.name)
        sim.add_particles(r2, [[0.0, 0.0, 0.0]], [v2], [w2], material=target.material.name)
    sim.prepare()
    mass = sim.array("mass")
    inertia = sim.array("inertia")

    def energy() -> float:
        v, w = sim.velocities, sim.angular_velocities
        return float(0.5 * (mass @ (v * v).sum(1)) + 0.5 * (inertia @ (w * w).sum(1)))

    e_before = energy()
    max_steps = int(max_contact_times * max(steps_per_contact, 10)) + 50
    c = _collide(sim, wall, record, max_steps)
    v, w = sim.velocities, sim.angular_velocities
    va1, wa1 = v[0].copy(), w[0].copy()
    va2, wa2 = (np.zeros(3), np.zeros(3)) if wall else (v[1].copy(), w[1].copy())
    n = c["n"]
    return Impact(
        dt=dt,
        steps=sim.step,
        contact_time=c["contact_time"],
        max_overlap=c["max_overlap"],
        max_force=c["max_force"],
        vn_before=float((v1 - v2) @ n),
        vn_after=float((va1 - va2) @ n),
        velocity_before=v1,
        velocity_after=va1,
        omega_before=w1,
        omega_after=wa1,
        omega2_before=w2,
        omega2_after=wa2,
        velocity2_before=v2,
        velocity2_after=va2,
        slip_before=_slip(v1, w1, r1, v2, w2, r2),
        slip_after=_slip(va1, wa1, r1, va2, wa2, r2),
        energy_before=e_before,
        energy_after=energy(),
        normal_impulse=c["normal_impulse"],
        tangential_impulse=c["tangential_impulse"],
        time=c["time"],
        overlap=c["overlap"],
        force_normal=c["force_normal"],
        force_tangential=c["force_tangential"],
    )


# ====================================================================== reduced ODEs
def reduced_hertz(omega2: float = 0.0, alpha: float = 0.0, h: float = 1e-4) -> dict[str, Any]:
    """The dimensionless Hertz impact with a tangential spring, solved by RK4 (step h).

    Units: x = delta/(v_n T), tau = t/T, T = (m*^2/(K^2 v_n))^(1/5), K = k_h sqrt(R*):
    ``x'' = -x^(3/2) - alpha x^(1/4) x'`` (force clamped at 0; ``alpha`` is the relative
    damping of the restitution form, docs/laws/hertz.md), x(0) = 0, x'(0) = 1.
    Tangential, sticking (mu -> infinity): ``y'' = -omega2 x^(1/2) y``, y(0) = 0,
    y'(0) = 1, with ``omega2 = (k_t0/k_h) (m*/m_t)``, m_t the tangential mass of the
    contact point (2/7 m* for two solid spheres or a sphere on a plane). This is the
    ``mindlin`` law (k_t = k_t0 sqrt(R* delta) on the whole displacement). While the
    normal force is clamped at 0 its Coulomb limit is 0, so the spring is released.

    Returns ``e`` (normal restitution), ``slip_ratio`` (final / initial tangential
    velocity of the contact point), ``tau_c`` (contact time / T) and the curve
    ``tau``, ``x`` (every 10th step).
    """
    return dict(_reduced_hertz(float(omega2), float(alpha), float(h)))


@functools.lru_cache(maxsize=64)
def _reduced_hertz(omega2: float, alpha: float, h: float) -> dict[str, Any]:
    """Cached body of :func:`reduced_hertz`."""

    def force(x: float, vx: float) -> float:
        xp = max(x, 0.0)
        return xp * math.sqrt(xp) + alpha * math.sqrt(math.sqrt(xp)) * vx

    def rhs(s: tuple[float, ...]) -> tuple[float, float, float, float]:
        x, vx, y, vy = s
        fn = force(x, vx)
        if fn <= 0.0:
            return vx, 0.0, vy, 0.0
        return vx, -fn, vy, -omega2 * math.sqrt(max(x, 0.0)) * y

    def axpy(a: tuple[float, ...], k: tuple[float, ...], c: float) -> tuple[float, ...]:
        return tuple(ai + c * ki for ai, ki in zip(a, k, strict=True))

    s: tuple[float, ...] = (0.0, 1.0, 0.0, 1.0)
    t = 0.0
    taus, xs = [0.0], [0.0]
    i = 0
    while True:
        k1 = rhs(s)
        k2 = rhs(axpy(s, k1, 0.5 * h))
        k3 = rhs(axpy(s, k2, 0.5 * h))
        k4 = rhs(axpy(s, k3, h))
        ns = tuple(
            a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4, strict=True)
        )
        if t > 0.5 and force(ns[0], ns[1]) <= 0.0:
            ns = (ns[0], ns[1], 0.0, ns[3])  # Coulomb limit 0: spring released
        i += 1
        if ns[0] <= 0.0 and t > 0.0:
            frac = s[0] / (s[0] - ns[0])
            taus.append(t + frac * h)
            xs.append(0.0)
            return {
                "e": -ns[1],
                "slip_ratio": ns[3],
                "tau_c": t + frac * h,
                "tau": np.asarray(taus),
                "x": np.asarray(xs),
            }
        s, t = ns, t + h
        if i % 10 == 0:
            taus.append(t)
            xs.append(s[0])


def hertz_alpha(e: float) -> float:
    """Relative damping alpha of the Hertz restitution form for restitution e: bisection
    on ``grainflow._core.hertz_restitution`` (the engine's own mapping)."""
    if e >= 1.0:
        return 0.0
    lo, hi = 0.0, 1.0
    while _core.hertz_restitution(hi)[0] > e:
        hi *= 2.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if _core.hertz_restitution(mid)[0] > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def noslip_ratio_hertz(body: Sphere, target: Sphere | Plane, e: float = 1.0) -> float:
    """Sticking-limit slip ratio of the hertz + mindlin laws (default stiffnesses) for
    this pair and restitution e, from :func:`reduced_hertz`."""
    p = pair_properties(body, target)
    omega2 = 3.5 * (8.0 * p["G_star"]) / (4.0 / 3.0 * p["E_star"])
    return reduced_hertz(omega2, hertz_alpha(e))["slip_ratio"]


def sliding_solution(
    body: Sphere, target: Sphere | Plane, mu: float, e: float
) -> dict[str, np.ndarray]:
    """Rigid-body gross sliding (Coulomb over the whole contact) of body 1 on body 2.

    Normal impulse ``J = m* (1 + e) v_n``, tangential impulse ``mu J`` against the initial
    slip direction. Returns the velocities and angular velocities after (3-vectors;
    body 2 zeros for the plane) and the slip after. With no initial spin on a plane:
    ``v_t' = v_t - mu (1 + e) v_n`` and ``w' R = (5/2) mu (1 + e) v_n``.
    """
    wall = isinstance(target, Plane)
    n = np.array([0.0, 0.0, 1.0])
    v1 = np.asarray(body.velocity, float)
    w1 = np.asarray(body.angular_velocity, float)
    r1, m1, i1 = body.radius, body.mass, body.inertia
    if wall:
        v2 = w2 = np.zeros(3)
        r2, m2, i2 = 0.0, math.inf, math.inf
    else:
        assert isinstance(target, Sphere)
        v2 = np.asarray(target.velocity, float)
        w2 = np.asarray(target.angular_velocity, float)
        r2, m2, i2 = target.radius, target.mass, target.inertia
    ms = pair_properties(body, target)["m_star"]
    vn = float((v2 - v1) @ n)
    s = _slip(v1, w1, r1, v2, w2, r2)
    t_hat = s / np.linalg.norm(s)
    jn = ms * (1.0 + e) * vn
    j = jn * n - mu * jn * t_hat  # impulse on body 1 at its contact point -r1 n
    v1a = v1 + j / m1
    w1a = w1 + np.cross(-r1 * n, j) / i1
    v2a = v2 - j / m2
    w2a = w2 + np.cross(r2 * n, -j) / i2
    return {
        "velocity": v1a,
        "omega": w1a,
        "velocity2": v2a,
        "omega2": w2a,
        "slip": _slip(v1a, w1a, r1, v2a, w2a, r2),
    }


def impact_ode(
    accel: Callable[[float, float], float], v0: float, h: float, t_max: float
) -> dict[str, float]:
    """A normal impact ``x'' = accel(x, x')`` from x = 0, x' = v0 > 0 (x the overlap), by
    RK4 with step h until x returns to 0 (crossing interpolated) or t_max passes.

    ``accel`` is called only with x >= 0 at the step points (the caller clamps inside it).
    Returns ``e = -x'/v0`` at separation and ``t_c``; ``e = 0``, ``t_c = inf`` when the
    bodies have not separated by ``t_max`` (stuck).
    """
    x, u, t = 0.0, float(v0), 0.0
    while t < t_max:
        k1x, k1u = u, accel(x, u)
        k2x, k2u = u + 0.5 * h * k1u, accel(max(x + 0.5 * h * k1x, 0.0), u + 0.5 * h * k1u)
        k3x, k3u = u + 0.5 * h * k2u, accel(max(x + 0.5 * h * k2x, 0.0), u + 0.5 * h * k2u)
        k4x, k4u = u + h * k3u, accel(max(x + h * k3x, 0.0), u + h * k3u)
        nx = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        nu = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u)
        if nx <= 0.0 and t > 0.0:
            frac = x / (x - nx)
            return {"e": -(u + frac * (nu - u)) / v0, "t_c": t + frac * h}
        x, u, t = nx, nu, t + h
    return {"e": 0.0, "t_c": math.inf}


@functools.lru_cache(maxsize=64)
def reduced_kuwabara_kono(beta: float, h: float = 2e-4) -> tuple[float, float]:
    """Restitution and dimensionless contact time ``(e, tau_c)`` of the Kuwabara-Kono
    impact in the units of :func:`reduced_hertz`:
    ``x'' = -max(x^(3/2) + beta x^(1/2) x', 0)``, x(0) = 0, x'(0) = 1, with
    ``beta = (3/2) A / T`` (:func:`kuwabara_kono_beta`; docs/laws/kuwabara_kono.md)."""

    def acc(x: float, u: float) -> float:
        return -max(x * math.sqrt(x) + beta * math.sqrt(x) * u, 0.0)

    r = impact_ode(acc, 1.0, h, 200.0)
    return r["e"], r["t_c"]


def kuwabara_kono_beta(a: float, k_h: float, r_star: float, m_star: float, v: float) -> float:
    """``beta = (3/2) A / T``, ``T = (m*^2 / (K^2 v))^(1/5)``, ``K = k_h sqrt(R*)``: the
    one number of a Kuwabara-Kono impact at speed v (m/s), A in s, k_h in Pa."""
    k = k_h * math.sqrt(r_star)
    return 1.5 * a / (m_star**2 / (k**2 * v)) ** 0.2


def fractional_l1_impact(
    k_h: float,
    c_f: float,
    alpha: float,
    r_star: float,
    m_star: float,
    v: float,
    dt: float,
    *,
    memory: int = 4000,
    gap_steps: float = 3.0,
    max_steps: int = 10**6,
) -> dict[str, float]:
    """Restitution and contact time of the fractional law's two-body impact, solved here
    independently of the engine, with the engine's time discretisation (same dt).

    ``m* x'' = -max(k_h sqrt(R* x) x + c_f sqrt(x) D^alpha x, 0)`` for x > 0 (x the
    overlap; 0 apart), ``D^alpha`` the Caputo derivative from contact onset by the L1
    scheme: ``D^alpha x_n = dt^-alpha / Gamma(2 - alpha) sum_{k=0}^{n-1} b_k
    (x_{n-k} - x_{n-k-1})``, ``b_k = (k+1)^(1-alpha) - k^(1-alpha)``, with x_0 = 0 at the
    last step before the first positive overlap and only the last ``memory`` differences
    kept. Time stepping: velocity Verlet (half kick, drift, force, half kick), the bodies
    starting ``gap_steps`` steps apart as in :func:`measure_impact`. Returns
    ``{"e", "t_c", "max_overlap"}``.
    """
    scale = dt**-alpha / math.gamma(2.0 - alpha)
    kk = np.arange(memory, dtype=float)
    b = (kk + 1.0) ** (1.0 - alpha) - kk ** (1.0 - alpha)
    b[0] = 1.0
    hist = np.zeros(max_steps + 2)  # overlaps since onset, x_0 = 0 first
    nh = 0

    def force(x: float) -> float:
        nonlocal nh
        if x <= 0.0:
            nh = 0
            return 0.0
        if nh == 0:
            nh = 1  # hist[0] = 0: the onset
        lo = max(0, nh - memory)
        older = np.diff(hist[lo:nh])[::-1]  # x_{n-1} - x_{n-2}, ... (newest first)
        d = scale * (b[0] * (x - hist[nh - 1]) + float(b[1 : 1 + older.size] @ older))
        hist[nh] = x
        nh += 1
        return max(k_h * math.sqrt(r_star * x) * x + c_f * math.sqrt(x) * d, 0.0)

    x, u = -gap_steps * v * dt, v  # u = dx/dt
    f = 0.0
    t_prev, x_prev = 0.0, x
    t_start = None
    xmax = 0.0
    for n in range(1, max_steps + 1):
        u -= 0.5 * dt * f / m_star
        x += dt * u
        f = force(x)
        u -= 0.5 * dt * f / m_star
        t = n * dt
        xmax = max(xmax, x)
        if t_start is None and x > 0.0 >= x_prev:
            t_start = t_prev + dt * (-x_prev) / (x - x_prev)
        if t_start is not None and x <= 0.0 < x_prev:
            t_end = t_prev + dt * x_prev / (x_prev - x)
            # the force is 0 from this step on: u is the velocity after
            return {"e": -u / v, "t_c": t_end - t_start, "max_overlap": xmax}
        t_prev, x_prev = t, x
    raise RuntimeError("the fractional impact did not end within max_steps")


def jkr_theory(e_star: float, w: float, r_star: float) -> dict[str, float]:
    """Closed forms of the JKR contact (Johnson, Kendall & Roberts 1971), work of adhesion
    w (J/m^2): pull-off force ``-(3/2) pi w R*`` (N, under load control: the smallest
    force), the separation overlap under displacement control
    ``delta_c = -(3/4) (pi^2 w^2 R* / E*^2)^(1/3)`` (m), the force at zero overlap
    ``-(4/3) pi w R*`` and the zero-load overlap ``a0^2/R* - sqrt(2 pi w a0/E*)`` with
    ``a0^3 = 9 pi w R*^2 / (2 E*)``."""
    a0 = (4.5 * math.pi * w * r_star**2 / e_star) ** (1.0 / 3.0)
    return {
        "f_pull_off": -1.5 * math.pi * w * r_star,
        "delta_c": -0.75 * (math.pi**2 * w**2 * r_star / e_star**2) ** (1.0 / 3.0),
        "f_zero_overlap": -4.0 / 3.0 * math.pi * w * r_star,
        "delta_zero_load": a0**2 / r_star - math.sqrt(2.0 * math.pi * w * a0 / e_star),
    }


def rabinovich_force(s: float, r_star: float, gamma_cos: float, volume: float) -> float:
    """Capillary force (N, attractive) of a bridge of volume V (m^3) at surface separation
    s >= 0 (m), Rabinovich et al., Langmuir 21, 10992 (2005), with the Derjaguin radius
    R*: ``4 pi R* gamma cos(theta) / (1 + s/(2 d))``,
    ``d = (s/2)(-1 + sqrt(1 + V/(pi R* s^2)))``."""
    f0 = 4.0 * math.pi * r_star * gamma_cos
    if s <= 0.0:
        return f0
    d = 0.5 * s * (-1.0 + math.sqrt(1.0 + volume / (math.pi * r_star * s * s)))
    return f0 / (1.0 + s / (2.0 * d))


def dissipation_measure(
    law_params: Mapping[str, Any],
    n_contacts: int,
    *,
    radius: float = 1.5e-3,
    mass: float = 1.414e-5,
    u_imp: float = -0.5,
    youngs_modulus: float = 7e10,
    poisson_ratio: float = 0.25,
    steps_per_contact: int = 2000,
    dt: float | None = None,
) -> dict[str, Any]:
    """Seed 004's measure of the impact energy dissipated over ``n_contacts`` contacts:
    ``epsilon = 1 - e_eff^2``, ``e_eff = sqrt(sum_k u_a,k^2) / (sqrt(n) |u_imp|)``, where
    ``u_a,k`` is the rebound speed of contact k and ``u_imp`` the first impact speed.

    One particle (default seed 004's: r = 1.5 mm, m = 1.414e-5 kg, so rho = m / (4/3 pi
    r^3), u_imp = -0.5 m/s) bounces between two parallel walls of its own material with no
    gravity: the rebound of contact k is the impact of contact k + 1, as for a particle
    bouncing on a floor, where the flight returns it at its rebound speed. The walls stand
    half a contact time of flight (at |u_imp|) apart beyond the particle. ``law_params``
    are ``Simulation.set_contact`` keywords; dt is t_c/steps_per_contact at |u_imp|
    (:func:`estimate_contact_time`) unless given.

    Returns ``{"epsilon", "e_eff", "impact_speeds", "rebound_speeds", "dt"}``. With a
    restitution e that does not depend on speed, contact k rebounds at e^k |u_imp|, so
    ``epsilon = 1 - (1/n) sum_{k=1..n} e^(2k)``, which is ``1 - e^2`` for n = 1.
    """
    if n_contacts < 1:
        raise ValueError(f"n_contacts must be at least 1, got {n_contacts}")
    if u_imp == 0.0:
        raise ValueError("u_imp must not be 0")
    density = mass / (4.0 / 3.0 * math.pi * radius**3)
    mat = Material("particle", density, youngs_modulus, poisson_ratio)
    body = Sphere(mat, radius, (0.0, 0.0, -abs(u_imp)))
    t_c = estimate_contact_time(law_params, body, Plane(mat))
    if dt is None:
        dt = t_c / steps_per_contact
    gap = 0.5 * abs(u_imp) * t_c
    height = 2.0 * radius + gap
    size = 10.0 * radius + height
    sim = Simulation(3, (-size, -size, -size), (size, size, size), dt=dt, threads=1)
    sim.add_material(mat.name, density, youngs_modulus, poisson_ratio)
    sim.set_contact(**dict(law_params))
    sim.add_wall([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], mat.name)
    sim.add_wall([0.0, 0.0, height], [0.0, 0.0, -1.0], mat.name)
    sim.add_particles(radius, [[0.0, 0.0, radius + 0.5 * gap]], [[0.0, 0.0, u_imp]])
    sim.prepare()

    def overlap() -> float:
        z = float(sim.positions[0, 2])
        return max(radius - z, radius - (height - z))

    impacts: list[float] = []
    rebounds: list[float] = []
    for _ in range(n_contacts):
        # free flight in one engine call up to a few steps before the touch
        v = abs(float(sim.velocities[0, 2]))
        if v == 0.0:
            break
        free = int(-overlap() / (v * dt)) - 3
        if free > 0:
            sim.run_steps(free)
        impacts.append(abs(float(sim.velocities[0, 2])))
        d_prev = overlap()
        touched = False
        for _ in range(200 * steps_per_contact):
            sim.run_steps(1)
            d = overlap()
            touched = touched or d > 0.0
            if touched and d <= 0.0 < d_prev:
                break
            d_prev = d
        else:
            break  # stuck: no rebound
        sim.run_steps(2)
        rebounds.append(abs(float(sim.velocities[0, 2])))
    n = len(rebounds)
    e_eff = math.sqrt(sum(u * u for u in rebounds) / n_contacts) / abs(u_imp)
    if n < n_contacts:
        rebounds += [0.0] * (n_contacts - n)
    return {
        "epsilon": 1.0 - e_eff**2,
        "e_eff": e_eff,
        "impact_speeds": impacts,
        "rebound_speeds": rebounds,
        "dt": dt,
    }


# ====================================================================== rows
@dataclass(frozen=True)
class Row:
    """One compared number. ``rel_error = |value - reference| / scale`` with scale
    ``|reference|`` unless the check names another (when the reference is 0); for a
    one-sided check (quantity written with < or >) ``rel_error`` is the relative
    violation of the bound (0 when it holds) and the tolerance is 0."""

    test: str
    quantity: str
    reference: float
    value: float
    rel_error: float
    tolerance: float
    passed: bool


ROW_KEYS = ("test", "quantity", "reference", "value", "rel_error", "tolerance", "passed")


class _Rows:
    """Row builder of one test."""

    def __init__(self, test: str) -> None:
        self.test = test
        self.rows: list[Row] = []

    def close(
        self,
        quantity: str,
        reference: float,
        value: float,
        tolerance: float,
        scale: float | None = None,
    ) -> float:
        den = abs(reference) if scale is None else abs(scale)
        err = abs(value - reference) / den if den > 0 else abs(value - reference)
        ok = bool(math.isfinite(err) and err <= tolerance)
        self.rows.append(
            Row(self.test, quantity, float(reference), float(value), float(err), tolerance, ok)
        )
        return value

    def bound(self, quantity: str, bound: float, value: float, above: bool, scale: float) -> None:
        """One-sided check: value > bound (above) or value < bound."""
        viol = (bound - value) if above else (value - bound)
        err = max(viol, 0.0) / abs(scale)
        ok = bool(math.isfinite(value) and err == 0.0 and value != bound)
        self.rows.append(Row(self.test, quantity, float(bound), float(value), err, 0.0, ok))


@dataclass
class _Ctx:
    quick: bool
    plots: Path | None

    def spc(self, full: int = 2000, quick: int = 400) -> int:
        """Steps per contact time."""
        return quick if self.quick else full

    def pick(self, full: Sequence[Any], quick: Sequence[Any]) -> Sequence[Any]:
        return quick if self.quick else full

    def figure(self, test: str, panels: list[dict[str, Any]]) -> None:
        """One PNG per test: panels of dict(title, xlabel, ylabel, series=[dict(x, y,
        label, style)])."""
        if self.plots is None:
            return
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.0), squeeze=False)
        for ax, p in zip(axes[0], panels, strict=True):
            for s in p["series"]:
                ax.plot(s["x"], s["y"], s.get("style", "-"), label=s.get("label"), ms=4)
            ax.set_title(p.get("title", ""), fontsize=10)
            ax.set_xlabel(p.get("xlabel", ""))
            ax.set_ylabel(p.get("ylabel", ""))
            ax.grid(alpha=0.3)
            if any(s.get("label") for s in p["series"]):
                ax.legend(fontsize=8)
        fig.suptitle(test, fontsize=11)
        fig.tight_layout()
        self.plots.mkdir(parents=True, exist_ok=True)
        fig.savefig(self.plots / f"{test}.png", dpi=110)
        plt.close(fig)


Check = Callable[[_Ctx], list[Row]]
#: The benchmark and seed tests, in the order they run: name -> function.
BENCHMARKS: dict[str, Check] = {}
#: The checks of each law: (family, name) -> function. Every law of
#: ``grainflow.models.MODELS`` has one (tests/test_verify.py checks that).
LAW_CHECKS: dict[tuple[str, str], Check] = {}


def benchmark(name: str) -> Callable[[Check], Check]:
    """Register a benchmark test under ``name``."""

    def deco(f: Check) -> Check:
        BENCHMARKS[name] = f
        return f

    return deco


def check_name(family: str, name: str) -> str:
    """The test name of a law's checks: ``law_<name>`` for the normal and tangential laws,
    ``law_<family>_<name>`` for the others (rolling, twisting, cohesion)."""
    return f"law_{name}" if family in ("normal", "tangential") else f"law_{family}_{name}"


def law_check(family: str, name: str) -> Callable[[Check], Check]:
    """Register the checks of the law ``family``/``name`` (test name :func:`check_name`)."""

    def deco(f: Check) -> Check:
        LAW_CHECKS[(family, name)] = f
        return f

    return deco


# ====================================================================== materials
# Chung & Ooi (2011), tests 1-4, as set up by the Yade implementation of these tests
# (gitlab.com/yade-dev/trunk merge request 933, scripts Test1.py - Test4.py).
GLASS = Material("glass", 2800.0, 4.8e10, 0.20)
LIMESTONE = Material("limestone", 2500.0, 2.0e10, 0.25)
AL_ALLOY_T2 = Material("al_alloy", 2699.0, 7.0e10, 0.30)
MG_ALLOY = Material("mg_alloy", 1800.0, 4.0e10, 0.35)
ALUMINA = Material("alumina", 4000.0, 3.8e11, 0.23)
CAST_IRON = Material("cast_iron", 7000.0, 1.0e11, 0.25)
AL_ALLOY = Material("al_alloy", 2700.0, 7.0e10, 0.33)
# Test 5 as set up in Kratos DEMApplication (test_examples/basic_benchmarks/benchmark5DEM.mdpa)
STEEL = Material("steel", 7850.0, 2.08e11, 0.30)
RIGID = 1e6  # a rigid plane: the sphere's material with E x 1e6
# The damping of the linear law sees the half-step velocity: its restitution error is
# first order in dt (about 1e-3 at t_c/400), so its checks run at t_c/4000 in both modes.
_LINEAR_SPC = 4000
# A damped sticking contact releases its tangential spring when F_n reaches 0, at a step:
# the final slip scatters by about 0.3 % at t_c/1000 and 2 % at t_c/400.
_NOSLIP_SPC = 2000
# The Kuwabara-Kono dashpot sees the half-step velocity too: t_c/2000 keeps its
# restitution within 1e-3 of the exact solution.
_KK_SPC = 2000
# Seed 004 prints e_r = 0,8: half a unit of its last digit is 0.05, 6.25 % of 0.8.
_SEED_E_TOL = 0.05 / 0.8


def _plane(m: Material) -> Plane:
    return Plane(m.stiffer(RIGID, m.name + "_plane"))


def _hertz(e: float | None = None, tangential: str = "none", mu: float = 0.0, **kw: Any):
    c: dict[str, Any] = {"normal": "hertz", "tangential": tangential, "friction": mu}
    if e is not None and e < 1.0:
        c["restitution"] = e
    c.update(kw)
    return c


def _hertz_curve(es: float, rs: float, ms: float, v: float) -> tuple[np.ndarray, np.ndarray]:
    """Undamped Hertz force against time (s, N) from the reduced ODE."""
    k = 4.0 / 3.0 * es * math.sqrt(rs)
    t_unit = (ms**2 / (k**2 * v)) ** 0.2
    c = reduced_hertz(0.0, 0.0, h=1e-3)
    d = v * t_unit * c["x"]
    return c["tau"] * t_unit, k * d**1.5


# ====================================================================== Chung & Ooi
def _normal_hertz_rows(
    rows: _Rows, label: str, imp: Impact, es: float, rs: float, ms: float, v: float
) -> None:
    th = hertz_theory(es, rs, ms, v)
    rows.close(f"{label}: contact time t_c (s)", th["t_c"], imp.contact_time, 0.01)
    rows.close(f"{label}: max overlap (m)", th["delta_max"], imp.max_overlap, 0.01)
    rows.close(f"{label}: max normal force (N)", th["f_max"], imp.max_force, 0.01)
    rows.close(f"{label}: restitution", 1.0, imp.restitution, 0.01)


def _hertz_panels(time_unit: str) -> list[dict[str, Any]]:
    """Empty force-time and force-overlap panels of the Hertz impact tests."""
    return [
        {
            "title": "force vs time",
            "xlabel": f"t ({time_unit})",
            "ylabel": "F_n (kN)",
            "series": [],
        },
        {"title": "force vs overlap", "xlabel": "overlap (um)", "ylabel": "F_n (kN)", "series": []},
    ]


def _add_hertz_series(
    panels: list[dict[str, Any]], name: str, imp: Impact, tt: Any, ff: Any, t_scale: float
) -> None:
    """One material's engine and Hertz curves on :func:`_hertz_panels` (time in the
    panels' unit: seconds times ``t_scale``)."""
    panels[0]["series"] += [
        {"x": imp.time * t_scale, "y": imp.force_normal / 1e3, "label": f"{name} engine"},
        {"x": tt * t_scale, "y": ff / 1e3, "style": "k:", "label": f"{name} Hertz"},
    ]
    panels[1]["series"].append({"x": imp.overlap * 1e6, "y": imp.force_normal / 1e3, "label": name})


@benchmark("co1_two_spheres")
def _co1(ctx: _Ctx) -> list[Row]:
    """Elastic normal impact of two identical spheres, R = 10 mm, 10 m/s each."""
    rows = _Rows("co1_two_spheres")
    panels = _hertz_panels("us")
    for mat in (GLASS, LIMESTONE):
        b = Sphere(mat, 0.010, (0.0, 0.0, -10.0))
        t = Sphere(mat, 0.010, (0.0, 0.0, 10.0))
        imp = measure_impact(_hertz(), b, t, steps_per_contact=ctx.spc())
        p = pair_properties(b, t)
        _normal_hertz_rows(rows, mat.name, imp, p["E_star"], p["R_star"], p["m_star"], 20.0)
        tt, ff = _hertz_curve(p["E_star"], p["R_star"], p["m_star"], 20.0)
        _add_hertz_series(panels, mat.name, imp, tt, ff, 1e6)
    ctx.figure(rows.test, panels)
    return rows.rows


@benchmark("co2_sphere_plane")
def _co2(ctx: _Ctx) -> list[Row]:
    """Elastic normal impact of a sphere (R = 0.1 m, 0.2 m/s) with a rigid plane."""
    rows = _Rows("co2_sphere_plane")
    panels = _hertz_panels("ms")
    for mat in (AL_ALLOY_T2, MG_ALLOY):
        b = Sphere(mat, 0.10, (0.0, 0.0, -0.2))
        imp = measure_impact(_hertz(), b, _plane(mat), steps_per_contact=ctx.spc())
        es = mat.youngs_modulus / (1.0 - mat.poisson_ratio**2)  # rigid plane
        _normal_hertz_rows(rows, mat.name, imp, es, b.radius, b.mass, 0.2)
        tt, ff = _hertz_curve(es, b.radius, b.mass, 0.2)
        _add_hertz_series(panels, mat.name, imp, tt, ff, 1e3)
    ctx.figure(rows.test, panels)
    return rows.rows


@benchmark("co3_restitution")
def _co3(ctx: _Ctx) -> list[Row]:
    """Normal impact on a rigid plane (R = 2.5 mm, 3.9 m/s) with restitution 0..1."""
    rows = _Rows("co3_restitution")
    es_set = ctx.pick((0.05, 0.2, 0.4, 0.6, 0.8, 1.0), (0.05, 0.5, 1.0))
    series: list[dict[str, Any]] = []
    for mat in (ALUMINA, CAST_IRON):
        got = []
        for e in es_set:
            b = Sphere(mat, 0.0025, (0.0, 0.0, -3.9))
            imp = measure_impact(_hertz(e), b, _plane(mat), steps_per_contact=ctx.spc())
            got.append(
                rows.close(f"{mat.name}: restitution, set e = {e:g}", e, imp.restitution, 0.01)
            )
        series.append({"x": es_set, "y": got, "style": "o", "label": mat.name})
    series.append({"x": [0, 1], "y": [0, 1], "style": "k:", "label": "measured = set"})
    ctx.figure(
        rows.test,
        [{"title": "restitution", "xlabel": "set e", "ylabel": "measured e", "series": series}],
    )
    return rows.rows


# Chung & Ooi (2011), test 4 figures (Al. oxide, Al. alloy), digitised in Kratos
# DEMApplication test_examples/basic_benchmarks/paper_data/benchmark4_graph1.dat (tangential
# restitution) and benchmark4_graph2.dat (rebound angular velocity, rad/s, sign of the
# paper's frame dropped): incident angle (deg) -> value.
_CO4_PAPER = {
    "alumina": {5: (0.948, 19.3), 10: (0.687, 213.0), 20: (0.616, 510.6)},
    "al_alloy": {5: (0.899, 35.3), 10: (0.671, 223.7), 20: (0.609, 519.1)},
}


@benchmark("co4_oblique_angle")
def _co4(ctx: _Ctx) -> list[Row]:
    """Oblique impact on a rigid plane at 3.9 m/s over incident angles; e = 0.98, mu = 0.092."""
    rows = _Rows("co4_oblique_angle")
    mu, e, v, r = 0.092, 0.98, 3.9, 0.0025
    angles = ctx.pick(
        (2, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50, 55, 60, 65, 70, 75, 80, 85),
        (2, 5, 10, 20, 45, 80),
    )
    law = _hertz(e, "mindlin", mu)
    w_scale = 2.5 * mu * (1 + e) * v / r  # sliding spin at grazing incidence
    panels: list[dict[str, Any]] = [
        {
            "title": "tangential restitution",
            "xlabel": "incident angle (deg)",
            "ylabel": "v_t'/v_t",
            "series": [],
        },
        {
            "title": "rebound angular velocity",
            "xlabel": "incident angle (deg)",
            "ylabel": "w' (rad/s)",
            "series": [],
        },
        {
            "title": "rebound angle of the contact point",
            "xlabel": "incident angle (deg)",
            "ylabel": "atan(slip'/v_n') (deg)",
            "series": [],
        },
    ]
    for mat in (ALUMINA, AL_ALLOY):
        plane = _plane(mat)
        ets, ws, rebs = [], [], []
        for th in angles:
            vt, vn = v * math.sin(math.radians(th)), v * math.cos(math.radians(th))
            b = Sphere(mat, r, (vt, 0.0, -vn))
            imp = measure_impact(law, b, plane, steps_per_contact=ctx.spc(1000, 400), record=False)
            et = imp.velocity_after[0] / vt
            w = imp.omega_after[1]
            ets.append(et)
            ws.append(w)
            rebs.append(math.degrees(math.atan2(imp.slip_after[0], imp.vn_after)))
            slide = vt / vn > 1.4 * 3.5 * mu * (1 + e)  # well inside gross sliding
            if slide:
                sol = sliding_solution(b, plane, mu, e)
                rows.close(
                    f"{mat.name} {th} deg (sliding): v_t'/v_t", sol["velocity"][0] / vt, et, 0.02
                )
                rows.close(f"{mat.name} {th} deg (sliding): w' (rad/s)", sol["omega"][1], w, 0.02)
            if th in _CO4_PAPER[mat.name]:
                p_et, p_w = _CO4_PAPER[mat.name][th]
                rows.close(f"{mat.name} {th} deg (sticking): v_t'/v_t vs paper", p_et, et, 0.03)
                rows.close(
                    f"{mat.name} {th} deg (sticking): w' vs paper (rad/s)",
                    p_w,
                    w,
                    0.03,
                    scale=w_scale,
                )
            if th == 2:
                r_ns = noslip_ratio_hertz(b, plane, e)
                rows.close(
                    f"{mat.name} 2 deg: v_t'/v_t vs no-slip limit",
                    1.0 + 2.0 / 7.0 * (r_ns - 1.0),
                    et,
                    0.01,
                )
        th_s = np.linspace(1, 89, 200)
        tan_s = np.tan(np.radians(th_s))
        et_s = 1 - mu * (1 + e) / tan_s
        ok = tan_s > 3.5 * mu * (1 + e)
        lab = mat.name
        panels[0]["series"].append({"x": angles, "y": ets, "style": "o-", "label": lab})
        panels[1]["series"].append({"x": angles, "y": ws, "style": "o-", "label": lab})
        panels[2]["series"].append({"x": angles, "y": rebs, "style": "o-", "label": lab})
        pa = sorted(_CO4_PAPER[mat.name].items())
        panels[0]["series"].append(
            {
                "x": [a for a, _ in pa],
                "y": [q[0] for _, q in pa],
                "style": "x",
                "label": f"{lab} paper",
            }
        )
        panels[1]["series"].append(
            {
                "x": [a for a, _ in pa],
                "y": [q[1] for _, q in pa],
                "style": "x",
                "label": f"{lab} paper",
            }
        )
    panels[0]["series"].append(
        {"x": th_s[ok], "y": et_s[ok], "style": "k:", "label": "gross sliding"}
    )
    panels[1]["series"].append(
        {
            "x": th_s[ok],
            "y": w_scale * np.cos(np.radians(th_s[ok])),
            "style": "k:",
            "label": "gross sliding",
        }
    )
    ctx.figure(rows.test, panels)
    return rows.rows


@benchmark("co5_oblique_tangential")
def _co5(ctx: _Ctx) -> list[Row]:
    """Oblique impact on a rigid plane at v_n = 5 m/s with varying tangential velocity
    (steel, R = 10 um, e = 1, mu = 0.3)."""
    rows = _Rows("co5_oblique_tangential")
    mu, e, vn, r = 0.3, 1.0, 5.0, 1e-5
    psis = ctx.pick((0.05, 0.35, 0.7, 1.0, 1.5, 2, 3, 4, 5, 6, 8, 10, 14, 20), (0.05, 2, 10, 20))
    plane = _plane(STEEL)
    law = _hertz(e, "mindlin", mu)
    recs, wns = [], []
    for psi in psis:
        b = Sphere(STEEL, r, (psi * mu * vn, 0.0, -vn))
        imp = measure_impact(law, b, plane, steps_per_contact=ctx.spc(1000, 400), record=False)
        rec = imp.slip_after[0] / (mu * imp.vn_after)
        wn = imp.omega_after[1] * r / (mu * vn)
        recs.append(rec)
        wns.append(wn)
        if psi >= 1.4 * 3.5 * (1 + e):
            rows.close(
                f"psi = {psi:g} (sliding): slip'/(mu v_n')", (psi - 3.5 * (1 + e)) / e, rec, 0.02
            )
            rows.close(f"psi = {psi:g} (sliding): w' R/(mu v_n)", 2.5 * (1 + e), wn, 0.02)
        if psi == 0.05:
            r_ns = noslip_ratio_hertz(b, plane, e)
            rows.close(
                "psi = 0.05: slip'/slip vs no-slip limit",
                r_ns,
                imp.slip_after[0] / imp.slip_before[0],
                0.01,
            )
    x = np.linspace(0.0, max(psis), 100)
    ctx.figure(
        rows.test,
        [
            {
                "title": "recoil of the contact point",
                "xlabel": "psi = v_t/(mu v_n)",
                "ylabel": "slip'/(mu v_n')",
                "series": [
                    {"x": psis, "y": recs, "style": "o-", "label": "engine"},
                    {"x": x, "y": (x - 3.5 * (1 + e)) / e, "style": "k:", "label": "gross sliding"},
                ],
            },
            {
                "title": "rebound angular velocity",
                "xlabel": "psi = v_t/(mu v_n)",
                "ylabel": "w' R/(mu v_n)",
                "series": [
                    {"x": psis, "y": wns, "style": "o-", "label": "engine"},
                    {
                        "x": x,
                        "y": np.full_like(x, 2.5 * (1 + e)),
                        "style": "k:",
                        "label": "gross sliding",
                    },
                ],
            },
        ],
    )
    return rows.rows


def _spin_runs(
    ctx: _Ctx,
    rows: _Rows,
    label: str,
    body_of: Callable[[float], Sphere],
    target_of: Callable[[float], Sphere | Plane],
    mu: float,
    e: float,
    vn: float,
    xs: Sequence[float],
) -> list[float]:
    """Impacts where the slip comes from spin: x = 3.5 mu (1+e) v_n / |slip|. Rows for
    the sliding regime (exact), the reversal just above x = 1 and the sticking limit."""
    law = _hertz(e, "mindlin", mu)
    betas = []
    for x in xs:
        s = 3.5 * mu * (1 + e) * vn / x
        b, t = body_of(s), target_of(s)
        spc = _NOSLIP_SPC if x >= 1e4 else ctx.spc(1000, 400)
        imp = measure_impact(law, b, t, steps_per_contact=spc, record=False)
        beta = -imp.slip_after[0] / imp.slip_before[0]
        betas.append(beta)
        if x <= 0.4:
            sol = sliding_solution(b, t, mu, e)
            rows.close(f"{label} x = {x:g} (sliding): beta", x - 1.0, beta, 0.02)
            rows.close(
                f"{label} x = {x:g} (sliding): w1' (rad/s)",
                sol["omega"][1],
                imp.omega_after[1],
                0.02,
            )
            rows.close(
                f"{label} x = {x:g} (sliding): v1_t' (m/s)",
                sol["velocity"][0],
                imp.velocity_after[0],
                0.02,
            )
        if x == 1.5:
            rows.bound(
                f"{label} x = 1.5: beta > 0 (reversal, paper +0.11)",
                0.0,
                beta,
                above=True,
                scale=1.0,
            )
        if x >= 1e4:
            rows.close(
                f"{label} x = {x:g}: beta vs no-slip limit",
                -noslip_ratio_hertz(b, t, e),
                beta,
                0.01,
            )
    return betas


@benchmark("co6_spinning_plane")
def _co6(ctx: _Ctx) -> list[Row]:
    """A spinning sphere (Al alloy, R = 0.1 m, v_n = 0.2 m/s) on a rigid plane; e = 0.5,
    mu = 0.4."""
    rows = _Rows("co6_spinning_plane")
    mu, e, vn, r = 0.4, 0.5, 0.2, 0.1
    xs = ctx.pick(
        (0.1, 0.2, 0.35, 0.6, 0.8, 1.0, 1.25, 1.5, 2, 3, 4, 6, 8, 12, 24, 1e5), (0.2, 1.5, 1e5)
    )
    plane = _plane(AL_ALLOY)
    betas = _spin_runs(
        ctx,
        rows,
        "plane",
        lambda s: Sphere(AL_ALLOY, r, (0, 0, -vn), (0, -s / r, 0)),
        lambda s: plane,
        mu,
        e,
        vn,
        xs,
    )
    _spin_figure(
        ctx,
        rows.test,
        {"engine": (xs, betas)},
        lambda: -noslip_ratio_hertz(Sphere(AL_ALLOY, r), plane, e),
    )
    return rows.rows


# Chung & Ooi (2011) test 6, digitised in Kratos DEMApplication
# tests/DEM3D_chung_ooi_tests/paper_data_5_to_8/benchmark8_graph1.dat ("Sphere vs rigid
# surface (Test 6)"): x = 3.5 mu (1+e) v_n / slip -> beta.
_CO6_PAPER = (
    (0.187, -0.815),
    (0.358, -0.626),
    (0.551, -0.439),
    (0.765, -0.238),
    (0.979, -0.017),
    (1.214, 0.096),
    (1.492, 0.111),
    (1.770, 0.090),
    (2.091, 0.058),
    (2.519, 0.006),
    (2.989, -0.049),
    (3.631, -0.103),
    (4.508, -0.139),
    (5.770, -0.162),
    (7.845, -0.204),
    (11.91, -0.259),
    (23.99, -0.339),
)


def _spin_figure(
    ctx: _Ctx, test: str, curves: dict[str, tuple], noslip: Callable[[], float]
) -> None:
    """beta against x, with the paper's test 6 curve, gross sliding and the no-slip limit."""
    if ctx.plots is None:
        return
    beta_noslip = noslip()
    series: list[dict[str, Any]] = []
    for lab, (xs, betas) in curves.items():
        keep = [i for i, x in enumerate(xs) if x <= 30]
        series.append(
            {"x": [xs[i] for i in keep], "y": [betas[i] for i in keep], "style": "o-", "label": lab}
        )
    series.append(
        {
            "x": [p[0] for p in _CO6_PAPER],
            "y": [p[1] for p in _CO6_PAPER],
            "style": "x",
            "label": "paper, test 6",
        }
    )
    x = np.linspace(0, 1, 20)
    series.append({"x": x, "y": x - 1, "style": "k:", "label": "gross sliding"})
    series.append(
        {"x": [0, 25], "y": [beta_noslip] * 2, "style": "k--", "label": "no-slip limit (x -> inf)"}
    )
    ctx.figure(
        test,
        [
            {
                "title": "rebound of the contact point",
                "xlabel": "x = 3.5 mu (1+e) v_n / slip",
                "ylabel": "beta = -slip'/slip",
                "series": series,
            }
        ],
    )


@benchmark("co7_spinning_pair")
def _co7(ctx: _Ctx) -> list[Row]:
    """Two identical spheres (Al alloy, R = 0.1 m, 0.2 m/s each) with spin; e = 0.5, mu = 0.4.
    (a) equal and opposite spins: no slip at the contact, spins unchanged; (b) equal spins:
    the surfaces slide, gross sliding solution."""
    rows = _Rows("co7_spinning_pair")
    mu, e, vn, r = 0.4, 0.5, 0.2, 0.1
    law = _hertz(e, "mindlin", mu)
    angles = ctx.pick((5, 15, 30, 45, 60, 75, 85), (15, 60))
    w_in, w_out, vt_out = [], [], []
    for th in angles:
        w = vn / r * math.tan(math.radians(th))
        b = Sphere(AL_ALLOY, r, (0, 0, -vn), (0, w, 0))
        t = Sphere(AL_ALLOY, r, (0, 0, vn), (0, -w, 0))
        imp = measure_impact(law, b, t, steps_per_contact=ctx.spc(1000, 400), record=False)
        w_in.append(w)
        w_out.append(imp.omega_after[1])
        vt_out.append(imp.velocity_after[0])
        rows.close(f"opposite spins w = {w:.3g}: w1'/w1", 1.0, imp.omega_after[1] / w, 1e-6)
        rows.close(
            f"opposite spins w = {w:.3g}: v1_t' (m/s)", 0.0, imp.velocity_after[0], 1e-6, scale=vn
        )
        rows.close(f"opposite spins w = {w:.3g}: restitution", e, imp.restitution, 0.01)
    # (b) the same spin on both: slip 2 w r; gross sliding for 2 w r > 3.5 mu (1+e) 2 v_n
    for x in ctx.pick((0.15, 0.3), (0.3,)):
        w = 3.5 * mu * (1 + e) * 2 * vn / x / (2 * r)
        b = Sphere(AL_ALLOY, r, (0, 0, -vn), (0, w, 0))
        t = Sphere(AL_ALLOY, r, (0, 0, vn), (0, w, 0))
        imp = measure_impact(law, b, t, steps_per_contact=ctx.spc(1000, 400), record=False)
        sol = sliding_solution(b, t, mu, e)
        rows.close(
            f"equal spins x = {x:g} (sliding): w1' (rad/s)",
            sol["omega"][1],
            imp.omega_after[1],
            0.02,
        )
        rows.close(
            f"equal spins x = {x:g} (sliding): w2' (rad/s)",
            sol["omega2"][1],
            imp.omega2_after[1],
            0.02,
        )
        rows.close(
            f"equal spins x = {x:g} (sliding): v1_t' (m/s)",
            sol["velocity"][0],
            imp.velocity_after[0],
            0.02,
        )
    ctx.figure(
        rows.test,
        [
            {
                "title": "opposite spins: final spin",
                "xlabel": "w (rad/s)",
                "ylabel": "w1' (rad/s)",
                "series": [
                    {"x": w_in, "y": w_out, "style": "o", "label": "engine"},
                    {"x": w_in, "y": w_in, "style": "k:", "label": "w' = w"},
                ],
            },
            {
                "title": "opposite spins: tangential velocity",
                "xlabel": "w (rad/s)",
                "ylabel": "v1_t' (m/s)",
                "series": [{"x": w_in, "y": vt_out, "style": "o"}],
            },
        ],
    )
    return rows.rows


@benchmark("co8_unequal_spheres")
def _co8(ctx: _Ctx) -> list[Row]:
    """A spinning sphere (Al alloy, R = 0.1 m, 0.2 m/s) on a larger sphere at rest (R = 0.5 m):
    case A same material, case B 1000 times denser and stiffer; e = 0.5, mu = 0.4."""
    rows = _Rows("co8_unequal_spheres")
    mu, e, vn, r = 0.4, 0.5, 0.2, 0.1
    heavy = Material(
        "al_alloy_heavy",
        AL_ALLOY.density * 1e3,
        AL_ALLOY.youngs_modulus * 1e3,
        AL_ALLOY.poisson_ratio,
    )
    xs = ctx.pick((0.1, 0.2, 0.35, 0.6, 1.0, 1.5, 2, 3, 4, 6, 12, 24, 1e5), (0.2, 1.5, 1e5))
    curves = {}
    for case, mat2 in (("case A", AL_ALLOY), ("case B", heavy)):
        curves[case] = (
            xs,
            _spin_runs(
                ctx,
                rows,
                case,
                lambda s: Sphere(AL_ALLOY, r, (0, 0, -vn), (0, -s / r, 0)),
                functools.partial(lambda s, m: Sphere(m, 0.5), m=mat2),
                mu,
                e,
                vn,
                xs,
            ),
        )
    # the normalised impact depends only on G*/E*, e and mu: the same as on the plane
    plane = _plane(AL_ALLOY)
    for x in ctx.pick((1.5, 4.0), (1.5,)):
        s = 3.5 * mu * (1 + e) * vn / x
        b = Sphere(AL_ALLOY, r, (0, 0, -vn), (0, -s / r, 0))
        law = _hertz(e, "mindlin", mu)
        ref = measure_impact(law, b, plane, steps_per_contact=ctx.spc(1000, 400), record=False)
        beta_p = -ref.slip_after[0] / ref.slip_before[0]
        for case, (cx, cb) in curves.items():
            if x in cx:
                rows.close(
                    f"{case} x = {x:g}: beta vs the rigid plane (similarity)",
                    beta_p,
                    cb[list(cx).index(x)],
                    0.02,
                    scale=1.0,
                )
    _spin_figure(ctx, rows.test, curves, lambda: -noslip_ratio_hertz(Sphere(AL_ALLOY, r), plane, e))
    return rows.rows


# ====================================================================== seeds
@benchmark("seed004_linear")
def _seed004(ctx: _Ctx) -> list[Row]:
    """Seed 004: linear law for two glass spheres, rho = 2700, r = 2.5 mm,
    k = 206221.61 kg/s^2, c = 0.608 kg/s: restitution 0.80."""
    rows = _Rows("seed004_linear")
    glass = Material("glass", 2700.0, 1e8, 0.3)
    k, c, r, v = 206221.61, 0.608, 2.5e-3, 0.1
    b = Sphere(glass, r, (0, 0, -v))
    t = Sphere(glass, r, (0, 0, v))
    ms = pair_properties(b, t)["m_star"]
    e_f, tc_f = linear_restitution(k, c, ms)
    imp = measure_impact(
        {"normal": "linear", "stiffness": k, "damping": c}, b, t, steps_per_contact=_LINEAR_SPC
    )
    rows.close("restitution, formula exp(-eta t_c)", 0.80, e_f, 0.01)
    rows.close("restitution, engine", 0.80, imp.restitution, 0.01)
    rows.close("restitution, engine vs formula", e_f, imp.restitution, 1e-3)
    rows.close("contact time (s), engine vs formula", tc_f, imp.contact_time, 1e-3)
    ctx.figure(
        rows.test,
        [
            {
                "title": "linear spring-dashpot",
                "xlabel": "t (us)",
                "ylabel": "F_n (N)",
                "series": [{"x": imp.time * 1e6, "y": imp.force_normal}],
            }
        ],
    )
    return rows.rows


@benchmark("seed001_units")
def _seed001(ctx: _Ctx) -> list[Row]:
    """Seed 001's dimensionless system: k_n = 1, gamma_n = 0.025 (printed 4e-3, see
    docs/verify.md), gamma_b = 0.0025 (printed 4e-4), diameters 0.5 and 1.5 (mean 1, ratio
    3), density 1: r ~ 0.855, t_c = 0.79, m_12 = 0.063, t_v ~ 5, t_b ~ 50."""
    rows = _Rows("seed001_units")
    # the primed (simulation) values and the unit conversion as printed
    rho_p, d_mean, k_p, g_n_p, g_b_p = 2000.0, 2.0, 1e5, 1e3, 1e2
    m_u = rho_p * d_mean**3
    t_u = math.sqrt(m_u / k_p)
    rows.close("t'_u = sqrt(m'_u / k'_n)", 0.4, t_u, 1e-12)
    g_n = g_n_p * t_u / m_u
    g_b = g_b_p * t_u / m_u
    # gamma_n implied by the printed r, t_c and m_12 (r = exp(-gamma_n t_c / (2 m_12)))
    rows.close(
        "gamma_n = gamma'_n t'_u/m'_u vs -2 m_12 ln(r)/t_c of the printed r, t_c, m_12",
        -2 * 0.063 * math.log(0.855) / 0.79,
        g_n,
        0.02,
    )
    unit = Material("unit", 1.0, 1.0, 0.3)  # density 1: m = pi/6 d^3
    big = Sphere(unit, 0.75, (0, 0, -0.05))
    small = Sphere(unit, 0.25, (0, 0, 0.05))
    m12 = pair_properties(big, small)["m_star"]
    rows.close(
        "m_12 of the largest and the smallest particle (engine masses)", 0.063, m12, 0.0005 / 0.063
    )
    imp = measure_impact(
        {"normal": "linear", "stiffness": 1.0, "damping": g_n},
        big,
        small,
        steps_per_contact=_LINEAR_SPC,
    )
    rows.close("restitution r (engine)", 0.855, imp.restitution, 0.0005 / 0.855)
    rows.close("contact duration t_c (engine)", 0.79, imp.contact_time, 0.005 / 0.79)
    rows.close("t'_c = t_c t'_u (engine)", 0.316, imp.contact_time * t_u, 0.0005 / 0.316)
    rows.close(
        "viscous time t_v = -t_c/ln r (engine) ~ 2 m_12/gamma_n",
        5.0,
        -imp.contact_time / math.log(imp.restitution),
        0.1,
    )
    # background damping: the seed's force -gamma_b v on a particle of mass 2 m_12 decays
    # with t_b = 2 m_12 / gamma_b; grainflow's force is -gamma_b' m v, so gamma_b' = gamma_b/m
    mass = 2 * m12
    d = (6 * mass / math.pi) ** (1 / 3)
    dt = 0.01
    sim = Simulation(
        3, (-10, -10, -10), (10, 10, 10), background_damping=g_b / mass, dt=dt, threads=1
    )
    sim.add_material("unit", 1.0, 1.0, 0.3)
    sim.set_contact("linear", stiffness=1.0)
    sim.add_particles(d / 2, [[0.0, 0.0, 0.0]], [[1e-3, 0.0, 0.0]])
    steps = 5000
    sim.run_steps(steps)
    v_end = float(sim.velocities[0, 0])
    rows.close(
        "background time t_b (engine decay of a free particle of mass 2 m_12)",
        50.0,
        -steps * dt / math.log(v_end / 1e-3),
        0.1,
    )
    ctx.figure(
        rows.test,
        [
            {
                "title": "largest-smallest collision (k_n = 1)",
                "xlabel": "t",
                "ylabel": "F_n",
                "series": [{"x": imp.time, "y": imp.force_normal}],
            }
        ],
    )
    return rows.rows


@benchmark("seed003_aluminium")
def _seed003(ctx: _Ctx) -> list[Row]:
    """Seed 003's example: aluminium beads (2.70 g/cc, D = 1.5 mm, E = 6e11 dyn/cm^2,
    sigma = 0.3) moving towards one another at 5 cm/s: k = 7e10 dyn/cm^(3/2),
    m = 4.77e-3 g, duration (printed 1.15e-5 s, see docs/verify.md)."""
    rows = _Rows("seed003_aluminium")
    al = Material("aluminium", 2700.0, 6e10, 0.3)
    v = 0.05  # relative speed, as in the seed's formula
    b = Sphere(al, 0.75e-3, (0, 0, -v / 2))
    t = Sphere(al, 0.75e-3, (0, 0, v / 2))
    imp = measure_impact(_hertz(), b, t, steps_per_contact=ctx.spc())
    sim_mass = b.mass
    rows.close("bead mass m (g)", 4.77e-3, sim_mass * 1e3, 0.005 / 4.77)
    k_seed = 0.8 * imp.max_force / imp.max_overlap**1.5  # F = (5/4) k delta^(3/2)
    rows.close("k = (4/5) F_max/delta_max^(3/2) (dyn/cm^(3/2))", 7e10, k_seed * 100.0, 0.5 / 7)
    p = pair_properties(b, t)
    th = hertz_theory(p["E_star"], p["R_star"], p["m_star"], v)
    rows.close(
        "contact duration (s) vs Hertz with m* = m/2 (printed 1.15e-5 uses m)",
        th["t_c"],
        imp.contact_time,
        0.01,
    )
    ctx.figure(
        rows.test,
        [
            {
                "title": "aluminium beads, 5 cm/s",
                "xlabel": "t (us)",
                "ylabel": "F_n (mN)",
                "series": [{"x": imp.time * 1e6, "y": imp.force_normal * 1e3}],
            }
        ],
    )
    return rows.rows


# ====================================================================== per law
_LAW_GLASS = Material("glass", 2500.0, 7e10, 0.25)
_K = 206221.61  # N/m, the seed 004 stiffness


def _pair(v: float = 0.1, r: float = 2.5e-3, m: Material = _LAW_GLASS) -> tuple[Sphere, Sphere]:
    return Sphere(m, r, (0, 0, -v / 2)), Sphere(m, r, (0, 0, v / 2))


def _sliding_rows(
    rows: _Rows, ctx: _Ctx, contact: dict[str, Any], e: float, mu: float
) -> dict[str, Any]:
    """An oblique impact on a plane at 75 deg, deep in gross sliding: rigid-body solution.
    Returns the figure panel of its tangential force against mu F_n."""
    v, r = 1.0, 2.5e-3
    th = math.radians(75)
    b = Sphere(_LAW_GLASS, r, (v * math.sin(th), 0, -v * math.cos(th)))
    plane = _plane(_LAW_GLASS)
    imp = measure_impact(contact, b, plane, steps_per_contact=ctx.spc())
    sol = sliding_solution(b, plane, mu, e)
    rows.close(
        "75 deg on a plane (sliding): v_t' (m/s)", sol["velocity"][0], imp.velocity_after[0], 0.02
    )
    rows.close("75 deg on a plane (sliding): w' (rad/s)", sol["omega"][1], imp.omega_after[1], 0.02)
    return {
        "title": "75 deg, gross sliding",
        "xlabel": "t (us)",
        "ylabel": "force (N)",
        "series": [
            {"x": imp.time * 1e6, "y": -imp.force_tangential[:, 0], "label": "-F_t"},
            {"x": imp.time * 1e6, "y": mu * imp.force_normal, "style": "k:", "label": "mu F_n"},
        ],
    }


@law_check("normal", "linear")
def _law_linear(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_linear")
    b, t = _pair()
    ms = pair_properties(b, t)["m_star"]
    imp = measure_impact({"normal": "linear", "stiffness": _K}, b, t, steps_per_contact=_LINEAR_SPC)
    rows.close("e = 1: kinetic energy after/before", 1.0, imp.energy_ratio, 1e-4)
    for e in ctx.pick((0.3, 0.8, 0.95), (0.5,)):
        imp = measure_impact(
            {"normal": "linear", "stiffness": _K, "restitution": e},
            b,
            t,
            steps_per_contact=_LINEAR_SPC,
        )
        rows.close(f"restitution = {e:g}: measured e", e, imp.restitution, 1e-3)
        k, c = linear_from_restitution(e, k=_K, m_eff=ms)
        rows.close(
            f"restitution = {e:g}: contact time (s)",
            linear_restitution(k, c, ms)[1],
            imp.contact_time,
            1e-3,
        )
    # the helpers: (e, t_c) -> (k, c) given as stiffness and damping
    k, c = linear_from_restitution(0.6, t_c=5e-5, m_eff=ms)
    imp = measure_impact(
        {"normal": "linear", "stiffness": k, "damping": c}, b, t, steps_per_contact=_LINEAR_SPC
    )
    rows.close("linear_from_restitution(0.6, t_c = 5e-5 s): e", 0.6, imp.restitution, 1e-3)
    rows.close("linear_from_restitution(0.6, t_c = 5e-5 s): t_c (s)", 5e-5, imp.contact_time, 1e-3)
    ctx.figure(
        rows.test,
        [
            {
                "title": "linear, k = 206221.61 N/m, c from (0.6, 50 us)",
                "xlabel": "t (us)",
                "ylabel": "F_n (N)",
                "series": [{"x": imp.time * 1e6, "y": imp.force_normal}],
            }
        ],
    )
    return rows.rows


@law_check("normal", "hertz")
def _law_hertz(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_hertz")
    b, t = _pair()
    imp = measure_impact(_hertz(), b, t, steps_per_contact=ctx.spc())
    rows.close("e = 1: kinetic energy after/before", 1.0, imp.energy_ratio, 1e-4)
    series: list[dict[str, Any]] = []
    for e in ctx.pick((0.3, 0.7), (0.7,)):
        for v in (0.05, 0.5):
            b, t = _pair(v)
            imp = measure_impact(_hertz(e), b, t, steps_per_contact=ctx.spc())
            rows.close(f"restitution = {e:g} at {v:g} m/s: measured e", e, imp.restitution, 0.01)
            series.append(
                {
                    "x": imp.time / imp.contact_time,
                    "y": imp.force_normal / imp.max_force,
                    "label": f"e = {e:g}, {v:g} m/s",
                }
            )
    # docs/laws/hertz.md table alpha -> e, by this module's own RK4 of the reduced equation
    for alpha, e in ((0.1663, 0.8), (0.5708, 0.5), (2.7799, 0.1)):
        rows.close(
            f"reduced equation: e(alpha = {alpha}) (docs table)",
            e,
            reduced_hertz(0.0, alpha, h=2e-4)["e"],
            1e-3,
        )
    ctx.figure(
        rows.test,
        [
            {
                "title": "damped Hertz: the same e at two speeds",
                "xlabel": "t / t_c",
                "ylabel": "F_n / F_max",
                "series": series,
            }
        ],
    )
    return rows.rows


@law_check("tangential", "none")
def _law_none(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_none")
    v, r = 1.0, 2.5e-3
    b = Sphere(_LAW_GLASS, r, (0.8 * v, 0, -0.6 * v), (0, 50.0, 0))
    imp = measure_impact(
        _hertz(0.8, "none", 0.5), b, _plane(_LAW_GLASS), steps_per_contact=ctx.spc()
    )
    rows.close("oblique spinning impact: v_t' (m/s)", 0.8 * v, imp.velocity_after[0], 1e-9)
    rows.close("oblique spinning impact: w' (rad/s)", 50.0, imp.omega_after[1], 1e-9)
    rows.close("oblique spinning impact: restitution", 0.8, imp.restitution, 0.01)
    ctx.figure(
        rows.test,
        [
            {
                "title": "oblique spinning impact, mu = 0.5 (unused)",
                "xlabel": "t (us)",
                "ylabel": "force (N)",
                "series": [
                    {"x": imp.time * 1e6, "y": imp.force_normal, "label": "F_n"},
                    {"x": imp.time * 1e6, "y": imp.force_tangential[:, 0], "label": "F_t"},
                ],
            }
        ],
    )
    return rows.rows


@law_check("tangential", "kinetic")
def _law_kinetic(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_kinetic")
    mu, e = 0.3, 0.8
    # c_t |v_t| far above mu F_n: the force is mu F_n throughout. (c_t must stay below about
    # 2 m_t / dt, m_t = 2/7 m: a larger c_t makes the explicit update overshoot.)
    panel = _sliding_rows(rows, ctx, _hertz(e, "kinetic", mu, tangential_damping=1e2), e, mu)
    ctx.figure(rows.test, [panel])
    return rows.rows


@law_check("tangential", "linear_history")
def _law_linear_history(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_linear_history")
    mu, e = 0.3, 0.8
    panel = _sliding_rows(
        rows,
        ctx,
        {
            "normal": "linear",
            "stiffness": _K,
            "restitution": e,
            "tangential": "linear_history",
            "friction": mu,
        },
        e,
        mu,
    )
    # sticking limit, elastic: the contact point oscillates with w_t = sqrt(k_t / m_t),
    # m_t = 2/7 m, during t_c = pi sqrt(m/k): slip'/slip = cos(w_t t_c)
    v, r = 0.5, 2.5e-3
    series: list[dict[str, Any]] = []
    for kt, label, given in (
        (2.0 / 7.0 * _K, "k_t = 2/7 k (default)", False),
        (_K / 7.0, "k_t = k/7", True),
    ):
        b = Sphere(_LAW_GLASS, r, (0.1 * v, 0, -v))
        contact = {
            "normal": "linear",
            "stiffness": _K,
            "tangential": "linear_history",
            "friction": 1e3,
        }
        if given:
            contact["tangential_stiffness"] = kt
        imp = measure_impact(contact, b, _plane(_LAW_GLASS), steps_per_contact=_LINEAR_SPC)
        ref = math.cos(math.sqrt(kt / (2.0 / 7.0 * b.mass)) * math.pi * math.sqrt(b.mass / _K))
        rows.close(
            f"sticking, {label}: slip'/slip = cos(w_t t_c)",
            ref,
            imp.slip_after[0] / imp.slip_before[0],
            0.01,
            scale=1.0,
        )
        series.append({"x": imp.time * 1e6, "y": imp.force_tangential[:, 0], "label": label})
    _sticking_figure(ctx, rows, panel, series)
    return rows.rows


def _sticking_figure(
    ctx: _Ctx, rows: _Rows, panel: dict[str, Any], series: list[dict[str, Any]]
) -> None:
    """The figure of a tangential-law check: its sliding panel and the tangential force
    of the sticking impacts."""
    ctx.figure(
        rows.test,
        [
            panel,
            {
                "title": "sticking (mu = 1000): tangential force",
                "xlabel": "t (us)",
                "ylabel": "F_t (N)",
                "series": series,
            },
        ],
    )


@law_check("tangential", "mindlin")
def _law_mindlin(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_mindlin")
    mu, e_s = 0.3, 0.8
    panel = _sliding_rows(rows, ctx, _hertz(e_s, "mindlin", mu), e_s, mu)
    v, r = 0.5, 2.5e-3
    series: list[dict[str, Any]] = []
    for e in (1.0, 0.5):
        b = Sphere(_LAW_GLASS, r, (0.1 * v, 0, -v))
        plane = _plane(_LAW_GLASS)
        imp = measure_impact(_hertz(e, "mindlin", 1e3), b, plane, steps_per_contact=_NOSLIP_SPC)
        rows.close(
            f"sticking (mu = 1000), e = {e:g}: slip'/slip vs reduced equation",
            noslip_ratio_hertz(b, plane, e),
            imp.slip_after[0] / imp.slip_before[0],
            0.01,
            scale=1.0,
        )
        series.append({"x": imp.time * 1e6, "y": imp.force_tangential[:, 0], "label": f"e = {e:g}"})
    _sticking_figure(ctx, rows, panel, series)
    return rows.rows


# ---------------------------------------------------------------- normal laws after hertz
_SOFT = Material("soft", 2500.0, 1e7, 0.3)  # for the adhesive laws: adhesion matters


def _e_star(m: Material, other: Material | None = None) -> float:
    o = m if other is None else other
    return effective_youngs(m.youngs_modulus, m.poisson_ratio, o.youngs_modulus, o.poisson_ratio)


def _on_plane(
    contact: Mapping[str, Any],
    r: float,
    mat: Material = _SOFT,
    *,
    overlap: float = 0.0,
    velocity: Sequence[float] = (0.0, 0.0, 0.0),
    omega: Sequence[float] = (0.0, 0.0, 0.0),
    gravity: float = 0.0,
    frozen: bool = False,
    dt: float | None = None,
) -> Simulation:
    """One sphere of radius r on the plane z = 0 (its own material), with an initial
    overlap (negative: a gap), in a box periodic in x and y; gravity along -z."""
    size = 40.0 * r
    sim = Simulation(
        3,
        (-size, -size, -size),
        (size, size, size),
        (True, True, False),
        gravity=(0.0, 0.0, -gravity),
        dt=dt,
        threads=1,
    )
    sim.add_material(mat.name, mat.density, mat.youngs_modulus, mat.poisson_ratio)
    sim.set_contact(**dict(contact))
    sim.add_wall([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], mat.name)
    sim.add_particles(r, [[0.0, 0.0, r - overlap]], [velocity], [omega], frozen=frozen)
    return sim


@law_check("normal", "kuwabara_kono")
def _law_kuwabara_kono(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_kuwabara_kono")
    a = 1e-6  # s
    es = []
    series: list[dict[str, Any]] = []
    for v in (0.05, 0.5):
        b, t = _pair(v)
        p = pair_properties(b, t)
        kh = 4.0 / 3.0 * p["E_star"]
        imp = measure_impact(
            {"normal": "kuwabara_kono", "dissipation_constant": a},
            b,
            t,
            steps_per_contact=_KK_SPC,
        )
        beta = kuwabara_kono_beta(a, kh, p["R_star"], p["m_star"], v)
        e_ref, tau_c = reduced_kuwabara_kono(beta)
        t_unit = (p["m_star"] ** 2 / ((kh * math.sqrt(p["R_star"])) ** 2 * v)) ** 0.2
        rows.close(
            f"{v:g} m/s (beta = {beta:.3f}): e vs its equation (RK4)", e_ref, imp.restitution, 2e-3
        )
        rows.close(
            f"{v:g} m/s: contact time (s) vs its equation", tau_c * t_unit, imp.contact_time, 2e-3
        )
        es.append(imp.restitution)
        series.append(
            {"x": imp.time * 1e6, "y": imp.force_normal / imp.max_force, "label": f"{v:g} m/s"}
        )
    rows.bound("e(0.5 m/s) < e(0.05 m/s) (falls with speed)", es[0], es[1], above=False, scale=1.0)
    # docs/laws/kuwabara_kono.md table, by this module's own RK4 of the reduced equation
    for beta, e in ((0.01, 0.9885), (0.2, 0.8010), (1.0, 0.3939)):
        rows.close(
            f"reduced equation: e(beta = {beta:g}) (docs table)",
            e,
            reduced_kuwabara_kono(beta)[0],
            1e-3,
        )
    ctx.figure(
        rows.test,
        [
            {
                "title": f"Kuwabara-Kono, A = {a:g} s",
                "xlabel": "t (us)",
                "ylabel": "F_n / F_max",
                "series": series,
            }
        ],
    )
    return rows.rows


def _hysteretic_time(k1: float, k2: float, m_star: float, v: float) -> float:
    """Contact time (overlap > 0) of the undamped hysteretic law without adhesion: a
    quarter period on each branch, then the drift through delta0 at e v."""
    e = math.sqrt(k1 / k2)
    d0 = (1.0 - k1 / k2) * v * math.sqrt(m_star / k1)
    return 0.5 * math.pi * (math.sqrt(m_star / k1) + math.sqrt(m_star / k2)) + d0 / (e * v)


def hysteretic_restitution(k1: float, k2: float, kc: float = 0.0) -> float:
    """Restitution of the hysteretic law (Luding 2008) without damping, any speed: the
    unloading branch returns (k1/k2) of the loading energy, and the adhesive branch takes
    (1/2) kc delta* delta0 of it, delta0 = (1 - k1/k2) delta_max,
    delta* = k2 delta0/(k2 + kc): ``e^2 = k1/k2 - kc k2 (1 - k1/k2)^2 / (k1 (k2 + kc))``."""
    q = k1 / k2
    return math.sqrt(q - kc * k2 * (1.0 - q) ** 2 / (k1 * (k2 + kc)))


@law_check("normal", "hysteretic")
def _law_hysteretic(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_hysteretic")
    k1, k2 = _K, _K / 0.64  # e = 0.8
    series: list[dict[str, Any]] = []
    for v in (0.05, 0.5):
        b, t = _pair(v)
        ms = pair_properties(b, t)["m_star"]
        contact = {"normal": "hysteretic", "stiffness": k1, "unloading_stiffness": k2}
        imp = measure_impact(contact, b, t, steps_per_contact=_LINEAR_SPC)
        rows.close(f"{v:g} m/s: e = sqrt(k1/k2)", math.sqrt(k1 / k2), imp.restitution, 1e-3)
        rows.close(
            f"{v:g} m/s: contact time (s), two quarter periods + drift through delta0",
            _hysteretic_time(k1, k2, ms, v),
            imp.contact_time,
            2e-3,
        )
        series.append({"x": imp.overlap * 1e6, "y": imp.force_normal, "label": f"{v:g} m/s"})
    kc = 0.1 * k1
    b, t = _pair(0.1)
    imp = measure_impact(
        {
            "normal": "hysteretic",
            "stiffness": k1,
            "unloading_stiffness": k2,
            "adhesive_stiffness": kc,
        },
        b,
        t,
        steps_per_contact=_LINEAR_SPC,
    )
    rows.close(
        "kc = 0.1 k1: e vs the energy of the branches",
        hysteretic_restitution(k1, k2, kc),
        imp.restitution,
        1e-3,
    )
    series.append({"x": imp.overlap * 1e6, "y": imp.force_normal, "label": "kc = 0.1 k1"})
    ctx.figure(
        rows.test,
        [
            {
                "title": "hysteretic: force vs overlap",
                "xlabel": "overlap (um)",
                "ylabel": "F_n (N)",
                "series": series,
            }
        ],
    )
    return rows.rows


def _settle(sim: Simulation, duration: float) -> float:
    """Run for duration (s); return the overlap of the sphere with the plane z = 0."""
    sim.run(duration)
    return float(sim.radii[0] - sim.positions[0, 2])


@law_check("normal", "dmt")
def _law_dmt(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_dmt")
    gamma, r = 0.05, 2.5e-3
    k = 4.0 / 3.0 * _e_star(_SOFT) * math.sqrt(r)  # rigid-free plane: the same material
    f_off = 4.0 * math.pi * gamma * r
    sim = _on_plane({"normal": "dmt", "surface_energy": gamma, "restitution": 0.3}, r, overlap=1e-7)
    rows.close(
        "no load: equilibrium overlap (m), K delta^(3/2) = 4 pi gamma R*",
        (f_off / k) ** (2.0 / 3.0),
        _settle(sim, 0.05),
        1e-3,
    )
    # a damped impact on the plane: the engine against this module's RK4 of the law
    e_set, v = 0.7, 0.05
    body = Sphere(_SOFT, r, (0, 0, -v))
    plane = Plane(_SOFT)
    ms = body.mass
    alpha = hertz_alpha(e_set)
    contact = {"normal": "dmt", "surface_energy": gamma, "restitution": e_set}
    imp = measure_impact(contact, body, plane, steps_per_contact=_KK_SPC)

    def acc(x: float, u: float) -> float:
        ks = k * math.sqrt(x)
        return -(max(ks * x + alpha * math.sqrt(ms * ks) * u, 0.0) - f_off) / ms

    tc = estimate_contact_time(contact, body, plane)
    ref = impact_ode(acc, v, tc / 4000, 50 * tc)
    rows.close(
        f"impact at {v:g} m/s, restitution = {e_set:g}: e vs its equation (RK4)",
        ref["e"],
        imp.restitution,
        5e-3,
    )
    rows.bound(
        f"impact at {v:g} m/s: e < {e_set:g} (adhesion takes energy)",
        e_set,
        imp.restitution,
        above=False,
        scale=1.0,
    )
    ctx.figure(
        rows.test,
        [
            {
                "title": "DMT impact on a plane",
                "xlabel": "overlap (um)",
                "ylabel": "F_n (mN)",
                "series": [{"x": imp.overlap * 1e6, "y": imp.force_normal * 1e3}],
            }
        ],
    )
    return rows.rows


@law_check("normal", "jkr")
def _law_jkr(ctx: _Ctx) -> list[Row]:
    """A frozen sphere drawn slowly off the plane (displacement control, no damping: the
    static JKR curve)."""
    rows = _Rows("law_jkr")
    gamma, r, v, dt = 0.05, 1e-3, 0.01, 1e-7
    w = 2.0 * gamma
    th = jkr_theory(_e_star(_SOFT), w, r)
    d0 = 2e-6
    sim = _on_plane(
        {"normal": "jkr", "surface_energy": gamma},
        r,
        overlap=d0,
        velocity=(0, 0, v),
        frozen=True,
        dt=dt,
    )
    sim.prepare()
    n = int((d0 - 1.3 * th["delta_c"]) / (v * dt))
    path = np.empty((n, 2))
    for k in range(n):
        sim.run_steps(1)
        path[k] = (r - sim.positions[0, 2], sim.array("force")[0, 2])
    rows.close(
        "pull-off force (N): min F = -(3/2) pi w R*",
        th["f_pull_off"],
        float(path[:, 1].min()),
        1e-3,
    )
    attached = path[path[:, 1] != 0.0]
    step = v * dt
    rows.close(
        "separation overlap delta_c (m): last attached overlap",
        th["delta_c"],
        float(attached[:, 0].min()),
        step / abs(th["delta_c"]) + 1e-4,
    )
    # force at delta = 0, interpolated along the path (descending overlap)
    i = int(np.argmax(path[:, 0] <= 0.0))
    d1, f1 = path[i - 1]
    d2, f2 = path[i]
    f0 = f1 + (f2 - f1) * d1 / (d1 - d2)
    rows.close("force at zero overlap (N) = -(4/3) pi w R*", th["f_zero_overlap"], f0, 1e-3)
    rows.close(
        "force after the neck broke (N)",
        0.0,
        float(path[-1, 1]),
        1e-12,
        scale=abs(th["f_pull_off"]),
    )
    # a damped sphere left on the plane comes to rest at the zero-load overlap
    rest = _on_plane(
        {"normal": "jkr", "surface_energy": gamma, "restitution": 0.3}, r, overlap=1e-7
    )
    rows.close(
        "zero-load overlap (m), a0^3 = 9 pi w R*^2/(2 E*)",
        th["delta_zero_load"],
        _settle(rest, 0.02),
        2e-3,
    )
    ctx.figure(
        rows.test,
        [
            {
                "title": "JKR, displacement control",
                "xlabel": "overlap (um)",
                "ylabel": "F_n (mN)",
                "series": [{"x": path[:, 0] * 1e6, "y": path[:, 1] * 1e3}],
            }
        ],
    )
    return rows.rows


@law_check("normal", "fractional")
def _law_fractional(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_fractional")
    # (a) alpha = 1: D^1 delta = d(delta)/dt, so c_f sqrt(delta) d(delta)/dt is the
    # Kuwabara-Kono dashpot (3/2) A k_h sqrt(R*) sqrt(delta) d(delta)/dt: A = c_f / (1.5 k_h
    # sqrt(R*)). The L1 difference (delta_n - delta_{n-1})/dt is the half-step velocity
    # of velocity Verlet, which the kuwabara_kono law uses.
    a = 1e-6
    v = 0.05
    b, t = _pair(v)
    p = pair_properties(b, t)
    kh, rs, ms = 4.0 / 3.0 * p["E_star"], p["R_star"], p["m_star"]
    c1 = 1.5 * a * kh * math.sqrt(rs)
    one = {"normal": "fractional", "fractional_order": 1.0, "fractional_damping": c1}
    imp1 = measure_impact(one, b, t, steps_per_contact=_KK_SPC)
    kk = measure_impact(
        {"normal": "kuwabara_kono", "dissipation_constant": a}, b, t, steps_per_contact=_KK_SPC
    )
    e_kk = reduced_kuwabara_kono(kuwabara_kono_beta(a, kh, rs, ms, v))[0]
    rows.close(
        f"alpha = 1, c_f = (3/2) A k_h sqrt(R*), A = {a:g} s: e vs Kuwabara-Kono (RK4)",
        e_kk,
        imp1.restitution,
        2e-3,
    )
    rows.close(
        "alpha = 1: e vs the engine's kuwabara_kono law (same dt)",
        kk.restitution,
        imp1.restitution,
        1e-6,
    )
    # (b) alpha in (0, 1): against this module's own L1 solution at the same dt
    v = 0.1
    b, t = _pair(v)
    series: list[dict[str, Any]] = []
    cases = ctx.pick(
        ((0.5, 1e6, 4000), (0.2, 3e7, 4000), (0.5, 1e6, 100)), ((0.5, 1e6, 4000), (0.5, 1e6, 100))
    )
    for alpha, cf, mem in cases:
        contact = {
            "normal": "fractional",
            "fractional_order": alpha,
            "fractional_damping": cf,
            "fractional_memory": mem,
        }
        imp = measure_impact(contact, b, t, steps_per_contact=ctx.spc(2000, 400))
        ref = fractional_l1_impact(kh, cf, alpha, rs, ms, v, imp.dt, memory=mem)
        label = f"alpha = {alpha:g}, c_f = {cf:g}, L = {mem}"
        rows.close(f"{label}: e vs own L1 solution (same dt)", ref["e"], imp.restitution, 1e-6)
        rows.close(
            f"{label}: contact time (s) vs own L1 solution", ref["t_c"], imp.contact_time, 1e-6
        )
        if mem == 4000:
            fine = fractional_l1_impact(kh, cf, alpha, rs, ms, v, imp.dt / 5, memory=5 * mem)
            rows.close(
                f"{label}: e vs own L1 solution at dt/5 (converged)",
                fine["e"],
                imp.restitution,
                1e-3,
            )
            series.append(
                {"x": imp.time * 1e6, "y": imp.force_normal, "label": f"alpha = {alpha:g}"}
            )
    ctx.figure(
        rows.test,
        [
            {
                "title": "fractional law, 0.1 m/s",
                "xlabel": "t (us)",
                "ylabel": "F_n (N)",
                "series": series,
            }
        ],
    )
    return rows.rows


# ---------------------------------------------------------------- cohesion, attraction
@law_check("cohesion", "constant")
def _law_cohesion_constant(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_cohesion_constant")
    fc, r = 1e-3, 2.5e-3
    k_lin = 1e4
    for normal, extra, ref in (
        ("hertz", {}, (fc / (4.0 / 3.0 * _e_star(_SOFT) * math.sqrt(r))) ** (2.0 / 3.0)),
        ("linear", {"stiffness": k_lin}, fc / k_lin),
    ):
        sim = _on_plane(
            {"normal": normal, "cohesion_force": fc, "restitution": 0.3, **extra}, r, overlap=1e-7
        )
        rows.close(
            f"{normal}: balance overlap (m), F_law(delta) = F_c", ref, _settle(sim, 0.05), 1e-3
        )
    from grainflow.scenario import parse_scenario

    text = (
        "duration = 0.001\n[domain]\nlo = [0, 0, 0]\nhi = [0.01, 0.01, 0.01]\n"
        "[gravity]\nacceleration = [0, 0, -9.81]\n"
        '[[materials]]\nname = "a"\ndensity = 2500.0\nyoungs_modulus = 1e7\n'
        '[contact]\nnormal = "hertz"\nrestitution = 0.5\ncohesion_weight_ratio = 20\n'
        '[[particles]]\nkind = "list"\nradius = [0.001]\nposition = [[0.005, 0.005, 0.005]]\n'
    )
    sc = parse_scenario(text)
    m = 2500.0 * 4.0 / 3.0 * math.pi * 1e-9
    rows.close(
        "cohesion_weight_ratio = 20: F_c = K m g (N)",
        20 * m * 9.81,
        sc.sim.contact["cohesion_force"],
        1e-12,
    )
    return rows.rows


def _frozen_pair(gap: float, r: float, v_apart: float, dt: float, **contact: Any) -> Simulation:
    """Two frozen spheres of radius r, the second receding at v_apart along +x."""
    size = 40.0 * r
    sim = Simulation(3, (-size, -size, -size), (size, size, size), dt=dt, threads=1)
    sim.add_material(_SOFT.name, _SOFT.density, _SOFT.youngs_modulus, _SOFT.poisson_ratio)
    sim.set_contact("hertz", restitution=0.5, **contact)
    sim.add_particles(
        r, [[0.0, 0.0, 0.0], [2 * r + gap, 0.0, 0.0]], [[0, 0, 0], [v_apart, 0, 0]], frozen=True
    )
    return sim


@law_check("cohesion", "capillary")
def _law_cohesion_capillary(ctx: _Ctx) -> list[Row]:
    """Two frozen spheres (r = 1 mm) start in contact, so the bridge forms, then one
    recedes at 0.1 m/s: the force on the other against Rabinovich (2005) step by step."""
    rows = _Rows("law_cohesion_capillary")
    gamma, theta, vol, r, v, dt = 0.0725, 20.0, 1e-12, 1e-3, 0.1, 1e-6  # water
    th = math.radians(theta)
    s_rupt = (1.0 + 0.5 * th) * vol ** (1.0 / 3.0)
    rs = 0.5 * r
    keys = {"surface_tension": gamma, "contact_angle": theta, "bridge_volume": vol}
    sim = _frozen_pair(-1e-6, r, v, dt, **keys)
    sim.prepare()
    n = int((1e-6 + 1.1 * s_rupt) / (v * dt))
    path = np.empty((n, 2))
    for k in range(n):
        sim.run_steps(1)
        x = sim.positions
        path[k] = (float(x[1, 0] - x[0, 0] - 2 * r), float(sim.array("force")[0, 0]))
    gc = gamma * math.cos(th)
    for frac in (0.05, 0.3, 0.9):
        k = int(np.argmin(np.abs(path[:, 0] - frac * s_rupt)))
        s = path[k, 0]
        rows.close(
            f"force (N) at s = {s / s_rupt:.2f} s_rupt vs Rabinovich",
            rabinovich_force(s, rs, gc, vol),
            path[k, 1],
            1e-9,
        )
    held = path[(path[:, 0] > 0) & (path[:, 1] != 0.0)]
    rows.close(
        "rupture (m): the last separation with a bridge vs (1 + theta/2) V^(1/3)",
        s_rupt,
        float(held[:, 0].max()),
        v * dt / s_rupt,
    )
    rows.close(
        "force (N) after rupture", 0.0, float(path[-1, 1]), 1e-12, scale=4 * math.pi * rs * gc
    )
    never = _frozen_pair(0.5 * s_rupt, r, 0.0, dt, **keys)
    never.run_steps(3)
    rows.close(
        "a pair that never touched: force (N) at 0.5 s_rupt",
        0.0,
        float(never.array("force")[0, 0]),
        1e-12,
        scale=4 * math.pi * rs * gc,
    )
    s_axis = np.linspace(1e-9, s_rupt, 200)
    ctx.figure(
        rows.test,
        [
            {
                "title": "capillary bridge, V = 1e-12 m^3, theta = 20 deg",
                "xlabel": "s (um)",
                "ylabel": "F (mN)",
                "series": [
                    {"x": path[:, 0] * 1e6, "y": path[:, 1] * 1e3, "label": "engine"},
                    {
                        "x": s_axis * 1e6,
                        "y": [rabinovich_force(s, rs, gc, vol) * 1e3 for s in s_axis],
                        "style": "k:",
                        "label": "Rabinovich",
                    },
                ],
            }
        ],
    )
    return rows.rows


@law_check("cohesion", "van_der_waals")
def _law_cohesion_van_der_waals(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_cohesion_van_der_waals")
    a, cut, smin, r = 1e-19, 1e-6, 4e-10, 1e-3
    rs = 0.5 * r
    for gap, ref, label in (
        (1e-7, a * rs / (6 * 1e-7**2), "A R*/(6 s^2)"),
        (1e-8, a * rs / (6 * 1e-8**2), "A R*/(6 s^2)"),
        (2e-10, a * rs / (6 * smin**2), "below s_min: A R*/(6 s_min^2)"),
    ):
        sim = _frozen_pair(gap, r, 0.0, 1e-6, hamaker_constant=a, vdw_cutoff=cut)
        sim.run_steps(1)
        rows.close(
            f"s = {gap:g} m: force (N) = {label}", ref, float(sim.array("force")[0, 0]), 1e-9
        )
    sim = _frozen_pair(2e-6, r, 0.0, 1e-6, hamaker_constant=a, vdw_cutoff=cut)
    sim.run_steps(1)
    rows.close(
        "s = 2e-6 m (beyond the cut-off): force (N)",
        0.0,
        float(sim.array("force")[0, 0]),
        1e-12,
        scale=a * rs / (6 * cut**2),
    )
    return rows.rows


# ---------------------------------------------------------------- rolling, twisting
_G = 9.81


def _rolling_rate(ctx: _Ctx, rolling: str, mu_r: float, **extra: Any) -> float:
    """dv/dt (m/s^2) of a sphere (r = 1 mm) rolling without slip at 0.2 m/s on a plane
    (hertz, restitution 0.5, mindlin, mu = 0.5, g = 9.81), after 20 ms of settling."""
    r = 1e-3
    contact = {
        "normal": "hertz",
        "restitution": 0.5,
        "tangential": "mindlin",
        "friction": 0.5,
        "rolling": rolling,
        "rolling_friction": mu_r,
        **extra,
    }
    sim = _on_plane(
        contact, r, overlap=2e-7, velocity=(0.2, 0, 0), omega=(0, 0.2 / r, 0), gravity=_G
    )
    sim.run(0.02)
    v1, t1 = float(sim.velocities[0, 0]), sim.time
    sim.run(0.05 if ctx.quick else 0.1)
    return (float(sim.velocities[0, 0]) - v1) / (sim.time - t1)


@law_check("rolling", "none")
def _law_rolling_none(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_rolling_none")
    rows.close(
        "rolling sphere: dv/dt (m/s^2), scale g",
        0.0,
        _rolling_rate(ctx, "none", 0.0),
        1e-4,
        scale=_G,
    )
    return rows.rows


@law_check("rolling", "constant")
def _law_rolling_constant(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_rolling_constant")
    mu_r = 0.05
    rows.close(
        f"mu_r = {mu_r:g}: dv/dt (m/s^2) = -(5/7) mu_r g",
        -5.0 / 7.0 * mu_r * _G,
        _rolling_rate(ctx, "constant", mu_r),
        0.02,
    )
    return rows.rows


@law_check("rolling", "spring")
def _law_rolling_spring(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_rolling_spring")
    mu_r = 0.05
    rows.close(
        f"mu_r = {mu_r:g}, k_r = 1e-4 N m/rad (plastic): dv/dt (m/s^2) = -(5/7) mu_r g",
        -5.0 / 7.0 * mu_r * _G,
        _rolling_rate(ctx, "spring", mu_r, rolling_stiffness=1e-4),
        0.02,
    )
    return rows.rows


def _twist_rate(twisting: str, mu_tw: float, **extra: Any) -> float:
    """dw_z/dt (rad/s^2) of a sphere (r = 1 mm) spinning at 50 rad/s about the normal of
    a plane under gravity, after 5 ms."""
    r = 1e-3
    contact = {
        "normal": "hertz",
        "restitution": 0.5,
        "tangential": "mindlin",
        "friction": 0.5,
        "twisting": twisting,
        "twisting_friction": mu_tw,
        **extra,
    }
    sim = _on_plane(contact, r, overlap=2e-7, omega=(0, 0, 50.0), gravity=_G)
    sim.run(0.005)
    w1, t1 = float(sim.angular_velocities[0, 2]), sim.time
    sim.run(0.005)
    return (float(sim.angular_velocities[0, 2]) - w1) / (sim.time - t1)


@law_check("twisting", "none")
def _law_twisting_none(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_twisting_none")
    rows.close(
        "spin about the normal: dw/dt (rad/s^2), scale g/R",
        0.0,
        _twist_rate("none", 0.0),
        1e-6,
        scale=_G / 1e-3,
    )
    return rows.rows


@law_check("twisting", "spring")
def _law_twisting_spring(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_twisting_spring")
    mu_tw, r = 0.1, 1e-3
    rows.close(
        f"mu_tw = {mu_tw:g}, k_tw = 1e-5 N m/rad (sliding): dw/dt (rad/s^2) = -(5/2) mu_tw g / R",
        -2.5 * mu_tw * _G / r,
        _twist_rate("spring", mu_tw, twisting_stiffness=1e-5),
        0.02,
    )
    return rows.rows


# ====================================================================== seed 004, models
def _seed004_pair(v: float = 1.0) -> tuple[Sphere, Sphere]:
    glass = Material("glass", 2700.0, 1e8, 0.3)
    return Sphere(glass, 2.5e-3, (0, 0, -v / 2)), Sphere(glass, 2.5e-3, (0, 0, v / 2))


@benchmark("seed004_models")
def _seed004_models(ctx: _Ctx) -> list[Row]:
    """Seed 004's glass pair (rho = 2700, r = 2.5 mm, impact speed 1 m/s, read as the
    relative normal speed) with its non-linear and hysteretic coefficients, which the
    seed says all give e_r = 0.8 (and t_coll = 5.98e-5 s, see docs/verify.md)."""
    rows = _Rows("seed004_models")
    b, t = _seed004_pair()
    p = pair_properties(b, t)
    rs, ms = p["R_star"], p["m_star"]
    # non-linear: F = k~ delta^(3/2) + c~ delta^(1/2) d(delta)/dt, our kuwabara_kono with
    # k_h = k~/sqrt(R*) and (3/2) A k_h sqrt(R*) = c~, A = c~/(1.5 k~)
    kt, ct = 5.028e7, 191.021
    contact = {
        "normal": "kuwabara_kono",
        "stiffness": kt / math.sqrt(rs),
        "dissipation_constant": ct / (1.5 * kt),
    }
    imp = measure_impact(contact, b, t, steps_per_contact=_KK_SPC)

    def acc(x: float, u: float) -> float:
        return -max(kt * x * math.sqrt(x) + ct * math.sqrt(x) * u, 0.0) / ms

    tc = estimate_contact_time(contact, b, t)
    ref = impact_ode(acc, 1.0, tc / 4000, 50 * tc)
    rows.close("non-linear: e, engine vs its equation (RK4)", ref["e"], imp.restitution, 2e-3)
    rows.close(
        "non-linear: e_r, engine vs the seed's 0.8 (printed 0,8)", 0.8, imp.restitution, _SEED_E_TOL
    )
    # hysteretic: e = sqrt(k/k*)
    k, ks = 182932.79, 285832.48
    imp_h = measure_impact(
        {"normal": "hysteretic", "stiffness": k, "unloading_stiffness": ks},
        b,
        t,
        steps_per_contact=_LINEAR_SPC,
    )
    rows.close("hysteretic: e, engine vs sqrt(k/k*)", math.sqrt(k / ks), imp_h.restitution, 1e-3)
    rows.close("hysteretic: e_r, engine vs the seed's 0.8", 0.8, imp_h.restitution, 0.01)
    # fractional (non-linear form): the same k~ and c_f = c~; the seed's e_r = 0.8 is not
    # reproduced (the engine and the equation give e = 0.999996), see docs/verify.md
    kf = kt / math.sqrt(rs)
    cf, alpha = 416.152, 0.103
    imp_f = measure_impact(
        {
            "normal": "fractional",
            "stiffness": kf,
            "fractional_order": alpha,
            "fractional_damping": cf,
        },
        b,
        t,
        steps_per_contact=ctx.spc(2000, 400),
    )
    ref_f = fractional_l1_impact(kf, cf, alpha, rs, ms, 1.0, imp_f.dt)
    rows.close(
        "fractional: e, engine vs own L1 solution (same dt)", ref_f["e"], imp_f.restitution, 1e-6
    )
    ctx.figure(
        rows.test,
        [
            {
                "title": "seed 004 glass pair, 1 m/s",
                "xlabel": "t (us)",
                "ylabel": "F_n (N)",
                "series": [
                    {
                        "x": imp.time * 1e6,
                        "y": imp.force_normal,
                        "label": "non-linear (kuwabara_kono)",
                    },
                    {"x": imp_h.time * 1e6, "y": imp_h.force_normal, "label": "hysteretic"},
                ],
            }
        ],
    )
    return rows.rows


@benchmark("seed004_dissipation")
def _seed004_dissipation(ctx: _Ctx) -> list[Row]:
    """Seed 004's dissipation measure epsilon = 1 - e_eff^2 over repeated contacts of its
    particle (r = 1.5 mm, m = 1.414e-5 kg, u_imp = -0.5 m/s) with a wall, linear law
    (the seed 004 k and c)."""
    rows = _Rows("seed004_dissipation")
    law = {"normal": "linear", "stiffness": 206221.61, "damping": 0.608}
    e = linear_restitution(206221.61, 0.608, 1.414e-5)[0]
    for n in ctx.pick((1, 5), (1, 3)):
        d = dissipation_measure(law, n, steps_per_contact=ctx.spc(_LINEAR_SPC, 2000))
        ref = 1.0 - sum(e ** (2 * k) for k in range(1, n + 1)) / n
        label = "1 - e^2" if n == 1 else "1 - (1/n) sum e^(2k)"
        rows.close(f"linear, n = {n}: epsilon = {label}", ref, d["epsilon"], 1e-3)
    return rows.rows


# ====================================================================== suite
def run_suite(
    quick: bool = False,
    plots: str | Path | None = None,
    only: Sequence[str] | None = None,
    progress: Callable[[str, float], None] | None = None,
) -> list[Row]:
    """Run every benchmark and every law's checks; one :class:`Row` per compared number.

    quick: fewer angles and speeds, coarser time steps (still within the tolerances).
    plots: a folder for one PNG per test. only: run just these test names.
    progress: called with (test name, seconds) after each test.
    """
    ctx = _Ctx(quick, None if plots is None else Path(plots))
    tests: list[tuple[str, Check]] = list(BENCHMARKS.items()) + [
        (check_name(family, name), f) for (family, name), f in LAW_CHECKS.items()
    ]
    rows: list[Row] = []
    for name, f in tests:
        if only is not None and name not in only:
            continue
        t0 = time.perf_counter()
        rows += f(ctx)
        if progress is not None:
            progress(name, time.perf_counter() - t0)
    return rows


def format_table(rows: Sequence[Row]) -> str:
    """The rows as a plain-text table."""
    head = ("test", "quantity", "reference", "value", "rel. error", "tolerance", "result")
    body = [
        (
            r.test,
            r.quantity,
            f"{r.reference:.6g}",
            f"{r.value:.6g}",
            f"{r.rel_error:.2e}",
            f"{r.tolerance:.1e}",
            "PASS" if r.passed else "FAIL",
        )
        for r in rows
    ]
    w = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    line = "  ".join("-" * n for n in w)
    out = ["  ".join(h.ljust(n) for h, n in zip(head, w, strict=True)), line]
    out += ["  ".join(c.ljust(n) for c, n in zip(x, w, strict=True)) for x in body]
    n_fail = sum(not r.passed for r in rows)
    out.append(line)
    out.append(f"{len(rows)} checks, {len(rows) - n_fail} passed, {n_fail} failed")
    return "\n".join(out)


def _json_number(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def write_json(rows: Sequence[Row], path: str | Path) -> None:
    """Write the rows as a JSON list of objects with exactly the keys of :class:`Row`
    (non-finite numbers as null)."""
    data = [{k: _json_number(v) for k, v in asdict(r).items()} for r in rows]
    Path(path).write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
