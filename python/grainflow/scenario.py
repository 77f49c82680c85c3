"""TOML scenarios: validation and construction of a :class:`~grainflow.Simulation`.

The whole scenario is validated before anything runs. Every error names the key (as a
path such as ``particles[1].radius.min``), the value and the reason; unknown keys are
errors. The schema is documented in docs/scenario.md.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grainflow.errors import ScenarioError
from grainflow.io.h5md import COMPRESSION
from grainflow.simulation import (
    NORMAL_LAWS,
    ROLLING_LAWS,
    TANGENTIAL_LAWS,
    TWISTING_LAWS,
    Simulation,
)

_MISSING = object()


class _Table:
    """A TOML table being read: every key must be taken, leftovers are unknown keys."""

    def __init__(self, data: Any, path: str) -> None:
        if not isinstance(data, dict):
            raise ScenarioError(path or "scenario", data, "must be a table")
        self.data = data
        self.path = path
        self.used: set[str] = set()

    def key(self, k: str) -> str:
        return f"{self.path}.{k}" if self.path else k

    def raw(self, k: str, default: Any = _MISSING) -> Any:
        self.used.add(k)
        if k in self.data:
            return self.data[k]
        if default is _MISSING:
            raise ScenarioError(self.key(k), None, "is required")
        return default

    def number(
        self, k: str, default: Any = _MISSING, *, positive: bool = False, nonneg: bool = False
    ) -> Any:
        v = self.raw(k, default)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ScenarioError(self.key(k), v, "must be a number")
        v = float(v)
        if not math.isfinite(v):
            raise ScenarioError(self.key(k), v, "must be a finite number")
        if positive and v <= 0:
            raise ScenarioError(self.key(k), v, "must be positive")
        if nonneg and v < 0:
            raise ScenarioError(self.key(k), v, "must not be negative")
        return v

    def integer(self, k: str, default: Any = _MISSING, *, minimum: int | None = None) -> Any:
        v = self.raw(k, default)
        if v is None:
            return v
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioError(self.key(k), v, "must be an integer")
        if minimum is not None and v < minimum:
            raise ScenarioError(self.key(k), v, f"must be at least {minimum}")
        return v

    def boolean(self, k: str, default: Any = _MISSING) -> Any:
        v = self.raw(k, default)
        if v is None and default is None:
            return None
        if not isinstance(v, bool):
            raise ScenarioError(self.key(k), v, "must be true or false")
        return v

    def string(
        self, k: str, default: Any = _MISSING, choices: tuple[str, ...] | None = None
    ) -> Any:
        v = self.raw(k, default)
        if v is None:
            return v
        if not isinstance(v, str):
            raise ScenarioError(self.key(k), v, "must be a string")
        if choices is not None and v not in choices:
            raise ScenarioError(self.key(k), v, f"must be one of {', '.join(choices)}")
        return v

    def vector(self, k: str, dimension: int, default: Any = _MISSING, kind: type = float) -> Any:
        v = self.raw(k, default)
        if v is None:
            return v
        if not isinstance(v, list):
            raise ScenarioError(self.key(k), v, f"must be a list of {dimension} values")
        if len(v) not in ((2, 3) if dimension == 2 else (3,)):
            raise ScenarioError(self.key(k), v, f"must have {dimension} components")
        out = []
        for i, x in enumerate(v):
            if kind is bool:
                if not isinstance(x, bool):
                    raise ScenarioError(f"{self.key(k)}[{i}]", x, "must be true or false")
            else:
                if isinstance(x, bool) or not isinstance(x, int | float):
                    raise ScenarioError(f"{self.key(k)}[{i}]", x, "must be a number")
                if not math.isfinite(x):
                    raise ScenarioError(f"{self.key(k)}[{i}]", x, "must be a finite number")
                x = float(x)
            out.append(x)
        if len(out) == 2:
            out.append(False if kind is bool else 0.0)
        return out

    def table(self, k: str, default: Any = _MISSING) -> _Table:
        return _Table(self.raw(k, default), self.key(k))

    def tables(self, k: str) -> list[_Table]:
        v = self.raw(k, [])
        if not isinstance(v, list):
            raise ScenarioError(self.key(k), v, "must be an array of tables ([[...]])")
        return [_Table(x, f"{self.key(k)}[{i}]") for i, x in enumerate(v)]

    def finish(self) -> None:
        for k in self.data:
            if k not in self.used:
                raise ScenarioError(self.key(k), self.data[k], "unknown key")


@dataclass
class OutputSpec:
    """[output]: what the run writes and when."""

    every: float
    vtk: bool = False
    contacts: bool = True
    h5: bool = True
    checkpoint_every: int = 10
    lammps_dump: bool = False
    compression: str = "none"


@dataclass
class StopSpec:
    """[stop]: end a run before its duration when the bed is at rest."""

    energy_ratio_below: float | None = None
    kinetic_energy_below: float | None = None
    min_time: float = 0.0


@dataclass
class Scenario:
    """A validated scenario: the simulation plus the run settings."""

    sim: Simulation
    duration: float
    output: OutputSpec
    stop: StopSpec = field(default_factory=StopSpec)
    path: Path | None = None
    text: str = ""


def _apply_overrides(data: dict[str, Any], overrides: dict[str, Any]) -> None:
    for k, v in overrides.items():
        node = data
        parts = k.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ScenarioError(k, v, f"override cannot address inside {p!r} (not a table)")
        node[parts[-1]] = v


def parse_scenario(
    text: str, *, base: Path | None = None, overrides: dict[str, Any] | None = None
) -> Scenario:
    """Validate a scenario given as TOML text and build its simulation.

    ``base`` is the folder relative paths are resolved against; ``overrides`` maps dotted
    keys (``"threads"``, ``"output.vtk"``) to values replacing the file's.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError("scenario", "(TOML text)", f"not valid TOML: {e}") from None
    if overrides:
        _apply_overrides(data, overrides)
    base = base or Path.cwd()
    top = _Table(data, "")
    dim = top.integer("dimension", 3)
    if dim not in (2, 3):
        raise ScenarioError("dimension", dim, "must be 2 or 3")
    duration = top.number("duration", positive=True)
    dt = top.raw("dt", "auto")
    if dt != "auto":
        dt = top.number("dt", positive=True)
    seed = top.integer("seed", 1, minimum=0)
    threads = top.integer("threads", 0, minimum=0)
    gamma_b = top.number("background_damping", 0.0, nonneg=True)
    max_ov = top.number("max_initial_overlap", 0.05, positive=True)

    dom = top.table("domain")
    lo = dom.vector("lo", dim)
    hi = dom.vector("hi", dim)
    periodic = dom.vector("periodic", dim, [False, False, False], kind=bool)
    dom.finish()
    for k in range(dim):
        if hi[k] <= lo[k]:
            raise ScenarioError(f"domain.hi[{k}]", hi[k], f"must be above domain.lo[{k}] = {lo[k]}")

    nb = top.table("neighbor", {})
    skin = nb.number("skin", None, positive=True)
    compact = nb.boolean("compact", None)
    prune = nb.boolean("prune", True)
    nb.finish()
    gr = top.table("gravity", {})
    g = gr.vector("acceleration", dim, [0.0, 0.0, 0.0])
    gr.finish()

    sim = Simulation(
        dim,
        lo,
        hi,
        periodic,
        gravity=g,
        background_damping=gamma_b,
        dt=None if dt == "auto" else dt,
        skin=skin,
        compact_pairs=compact,
        prune_lists=prune,
        threads=threads,
        seed=seed,
        max_initial_overlap=max_ov,
    )
    names: list[str] = []
    for m in top.tables("materials"):
        name = m.string("name")
        if name in names:
            raise ScenarioError(m.key("name"), name, "duplicate material name")
        names.append(name)
        density = m.number("density", positive=True)
        young = m.number("youngs_modulus", positive=True)
        nu = m.number("poisson_ratio", 0.3)
        if not -1.0 < nu < 0.5:
            raise ScenarioError(m.key("poisson_ratio"), nu, "must lie in (-1, 0.5)")
        m.finish()
        sim.add_material(name, density, young, nu)
    if not names:
        raise ScenarioError("materials", [], "at least one [[materials]] table is needed")

    def material(t: _Table) -> str:
        name = t.string("material", names[0] if len(names) == 1 else _MISSING)
        if name not in names:
            raise ScenarioError(
                t.key("material"), name, f"no such material (have {', '.join(names)})"
            )
        return name

    c = top.table("contact")
    normal = c.string("normal", "hertz", NORMAL_LAWS)
    tangential = c.string("tangential", "none", TANGENTIAL_LAWS)
    restitution = c.number("restitution", None)
    damping = c.number("damping", None, nonneg=True)
    if restitution is not None and not 0 < restitution <= 1:
        raise ScenarioError("contact.restitution", restitution, "must be in (0, 1]")
    if restitution is not None and damping is not None:
        raise ScenarioError(
            "contact.damping", damping, "give either damping or restitution, not both"
        )
    stiffness = c.number("stiffness", None, positive=True)
    if normal in ("linear", "hysteretic") and stiffness is None:
        raise ScenarioError("contact.stiffness", None, f"the {normal} law needs a stiffness (N/m)")
    pairs = []
    for p in c.tables("pairs"):
        mats = p.raw("materials")
        if not (isinstance(mats, list) and len(mats) == 2 and all(x in names for x in mats)):
            raise ScenarioError(p.key("materials"), mats, "must name two defined materials")
        e_pair = p.number("restitution", None)
        if e_pair is not None and not 0 < e_pair <= 1:
            raise ScenarioError(p.key("restitution"), e_pair, "must be in (0, 1]")
        pairs.append(
            {
                "materials": mats,
                "friction": p.number("friction", None, nonneg=True),
                "restitution": e_pair,
            }
        )
        p.finish()
    sim.set_contact(
        normal,
        tangential=tangential,
        friction=c.number("friction", 0.0, nonneg=True),
        stiffness=stiffness,
        damping=damping,
        restitution=restitution,
        tangential_stiffness=c.number("tangential_stiffness", None, positive=True),
        tangential_damping=c.number("tangential_damping", None, nonneg=True),
        dissipation_constant=c.number("dissipation_constant", None, nonneg=True),
        unloading_stiffness=c.number("unloading_stiffness", None, positive=True),
        adhesive_stiffness=c.number("adhesive_stiffness", None, nonneg=True),
        surface_energy=c.number("surface_energy", None, nonneg=True),
        cohesion_force=c.number("cohesion_force", None, nonneg=True),
        fractional_order=c.number("fractional_order", None, positive=True),
        fractional_damping=c.number("fractional_damping", None, nonneg=True),
        fractional_memory=c.integer("fractional_memory", None, minimum=1),
        surface_tension=c.number("surface_tension", None, positive=True),
        contact_angle=c.number("contact_angle", None, nonneg=True),
        bridge_volume=c.number("bridge_volume", None, positive=True),
        hamaker_constant=c.number("hamaker_constant", None, positive=True),
        vdw_min_separation=c.number("vdw_min_separation", None, positive=True),
        vdw_cutoff=c.number("vdw_cutoff", None, positive=True),
        rolling=c.string("rolling", "none", ROLLING_LAWS),
        rolling_friction=c.number("rolling_friction", 0.0, nonneg=True),
        rolling_stiffness=c.number("rolling_stiffness", None, positive=True),
        twisting=c.string("twisting", "none", TWISTING_LAWS),
        twisting_friction=c.number("twisting_friction", 0.0, nonneg=True),
        twisting_stiffness=c.number("twisting_stiffness", None, positive=True),
        pairs=pairs,
    )
    cohesion_k = c.number("cohesion_weight_ratio", None, nonneg=True)
    water = c.number("water_content", None, nonneg=True)
    bridges = c.number("bridges_per_particle", 6.0, positive=True)
    rho_l = c.number("liquid_density", 1000.0, positive=True)
    c.finish()

    for w in top.tables("walls"):
        w.string("kind", "plane", ("plane",))
        point = w.vector("point", dim)
        normal_v = w.vector("normal", dim)
        if all(x == 0 for x in normal_v):
            raise ScenarioError(w.key("normal"), normal_v, "must be non-zero")
        mat = material(w)
        mt = w.table("motion", {"kind": "fixed"})
        kind = mt.string("kind", "fixed", ("fixed", "velocity", "oscillation"))
        motion: dict[str, Any] = {"kind": kind}
        if kind == "velocity":
            motion["velocity"] = mt.vector("velocity", dim)
        elif kind == "oscillation":
            motion["amplitude"] = mt.vector("amplitude", dim)
            motion["frequency"] = mt.number("frequency", positive=True)
        mt.finish()
        w.finish()
        sim.add_wall(point, normal_v, mat, motion)

    for p in top.tables("particles"):
        kind = p.string("kind", choices=("list", "lattice", "random", "lammps_data"))
        key = p.path
        if kind == "list":
            mat = material(p)
            pos = p.raw("position")
            if not isinstance(pos, list) or not pos:
                raise ScenarioError(p.key("position"), pos, "must be a non-empty list of vectors")
            n = len(pos)
            rad = p.raw("radius")
            if isinstance(rad, list) and len(rad) != n:
                raise ScenarioError(p.key("radius"), rad, f"must have {n} values, one per position")
            vel = p.raw("velocity", None)
            om = p.raw("angular_velocity", None)
            fz = p.raw("frozen", False)
            p.finish()
            sim.add_particles(rad, pos, vel, om, material=mat, frozen=fz, key=key)
        elif kind == "lattice":
            mat = material(p)
            r = p.number("radius", positive=True)
            plo = p.vector("lo", dim)
            phi = p.vector("hi", dim)
            spacing = p.number("spacing", None, positive=True)
            vel = p.vector("velocity", dim, None)
            jitter = p.number("jitter", 0.0, nonneg=True)
            p.finish()
            sim.add_lattice(
                r, plo, phi, spacing=spacing, material=mat, velocity=vel, jitter=jitter, key=key
            )
        elif kind == "random":
            mat = material(p)
            count = p.integer("count", minimum=1)
            rr = p.raw("radius")
            if isinstance(rr, dict):
                rt = _Table(rr, p.key("radius"))
                rt.string("distribution", "uniform", ("uniform",))
                rmin = rt.number("min", positive=True)
                rmax = rt.number("max", positive=True)
                rt.finish()
                if rmax < rmin:
                    raise ScenarioError(p.key("radius.max"), rmax, f"must be >= min = {rmin}")
                radius: Any = (rmin, rmax)
            else:
                radius = p.number("radius", positive=True)
            region = p.table("region", {})
            rlo = region.vector("lo", dim, None)
            rhi = region.vector("hi", dim, None)
            region.finish()
            vel = p.vector("velocity", dim, None)
            p.finish()
            sim.add_random(count, radius, rlo, rhi, material=mat, velocity=vel, key=key)
        else:
            mat = material(p)
            path = p.string("path")
            full = (base / path) if not Path(path).is_absolute() else Path(path)
            if not full.exists():
                raise ScenarioError(p.key("path"), path, f"file not found (looked at {full})")
            p.finish()
            sim.add_lammps_data(full, material=mat, key=key)

    if water is not None:
        if sim.contact.get("bridge_volume") is not None:
            raise ScenarioError(
                "contact.water_content", water, "give bridge_volume or water_content, not both"
            )
        if sim.contact.get("surface_tension") is None:
            raise ScenarioError(
                "contact.surface_tension",
                None,
                "capillary bridges from water_content need surface_tension",
            )
        if water > 0:
            sim.contact["bridge_volume"] = sim.bridge_volume_from_water_content(
                water, bridges, rho_l
            )
    if cohesion_k is not None:
        if sim.contact.get("cohesion_force") is not None:
            raise ScenarioError(
                "contact.cohesion_weight_ratio",
                cohesion_k,
                "give cohesion_force or cohesion_weight_ratio, not both",
            )
        # seed 003: cohesion as K times the weight of the mean particle
        sim.contact["cohesion_force"] = cohesion_k * sim.particle_weight("mean")

    o = top.table("output", {})
    out = OutputSpec(
        every=o.number("every", duration / 100, positive=True),
        vtk=o.boolean("vtk", False),
        contacts=o.boolean("contacts", True),
        h5=o.boolean("h5", True),
        checkpoint_every=o.integer("checkpoint_every", 10, minimum=1),
        lammps_dump=o.boolean("lammps_dump", False),
        compression=o.string("compression", "none", choices=COMPRESSION),
    )
    o.finish()
    st = top.table("stop", {})
    stop = StopSpec(
        energy_ratio_below=st.number("energy_ratio_below", None, positive=True),
        kinetic_energy_below=st.number("kinetic_energy_below", None, positive=True),
        min_time=st.number("min_time", 0.0, nonneg=True),
    )
    st.finish()
    top.finish()
    sim.scenario_text = text
    return Scenario(sim=sim, duration=duration, output=out, stop=stop, text=text)


def load(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ScenarioError("scenario", str(path), f"cannot be read: {e.strerror}") from None
    sc = parse_scenario(text, base=path.resolve().parent, overrides=overrides)
    sc.path = path
    sc.sim.scenario = {
        "path": str(path),
        "duration": sc.duration,
        "output": sc.output.__dict__,
        "stop": sc.stop.__dict__,
    }
    return sc


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Simulation:
    """Validate a scenario file and return its simulation (see :func:`load`)."""
    return load(path, overrides).sim
