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
    "law_check",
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
    at the impact speed, or the damped linear oscillator's half period."""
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
    r2 = 0.0 if wall else target.radius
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


def law_check(family: str, name: str) -> Callable[[Check], Check]:
    """Register the checks of the law ``family``/``name`` (test name ``law_<name>``)."""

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


@benchmark("co1_two_spheres")
def _co1(ctx: _Ctx) -> list[Row]:
    """Elastic normal impact of two identical spheres, R = 10 mm, 10 m/s each."""
    rows = _Rows("co1_two_spheres")
    panels: list[dict[str, Any]] = [
        {"title": "force vs time", "xlabel": "t (us)", "ylabel": "F_n (kN)", "series": []},
        {"title": "force vs overlap", "xlabel": "overlap (um)", "ylabel": "F_n (kN)", "series": []},
    ]
    for mat in (GLASS, LIMESTONE):
        b = Sphere(mat, 0.010, (0.0, 0.0, -10.0))
        t = Sphere(mat, 0.010, (0.0, 0.0, 10.0))
        imp = measure_impact(_hertz(), b, t, steps_per_contact=ctx.spc())
        p = pair_properties(b, t)
        _normal_hertz_rows(rows, mat.name, imp, p["E_star"], p["R_star"], p["m_star"], 20.0)
        tt, ff = _hertz_curve(p["E_star"], p["R_star"], p["m_star"], 20.0)
        panels[0]["series"] += [
            {"x": imp.time * 1e6, "y": imp.force_normal / 1e3, "label": f"{mat.name} engine"},
            {"x": tt * 1e6, "y": ff / 1e3, "style": "k:", "label": f"{mat.name} Hertz"},
        ]
        panels[1]["series"].append(
            {"x": imp.overlap * 1e6, "y": imp.force_normal / 1e3, "label": mat.name}
        )
    ctx.figure(rows.test, panels)
    return rows.rows


@benchmark("co2_sphere_plane")
def _co2(ctx: _Ctx) -> list[Row]:
    """Elastic normal impact of a sphere (R = 0.1 m, 0.2 m/s) with a rigid plane."""
    rows = _Rows("co2_sphere_plane")
    panels: list[dict[str, Any]] = [
        {"title": "force vs time", "xlabel": "t (ms)", "ylabel": "F_n (kN)", "series": []},
        {"title": "force vs overlap", "xlabel": "overlap (um)", "ylabel": "F_n (kN)", "series": []},
    ]
    for mat in (AL_ALLOY_T2, MG_ALLOY):
        b = Sphere(mat, 0.10, (0.0, 0.0, -0.2))
        imp = measure_impact(_hertz(), b, _plane(mat), steps_per_contact=ctx.spc())
        es = mat.youngs_modulus / (1.0 - mat.poisson_ratio**2)  # rigid plane
        _normal_hertz_rows(rows, mat.name, imp, es, b.radius, b.mass, 0.2)
        tt, ff = _hertz_curve(es, b.radius, b.mass, 0.2)
        panels[0]["series"] += [
            {"x": imp.time * 1e3, "y": imp.force_normal / 1e3, "label": f"{mat.name} engine"},
            {"x": tt * 1e3, "y": ff / 1e3, "style": "k:", "label": f"{mat.name} Hertz"},
        ]
        panels[1]["series"].append(
            {"x": imp.overlap * 1e6, "y": imp.force_normal / 1e3, "label": mat.name}
        )
    ctx.figure(rows.test, panels)
    return rows.rows


@benchmark("co3_restitution")
def _co3(ctx: _Ctx) -> list[Row]:
    """Normal impact on a rigid plane (R = 2.5 mm, 3.9 m/s) with restitution 0..1."""
    rows = _Rows("co3_restitution")
    es_set = ctx.pick((0.05, 0.2, 0.4, 0.6, 0.8, 1.0), (0.05, 0.5, 1.0))
    series = []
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
    series = []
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
                lambda s, m=mat2: Sphere(m, 0.5),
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
    series = []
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
    series = []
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
    return rows.rows


@law_check("tangential", "mindlin")
def _law_mindlin(ctx: _Ctx) -> list[Row]:
    rows = _Rows("law_mindlin")
    mu, e_s = 0.3, 0.8
    panel = _sliding_rows(rows, ctx, _hertz(e_s, "mindlin", mu), e_s, mu)
    v, r = 0.5, 2.5e-3
    series = []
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
        (f"law_{name}", f) for (_, name), f in LAW_CHECKS.items()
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
