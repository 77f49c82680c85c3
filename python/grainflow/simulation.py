"""The Python face of the soft-sphere engine: :class:`Simulation`.

A simulation is set up in code (or from a TOML scenario with
:meth:`Simulation.from_toml`): materials, the contact model, particles, walls, gravity.
The Rust engine is built on first use (``prepare``, ``run``, an array read); from then on
materials, contact model and walls are fixed, particles can still be added.

Units are SI by default; any consistent unit system works.
"""

from __future__ import annotations

import json
import math
import time as _time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from grainflow import _core
from grainflow.errors import ScenarioError

NORMAL_LAWS = ("linear", "hertz", "kuwabara_kono", "hysteretic", "dmt", "jkr", "fractional")
TANGENTIAL_LAWS = ("none", "kinetic", "linear_history", "mindlin")
ROLLING_LAWS = ("none", "constant", "spring")
TWISTING_LAWS = ("none", "spring")


def _core_error(e: ValueError, key_prefix: str | None = None) -> ScenarioError:
    """Turn a core error ``key = value: reason`` into a :class:`ScenarioError`."""
    key, _, rest = str(e).partition(" = ")
    value, _, reason = rest.partition(": ")
    if key_prefix and key.startswith("particles"):
        key = key_prefix + key[len("particles") :]
    return ScenarioError(key, value, reason)


def _vec(key: str, v: Any, dimension: int) -> list[float]:
    """A 3-vector from a list of 2 (2D) or 3 numbers; errors name the key."""
    try:
        a = [float(x) for x in v]
    except (TypeError, ValueError):
        raise ScenarioError(key, v, "must be a list of numbers") from None
    if dimension == 2 and len(a) == 2:
        a.append(0.0)
    if len(a) != 3:
        raise ScenarioError(key, v, f"must have {dimension} components")
    for k, x in enumerate(a):
        if not math.isfinite(x):
            raise ScenarioError(f"{key}[{k}]", x, "must be a finite number")
    return a


def _arr3(key: str, v: Any, n: int, dimension: int) -> np.ndarray:
    """An (n, 3) float array from (n, 2|3) data or a single vector broadcast to n rows."""
    a = np.asarray(v, dtype=float)
    if a.ndim == 1:
        a = np.tile(a, (n, 1))
    if a.ndim != 2 or a.shape[0] != n or a.shape[1] not in (2, 3):
        raise ScenarioError(key, f"array of shape {a.shape}", f"expected ({n}, {dimension})")
    if a.shape[1] == 2:
        if dimension != 2:
            raise ScenarioError(key, f"array of shape {a.shape}", "3D needs 3 components")
        a = np.hstack([a, np.zeros((n, 1))])
    bad = ~np.isfinite(a)
    if bad.any():
        i, k = np.argwhere(bad)[0]
        raise ScenarioError(f"{key}[{i}][{k}]", a[i, k], "must be a finite number")
    return np.ascontiguousarray(a)


class Simulation:
    """A soft-sphere DEM simulation (3D spheres or 2D discs).

    Args:
        dimension: 3 (spheres) or 2 (discs; mass rho*pi*r^2 per unit thickness).
        lo, hi: box corners (m).
        periodic: periodicity per axis.
        gravity: acceleration (m/s^2).
        background_damping: gamma_b (1/s): force -gamma_b m v and torque -gamma_b I w.
        dt: time step (s) or ``None``/"auto" for 1/50 of the shortest contact time.
        skin: Verlet skin (m), default 0.2 times the smallest radius.
        compact_pairs: the compact pair layout (``[neighbor] compact``); ``None`` (the
            default) takes it from 200,000 particles. Pairs within a block of 2048
            neighbouring particles keep no force slot: about 22 % less memory on a
            dense bed, faster on beds beyond the cache, a little slower on beds that
            fit it. The contact forces that observers read for those pairs are
            evaluated again at the current state.
        prune_lists: pruned neighbour lists (``[neighbor] prune``, default on): each
            build keeps its candidates (the pairs within the skin), and between builds
            the list the pair pass scans is drawn again from them with a tenth of the
            skin, where that pays. The same results either way; off costs time and
            memory on beds whose listed pairs are often apart (the 80k bench bed: 131
            against 110 ns per particle-step, 586 against 506 B per particle).
        threads: worker threads, 0 = all cores. Results do not depend on it.
        seed: seed of the random placement.
        max_initial_overlap: largest accepted initial overlap / smaller radius.
    """

    def __init__(
        self,
        dimension: int = 3,
        lo: Sequence[float] = (0.0, 0.0, 0.0),
        hi: Sequence[float] = (1.0, 1.0, 1.0),
        periodic: Sequence[bool] = (False, False, False),
        *,
        gravity: Sequence[float] = (0.0, 0.0, 0.0),
        background_damping: float = 0.0,
        dt: float | str | None = None,
        skin: float | None = None,
        compact_pairs: bool | None = None,
        prune_lists: bool = True,
        threads: int = 0,
        seed: int = 1,
        max_initial_overlap: float = 0.05,
    ) -> None:
        if dimension not in (2, 3):
            raise ScenarioError("dimension", dimension, "must be 2 or 3")
        self.dimension = int(dimension)
        self._lo = _vec("domain.lo", lo, dimension)
        self._hi = _vec("domain.hi", hi, dimension)
        if dimension == 2:
            self._lo[2], self._hi[2] = -0.5, 0.5
        per = list(periodic)
        if len(per) == 2 and dimension == 2:
            per.append(False)
        if len(per) != 3 or not all(isinstance(p, bool) for p in per):
            raise ScenarioError("domain.periodic", periodic, "must be a list of booleans")
        self._periodic = per
        self._gravity = _vec("gravity.acceleration", gravity, dimension)
        self._background_damping = float(background_damping)
        if dt == "auto":
            dt = None
        if dt is not None and not isinstance(dt, int | float):
            raise ScenarioError("dt", dt, 'must be a number (s) or "auto"')
        self._dt = None if dt is None else float(dt)
        self._skin = skin
        if compact_pairs is not None and not isinstance(compact_pairs, bool):
            raise ScenarioError("neighbor.compact", compact_pairs, "must be true or false")
        self._compact_pairs = compact_pairs
        if not isinstance(prune_lists, bool):
            raise ScenarioError("neighbor.prune", prune_lists, "must be true or false")
        self._prune_lists = prune_lists
        self._threads = int(threads)
        self._max_initial_overlap = float(max_initial_overlap)
        self.rng = np.random.default_rng(seed)
        self.seed = seed
        self.materials: list[dict[str, Any]] = []
        self.walls: list[dict[str, Any]] = []
        self.contact: dict[str, Any] = {
            "normal": "hertz",
            "tangential": "none",
            "friction": 0.0,
            "restitution": None,
        }
        self._pending: list[dict[str, Any]] = []
        self._engine: Any = None
        self.scenario_text = ""
        self.scenario: dict[str, Any] = {}

    # ------------------------------------------------------------------ set-up
    def _check_open(self, what: str) -> None:
        if self._engine is not None:
            raise ScenarioError(
                what, "...", "cannot change once the engine is built (after the first run)"
            )

    def particle_weight(self, which: str = "mean") -> float:
        """Weight m |g| (N) of the mean-mass particle added so far (``which="mean"``) or of
        the lightest one (``"min"``); seed 003 sets cohesion as K times this weight."""
        pos, r = self._pending_positions()
        if len(r) == 0:
            raise ScenarioError(
                "contact.cohesion_weight_ratio",
                which,
                "add the particles before asking their weight",
            )
        rho = self.materials[0]["density"] if len(self.materials) == 1 else None
        if rho is None:
            raise ScenarioError(
                "contact.cohesion_weight_ratio",
                which,
                "ambiguous with several materials: give cohesion_force in N",
            )
        vol = np.pi * r**2 if self.dimension == 2 else 4.0 / 3.0 * np.pi * r**3
        m = rho * (vol.mean() if which == "mean" else vol.min())
        return float(m * np.linalg.norm(self._gravity))

    def bridge_volume_from_water_content(
        self,
        water_content: float,
        bridges_per_particle: float = 6.0,
        liquid_density: float = 1000.0,
    ) -> float:
        """Liquid volume of one capillary bridge (m^3) for a water content given as the
        mass of liquid per mass of dry particles (0.1 for seed 004's 10 %): the liquid on
        a mean particle, w m / rho_l, is shared out over its bridges, each bridge taking
        from two particles: V = 2 w m / (rho_l C)."""
        if not (water_content >= 0 and math.isfinite(water_content)):
            raise ScenarioError("contact.water_content", water_content, "must be >= 0")
        if not bridges_per_particle > 0:
            raise ScenarioError(
                "contact.bridges_per_particle", bridges_per_particle, "must be positive"
            )
        g = np.linalg.norm(self._gravity)
        m = self.particle_weight("mean") / g if g > 0 else None
        if m is None:
            pos, r = self._pending_positions()
            vol = np.pi * r**2 if self.dimension == 2 else 4.0 / 3.0 * np.pi * r**3
            m = self.materials[0]["density"] * float(vol.mean())
        return float(2.0 * water_content * m / (liquid_density * bridges_per_particle))

    def add_material(
        self, name: str, density: float, youngs_modulus: float, poisson_ratio: float
    ) -> int:
        """Add a material; returns its index. Density kg/m^3 (kg/m^2 in 2D), E in Pa."""
        self._check_open("materials")
        self.materials.append(
            {
                "name": str(name),
                "density": float(density),
                "youngs_modulus": float(youngs_modulus),
                "poisson_ratio": float(poisson_ratio),
            }
        )
        return len(self.materials) - 1

    def set_contact(
        self,
        normal: str = "hertz",
        *,
        tangential: str = "none",
        friction: float = 0.0,
        stiffness: float | None = None,
        damping: float | None = None,
        restitution: float | None = None,
        tangential_stiffness: float | None = None,
        tangential_damping: float | None = None,
        dissipation_constant: float | None = None,
        unloading_stiffness: float | None = None,
        adhesive_stiffness: float | None = None,
        surface_energy: float | None = None,
        cohesion_force: float | None = None,
        fractional_order: float | None = None,
        fractional_damping: float | None = None,
        fractional_memory: int | None = None,
        surface_tension: float | None = None,
        contact_angle: float | None = None,
        bridge_volume: float | None = None,
        hamaker_constant: float | None = None,
        vdw_min_separation: float | None = None,
        vdw_cutoff: float | None = None,
        rolling: str = "none",
        rolling_friction: float = 0.0,
        rolling_stiffness: float | None = None,
        twisting: str = "none",
        twisting_friction: float = 0.0,
        twisting_stiffness: float | None = None,
        pairs: list[dict[str, Any]] | None = None,
    ) -> None:
        """Choose the contact model; see docs/laws/ for each law's equations and units.

        normal: "linear" (stiffness N/m; damping kg/s or restitution) or "hertz"
        (stiffness Pa, default 4/3 E*; damping 1/(m s) or restitution).
        Also "kuwabara_kono" (Hertz with damping (3/2) A k_h sqrt(R* delta) v_n;
        dissipation_constant A in s), "hysteretic" (stiffness k1 and unloading_stiffness
        k2 in N/m, optional adhesive_stiffness kc; e = sqrt(k1/k2) without adhesion) and
        "dmt" (Hertz minus the pull-off force 4 pi gamma R*; surface_energy gamma J/m^2).
        cohesion_force (N) pulls every touching pair together, with any normal law.
        "fractional" (seed 004): F = k_h sqrt(R* delta) delta + c_f sqrt(delta) D^alpha delta
        with the Caputo derivative of order fractional_order alpha over the contact's own
        history (L1 scheme, fractional_memory steps kept), fractional_damping c_f.
        Capillary bridges (bridge_volume m^3, surface_tension N/m, contact_angle degrees)
        form at contact and pull until the rupture separation (1 + theta/2) V^(1/3);
        van der Waals (hamaker_constant J, vdw_min_separation m, vdw_cutoff m) acts out to
        its cut-off.
        rolling: "none", "constant" (couple -mu_r R* F_n along the rolling velocity) or
        "spring" (rolling_stiffness k_r N m/rad, capped at mu_r R* F_n); twisting: "none"
        or "spring" (twisting_stiffness k_tw N m/rad, capped at mu_tw R* F_n).
        tangential: "none", "kinetic" (tangential_damping kg/s), "linear_history"
        (tangential_stiffness N/m, default 2/7 k), "mindlin" (tangential_stiffness Pa,
        default 8 G*; tangential_damping 1/(m s)).
        """
        self._check_open("contact")
        for key, value, allowed in (
            ("normal", normal, NORMAL_LAWS),
            ("tangential", tangential, TANGENTIAL_LAWS),
            ("rolling", rolling, ROLLING_LAWS),
            ("twisting", twisting, TWISTING_LAWS),
        ):
            if value not in allowed:
                raise ScenarioError(f"contact.{key}", value, f"must be one of {', '.join(allowed)}")
        self.contact = {
            "fractional_order": fractional_order,
            "fractional_damping": fractional_damping,
            "fractional_memory": fractional_memory,
            "surface_tension": surface_tension,
            "contact_angle": contact_angle,
            "bridge_volume": bridge_volume,
            "hamaker_constant": hamaker_constant,
            "vdw_min_separation": vdw_min_separation,
            "vdw_cutoff": vdw_cutoff,
            "rolling": rolling,
            "rolling_friction": float(rolling_friction),
            "rolling_stiffness": rolling_stiffness,
            "twisting": twisting,
            "twisting_friction": float(twisting_friction),
            "twisting_stiffness": twisting_stiffness,
            "normal": normal,
            "tangential": tangential,
            "friction": float(friction),
            "stiffness": stiffness,
            "damping": damping,
            "restitution": restitution,
            "tangential_stiffness": tangential_stiffness,
            "tangential_damping": tangential_damping,
            "dissipation_constant": dissipation_constant,
            "unloading_stiffness": unloading_stiffness,
            "adhesive_stiffness": adhesive_stiffness,
            "surface_energy": surface_energy,
            "cohesion_force": cohesion_force,
            "pairs": pairs or [],
        }

    def add_wall(
        self,
        point: Sequence[float],
        normal: Sequence[float],
        material: str,
        motion: dict[str, Any] | None = None,
    ) -> int:
        """Add an infinite plane wall; particles live on the side ``normal`` points to.

        motion: ``{"kind": "fixed"}``, ``{"kind": "velocity", "velocity": [..]}`` or
        ``{"kind": "oscillation", "amplitude": [..], "frequency": f}`` (A sin(2 pi f t)).
        Returns the wall index.
        """
        self._check_open("walls")
        k = len(self.walls)
        m = dict(motion or {"kind": "fixed"})
        for key in ("velocity", "amplitude"):
            if key in m:
                m[key] = _vec(f"walls[{k}].motion.{key}", m[key], self.dimension)
        self.walls.append(
            {
                "point": _vec(f"walls[{k}].point", point, self.dimension),
                "normal": _vec(f"walls[{k}].normal", normal, self.dimension),
                "material": str(material),
                "motion": m,
            }
        )
        return k

    def _material_index(self, name: str, key: str) -> int:
        for k, m in enumerate(self.materials):
            if m["name"] == name:
                return k
        raise ScenarioError(key, name, "no material of that name (define it in [[materials]])")

    def add_particles(
        self,
        radius: float | Sequence[float] | np.ndarray,
        position: Any,
        velocity: Any = None,
        angular_velocity: Any = None,
        *,
        material: str | None = None,
        frozen: bool | Sequence[bool] = False,
        ids: Sequence[int] | np.ndarray | None = None,
        key: str = "particles",
    ) -> None:
        """Add particles from arrays: radius (N,) or scalar, position (N, d),
        velocity (N, d) or one vector, angular_velocity (N, 3) or one vector."""
        pos = np.asarray(position, dtype=float)
        if pos.ndim != 2:
            raise ScenarioError(f"{key}.position", f"array of shape {pos.shape}", "expected (N, d)")
        n = pos.shape[0]
        pos = _arr3(f"{key}.position", pos, n, self.dimension)
        r = np.asarray(radius, dtype=float)
        r = np.full(n, float(r)) if r.ndim == 0 else r
        if r.shape != (n,):
            raise ScenarioError(
                f"{key}.radius", f"{r.shape[0]} values", f"expected {n}, one per position"
            )
        for i in np.flatnonzero(~(np.isfinite(r) & (r > 0))):
            raise ScenarioError(
                f"{key}.radius[{i}]", float(r[i]), "must be a positive finite number"
            )
        vel = _arr3(
            f"{key}.velocity", np.zeros(3) if velocity is None else velocity, n, self.dimension
        )
        w = np.zeros(3) if angular_velocity is None else angular_velocity
        if self.dimension == 2 and np.ndim(w) == 0:
            w = [0.0, 0.0, float(w)]
        om = _arr3(f"{key}.angular_velocity", w, n, 3)
        if material is None:
            if len(self.materials) != 1:
                raise ScenarioError(f"{key}.material", None, "name the material of these particles")
            mat = 0
        else:
            mat = self._material_index(material, f"{key}.material")
        fz = np.asarray(frozen, dtype=bool)
        fz = np.full(n, bool(fz)) if fz.ndim == 0 else fz
        if fz.shape != (n,):
            raise ScenarioError(f"{key}.frozen", f"{fz.shape} values", f"expected {n}")
        batch = {
            "radius": np.ascontiguousarray(r),
            "position": pos,
            "velocity": vel,
            "angular_velocity": om,
            "material": np.full(n, mat, dtype=np.uint32),
            "frozen": np.ascontiguousarray(fz),
            "ids": None if ids is None else np.ascontiguousarray(np.asarray(ids, dtype=np.uint64)),
            "key": key,
        }
        if self._engine is None:
            self._pending.append(batch)
        else:
            self._push(batch)

    def _push(self, b: dict[str, Any]) -> None:
        try:
            self._engine.add_particles(
                b["radius"],
                b["position"],
                b["velocity"],
                b["angular_velocity"],
                b["material"],
                b["frozen"],
                b["ids"],
            )
        except ValueError as e:
            raise _core_error(e, b["key"]) from None

    def _pending_positions(self) -> tuple[np.ndarray, np.ndarray]:
        if self._engine is not None:
            return self.positions, self.radii
        if not self._pending:
            return np.zeros((0, 3)), np.zeros(0)
        return (
            np.vstack([b["position"] for b in self._pending]),
            np.concatenate([b["radius"] for b in self._pending]),
        )

    def add_lattice(
        self,
        radius: float,
        lo: Sequence[float],
        hi: Sequence[float],
        *,
        spacing: float | None = None,
        material: str | None = None,
        velocity: Sequence[float] | None = None,
        jitter: float = 0.0,
        key: str = "particles",
    ) -> int:
        """Fill the box [lo, hi] with a simple cubic (square in 2D) lattice of spheres of
        one radius, at ``spacing`` (default 2 radius); ``jitter`` displaces each site
        uniformly by up to jitter*spacing. Returns the number added."""
        a = float(spacing) if spacing is not None else 2.0 * radius
        lo3 = _vec(f"{key}.lo", lo, self.dimension)
        hi3 = _vec(f"{key}.hi", hi, self.dimension)
        axes = [
            np.arange(lo3[k] + radius, hi3[k] - radius + 1e-12 * a, a)
            if k < self.dimension
            else np.array([0.0])
            for k in range(3)
        ]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        if jitter:
            d = self.rng.uniform(-jitter * a, jitter * a, size=grid.shape)
            if self.dimension == 2:
                d[:, 2] = 0.0
            grid = grid + d
        if len(grid) == 0:
            raise ScenarioError(f"{key}.hi", hi, "region too small for one particle")
        self.add_particles(radius, grid, velocity, material=material, key=key)
        return len(grid)

    def add_random(
        self,
        count: int,
        radius: float | tuple[float, float],
        lo: Sequence[float] | None = None,
        hi: Sequence[float] | None = None,
        *,
        material: str | None = None,
        velocity: Sequence[float] | None = None,
        max_attempts: int = 200,
        key: str = "particles",
    ) -> None:
        """Place ``count`` non-overlapping particles at random in [lo, hi] (default: the
        box), radii uniform in ``radius = (min, max)`` or one radius, avoiding the
        particles already placed and the walls (random sequential addition)."""
        if count <= 0:
            raise ScenarioError(f"{key}.count", count, "must be a positive integer")
        if isinstance(radius, int | float):
            rmin = rmax = float(radius)
        else:
            rmin, rmax = float(radius[0]), float(radius[1])
        if not (0 < rmin <= rmax):
            raise ScenarioError(f"{key}.radius", radius, "need 0 < min <= max")
        d = self.dimension
        lo3 = _vec(f"{key}.region.lo", lo if lo is not None else self._lo, d)
        hi3 = _vec(f"{key}.region.hi", hi if hi is not None else self._hi, d)
        radii = self.rng.uniform(rmin, rmax, size=count) if rmax > rmin else np.full(count, rmin)
        old_pos, old_r = self._pending_positions()
        cell = 2.0 * max(rmax, old_r.max() if len(old_r) else 0.0)
        box_lo = np.array(self._lo)
        box_len = np.array(self._hi) - box_lo
        per = np.array(self._periodic)
        grid: dict[tuple[int, ...], list[int]] = {}
        all_pos = [p for p in old_pos]
        all_r = [r for r in old_r]
        # cells: exactly ncell per periodic axis (so keys wrap), size `cell` elsewhere
        ncell = np.maximum(np.floor(box_len / cell).astype(int), 1)
        csize = np.where(per, box_len / ncell, cell)

        def ckey(x: np.ndarray) -> tuple[int, ...]:
            c = np.floor((x - box_lo) / csize).astype(int)
            c = np.where(per, np.mod(c, ncell), c)
            return tuple(int(v) for v in c[:d]) + ((0,) if d == 2 else ())

        for k in range(len(all_pos)):
            grid.setdefault(ckey(all_pos[k]), []).append(k)
        out = np.zeros((count, 3))
        for n in range(count):
            r = radii[n]
            placed = False
            for _ in range(max_attempts):
                x = np.array(
                    [
                        self.rng.uniform(
                            lo3[k] + (0 if per[k] else r), hi3[k] - (0 if per[k] else r)
                        )
                        if k < d
                        else 0.0
                        for k in range(3)
                    ]
                )
                if any(
                    np.dot(x - np.array(w["point"]), np.array(w["normal"]))
                    / np.linalg.norm(w["normal"])
                    < r
                    for w in self.walls
                ):
                    continue
                c = ckey(x)
                ok = True
                for off in np.ndindex(*(3,) * d):
                    cc = [c[k] + off[k] - 1 for k in range(d)] + ([0] if d == 2 else [])
                    for k in range(d):
                        if per[k]:
                            cc[k] %= ncell[k]
                    for m in grid.get(tuple(cc), ()):
                        dx = x - all_pos[m]
                        dx -= per * box_len * np.round(dx / box_len)
                        if dx @ dx < (r + all_r[m]) ** 2:
                            ok = False
                            break
                    if not ok:
                        break
                if ok:
                    placed = True
                    break
            if not placed:
                raise ScenarioError(
                    f"{key}.count",
                    count,
                    f"could only place {n} particles without overlap in the region; "
                    "enlarge the region or lower the count",
                )
            if any(per):
                x = x - per * box_len * np.floor((x - box_lo) / box_len)
            out[n] = x
            all_pos.append(x)
            all_r.append(r)
            grid.setdefault(ckey(x), []).append(len(all_pos) - 1)
        self.add_particles(radii, out, velocity, material=material, key=key)

    def add_lammps_data(
        self, path: str | Path, *, material: str | None = None, key: str = "particles"
    ) -> int:
        """Add the particles of a LAMMPS data file (atom_style sphere), keeping its ids,
        velocities and angular velocities. Returns the number added."""
        from grainflow.io.lammps import read_data

        try:
            d = read_data(path)
        except (OSError, ValueError) as e:
            raise ScenarioError(f"{key}.path", str(path), str(e)) from None
        pos = d.position.copy()
        self.add_particles(
            0.5 * d.diameter,
            pos,
            d.velocity,
            d.angular_velocity,
            material=material,
            ids=d.ids,
            key=key,
        )
        return len(d.ids)

    def write_lammps_data(self, path: str | Path) -> None:
        """Write the current state as a LAMMPS data file (atom_style sphere, SI units):
        ids, material index + 1 as the atom type, diameters, densities, unwrapped image
        flags, velocities and angular velocities. LAMMPS and LIGGGHTS read it with
        ``read_data``; :meth:`add_lammps_data` reads it back."""
        from grainflow.io.lammps import write_data

        r = self.radii
        mat = self.array("material")
        dens = np.array([self.materials[m]["density"] for m in mat])
        lo, hi, _ = self.box
        write_data(
            path,
            ids=self.ids,
            types=mat.astype(np.int64) + 1,
            diameter=2 * r,
            density=dens,
            position=self.positions,
            box_lo=lo,
            box_hi=hi,
            image=self.array("image"),
            velocity=self.velocities,
            angular_velocity=self.angular_velocities,
            title="grainflow state",
        )

    @property
    def prune_lists(self) -> bool:
        """Whether the neighbour list is pruned between builds (``[neighbor] prune``)."""
        return self._prune_lists

    # ------------------------------------------------------------------ engine
    def engine_config(self) -> dict[str, Any]:
        """The configuration sent to the Rust engine (JSON-able)."""
        c = {k: v for k, v in self.contact.items() if v is not None}
        return {
            "dimension": self.dimension,
            "domain": {"lo": self._lo, "hi": self._hi, "periodic": self._periodic},
            "gravity": self._gravity,
            "background_damping": self._background_damping,
            "materials": self.materials,
            "contact": c,
            "walls": self.walls,
            "dt": self._dt,
            "skin": self._skin,
            "compact_pairs": self._compact_pairs,
            "prune_lists": self._prune_lists,
            "max_initial_overlap": self._max_initial_overlap,
            "threads": self._threads,
        }

    @property
    def engine(self) -> Any:
        """The Rust engine (``grainflow._core.Engine``), built on first access."""
        if self._engine is None:
            try:
                self._engine = _core.Engine(json.dumps(self.engine_config()))
            except ValueError as e:
                raise _core_error(e) from None
            pending, self._pending = self._pending, []
            for b in pending:
                self._push(b)
        return self._engine

    def prepare(self) -> None:
        """Choose dt, build the neighbour list and compute the initial forces."""
        engine = self.engine  # may raise ScenarioError itself
        try:
            engine.prepare()
        except ValueError as e:
            raise _core_error(e) from None

    def set_threads(self, n: int) -> None:
        """Number of worker threads (0 = all cores); results are identical for any n."""
        self._threads = int(n)
        if self._engine is not None:
            self._engine.set_threads(int(n))

    def run_steps(self, n: int) -> None:
        """Advance exactly n time steps."""
        self.prepare()
        self.engine.run_steps(int(n))

    def run(
        self,
        duration: float,
        *,
        every: float | None = None,
        callback: Callable[[Simulation], bool | None] | None = None,
        progress: bool = False,
    ) -> None:
        """Advance by ``duration`` seconds (rounded to whole steps). With ``every``, call
        ``callback(sim)`` at the step nearest each multiple of ``every`` after the start,
        and at the end (a multiple less than half an interval before the end is the end);
        a callback that returns True stops the run early. ``progress`` shows a progress
        bar."""
        self.prepare()
        dt = self.dt
        total = max(int(round(duration / dt)), 0)
        interval = None if every is None else max(every / dt, 1.0)
        frame = 0

        def next_stop(done: int) -> int:
            if interval is None:
                return total
            target = int(round((frame + 1) * interval))
            if target >= total or total - target < 0.5 * interval:
                return total
            return max(target, done + 1)

        bar = None
        # with a bar, the run goes in pieces of at most 1 % (a run gives the same bits
        # however it is cut into calls), so the bar moves between callbacks
        piece = total
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=total, unit="step", dynamic_ncols=True, smoothing=0.1)
            piece = max(total // 100, 1)
        done = 0
        t0 = _time.perf_counter()
        try:
            while done < total:
                stop = next_stop(done)
                n = min(stop, done + piece) - done
                self.engine.run_steps(n)
                done += n
                if bar is not None:
                    el = _time.perf_counter() - t0
                    bar.set_postfix_str(f"t={self.time:.4g} s, {done / max(el, 1e-9):.0f} steps/s")
                    bar.update(n)
                if done < stop:
                    continue
                frame += 1
                if callback is not None and callback(self):
                    break
        finally:
            if bar is not None:
                bar.close()

    # ------------------------------------------------------------------ access
    @property
    def dt(self) -> float:
        """Time step (s)."""
        self.prepare()
        return float(self.engine.dt)

    @property
    def contact_time(self) -> float:
        """Shortest contact time estimate used for dt (s)."""
        self.prepare()
        return float(self.engine.contact_time)

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.engine.time)

    @property
    def step(self) -> int:
        """Steps done."""
        return int(self.engine.step)

    @property
    def n(self) -> int:
        """Number of particles."""
        return int(self.engine.n)

    def array(self, name: str) -> np.ndarray:
        """A particle array by name, ordered by id: position, velocity, angular_velocity,
        force, torque (N, 3); radius, mass, inertia (N,); id; material; frozen; image."""
        return self.engine.array(name)

    @property
    def positions(self) -> np.ndarray:
        """Positions (N, 3), m, wrapped into the box on periodic axes."""
        return self.array("position")

    @property
    def velocities(self) -> np.ndarray:
        """Velocities (N, 3), m/s."""
        return self.array("velocity")

    @property
    def angular_velocities(self) -> np.ndarray:
        """Angular velocities (N, 3), rad/s."""
        return self.array("angular_velocity")

    @property
    def radii(self) -> np.ndarray:
        """Radii (N,), m."""
        return self.array("radius")

    @property
    def ids(self) -> np.ndarray:
        """Stable particle ids (N,), ascending."""
        return self.array("id")

    def unwrapped_positions(self) -> np.ndarray:
        """Positions (N, 3) with periodic images undone, m."""
        L = np.array(self._hi) - np.array(self._lo)
        return self.positions + self.array("image") * L

    def observables(self) -> dict[str, Any]:
        """time, kinetic_energy, rotational_energy, elastic_energy (J), energy_ratio,
        contact_count, wall_contact_count, coordination_number, stress (3, 3) Pa,
        pressure Pa, wall_forces (n_walls, 3) N."""
        self.prepare()
        return dict(self.engine.observables())

    def contacts(self) -> dict[str, np.ndarray]:
        """Contact snapshot: i, j (ids; j = -1-k for wall k), point, normal, overlap,
        force_normal, force_tangential, branch (M, 3 or M,)."""
        self.prepare()
        return dict(self.engine.contacts())

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray, list[bool]]:
        """(lo, hi, periodic)."""
        return np.array(self._lo), np.array(self._hi), list(self._periodic)

    # ------------------------------------------------------------------ restart
    def checkpoint_bytes(self) -> bytes:
        """The full engine state (contact history included) as bytes."""
        self.prepare()
        return bytes(self.engine.checkpoint())

    def _meta(self) -> dict[str, Any]:
        return {
            "config": self.engine_config(),
            "seed": self.seed,
            "scenario": self.scenario,
            # where the placement generator stands: particles placed after a restart
            # continue its sequence instead of repeating it from the seed
            "rng_state": self.rng.bit_generator.state,
        }

    def save_checkpoint(self, path: str | Path, extra: dict[str, Any] | None = None) -> None:
        """Write a checkpoint (HDF5: the engine state plus the set-up and ``extra``)."""
        import h5py

        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        with h5py.File(tmp, "w") as f:
            f.create_dataset("engine", data=np.frombuffer(self.checkpoint_bytes(), dtype=np.uint8))
            f.attrs["meta"] = json.dumps(self._meta())
            f.attrs["extra"] = json.dumps(extra or {})
            f.attrs["scenario_text"] = self.scenario_text
        tmp.replace(path)

    @classmethod
    def load_checkpoint(
        cls, path: str | Path, threads: int | None = None
    ) -> tuple[Simulation, dict]:
        """Restore a simulation written by :meth:`save_checkpoint`; returns (sim, extra)."""
        import h5py

        with h5py.File(path, "r") as f:
            data = f["engine"][()].tobytes()
            meta = json.loads(f.attrs["meta"])
            extra = json.loads(f.attrs["extra"])
            text = str(f.attrs["scenario_text"])
        c = meta["config"]
        sim = cls(
            c["dimension"],
            c["domain"]["lo"],
            c["domain"]["hi"],
            c["domain"]["periodic"],
            gravity=c["gravity"],
            background_damping=c["background_damping"],
            dt=c["dt"],
            skin=c["skin"],
            compact_pairs=c.get("compact_pairs"),
            prune_lists=c.get("prune_lists", True),
            threads=c["threads"] if threads is None else threads,
            seed=meta["seed"],
            max_initial_overlap=c["max_initial_overlap"],
        )
        sim.materials = c["materials"]
        sim.walls = c["walls"]
        sim.contact = c["contact"]
        sim.scenario = meta.get("scenario", {})
        sim.scenario_text = text
        if "rng_state" in meta:
            sim.rng.bit_generator.state = meta["rng_state"]
        sim._engine = _core.Engine.from_checkpoint(data, sim._threads)
        return sim, extra

    # ------------------------------------------------------------------ scenarios
    @classmethod
    def from_toml(cls, path: str | Path, overrides: dict[str, Any] | None = None) -> Simulation:
        """Build from a TOML scenario (validated first; see docs/scenario.md)."""
        from grainflow.scenario import load_scenario

        return load_scenario(path, overrides=overrides)
