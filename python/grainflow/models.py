"""The contact laws the engine has, as data: ``MODELS``, and their exact helper formulas.

``MODELS`` describes every law: its family (``normal``, ``tangential``, ``rolling``,
``twisting``, or ``cohesion`` for the attractions added to any normal law), its name (the
value of ``contact.normal`` / ``contact.tangential`` / ``contact.rolling`` /
``contact.twisting``; for a cohesion sub-model the name of :data:`COHESION_KEYS`), its
parameters with the keys, units and defaults of ``Simulation.set_contact`` and
``docs/laws``, a one-line equation and the source. ``grainflow models`` prints it
(:func:`format_models`).

The helpers are the closed forms the verification suite compares the engine with:

- :func:`linear_from_restitution` and :func:`linear_restitution`: the damped linear
  spring (exact, ``docs/laws/linear.md``);
- :func:`hertz_theory`: the undamped Hertz impact (Johnson, *Contact Mechanics*, 1985,
  sec. 11.1);
- :func:`effective_youngs`, :func:`effective_shear`: the mixing rules of
  ``docs/laws/README.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = [
    "COHESION_KEYS",
    "FAMILIES",
    "Law",
    "MODELS",
    "Param",
    "effective_shear",
    "effective_youngs",
    "format_models",
    "get_law",
    "hertz_theory",
    "linear_from_restitution",
    "linear_restitution",
]


@dataclass(frozen=True)
class Param:
    """One parameter of a law.

    key: the ``set_contact`` keyword (``contact.<key>`` in TOML).
    symbol: the symbol of docs/laws.
    units: SI units ("-" when dimensionless).
    default: the default as docs/laws state it ("required" when there is none).
    """

    key: str
    symbol: str
    units: str
    default: str
    meaning: str


@dataclass(frozen=True)
class Law:
    """A contact law: family (one of :data:`FAMILIES`), name, parameters, equation."""

    family: str
    name: str
    equation: str
    params: tuple[Param, ...]
    doc: str
    source: str
    notes: tuple[str, ...] = field(default_factory=tuple)


_MU = Param("friction", "mu", "-", "0", "Coulomb coefficient, |F_t| <= mu max(F_n, 0)")

#: The families of :data:`MODELS` and the heading ``grainflow models`` prints for each.
FAMILIES: dict[str, str] = {
    "normal": "normal laws (contact.normal = ...)",
    "tangential": "tangential laws (contact.tangential = ...)",
    "rolling": "rolling resistance (contact.rolling = ...)",
    "twisting": "twisting resistance (contact.twisting = ...)",
    "cohesion": "cohesion and attraction, added to any normal law (on when the key is given)",
}

#: The cohesion sub-models and the ``set_contact`` keyword that switches each on.
COHESION_KEYS: dict[str, str] = {
    "constant": "cohesion_force",
    "capillary": "bridge_volume",
    "van_der_waals": "hamaker_constant",
}


def _k_h(meaning: str = "F = k_h sqrt(R* delta) delta") -> Param:
    return Param("stiffness", "k_h", "Pa", "4/3 E* of the pair", meaning)


def _hertz_damping() -> tuple[Param, Param]:
    return (
        Param(
            "damping",
            "gamma_n",
            "1/(m s)",
            "0 (elastic)",
            "c(delta) = gamma_n m* sqrt(R* delta), as for hertz",
        ),
        Param(
            "restitution",
            "e",
            "-",
            "instead of damping",
            "the Hertz mapping alpha(e); ignores the adhesion",
        ),
    )


MODELS: tuple[Law, ...] = (
    Law(
        "normal",
        "linear",
        "F_n = k delta - c v_n  (not clamped; may be slightly tensile at the end)",
        (
            Param("stiffness", "k", "N/m", "required", "spring stiffness, same for every pair"),
            Param("damping", "c", "kg/s", "0 (elastic)", "dashpot coefficient"),
            Param(
                "restitution",
                "e",
                "-",
                "instead of damping",
                "c = 2 eta_hat sqrt(k m*), eta_hat = -ln e / sqrt(pi^2 + ln^2 e) (exact)",
            ),
        ),
        "docs/laws/linear.md",
        "seeds 000 (F^n = k_n x n - gamma_n m v^n), 001 (r = exp(-eta t_c)), 002 (C_n)",
        ("t_c = pi / sqrt(k/m* - (c/2m*)^2), e = exp(-(c/2m*) t_c), speed independent",),
    ),
    Law(
        "normal",
        "hertz",
        "F_n = max(k_h sqrt(R* delta) delta - c(delta) v_n, 0)",
        (
            Param("stiffness", "k_h", "Pa", "4/3 E* of the pair", "F = k_h sqrt(R* delta) delta"),
            Param(
                "damping",
                "gamma_n",
                "1/(m s)",
                "0 (elastic)",
                "c(delta) = gamma_n m* sqrt(R* delta) (LAMMPS gran/hertz/history)",
            ),
            Param(
                "restitution",
                "e",
                "-",
                "instead of damping",
                "c(delta) = alpha(e) sqrt(m* k_h sqrt(R* delta)), alpha solved numerically",
            ),
        ),
        "docs/laws/hertz.md",
        "Hertz (Johnson, Contact Mechanics, 1985, sec. 4.2, 11.1); damping form of "
        "Tsuji, Tanaka & Ishida, Powder Technol. 71, 239 (1992); LAMMPS gran/hertz/history",
        ("with restitution, e is the same for every speed, mass and radius",),
    ),
    Law(
        "tangential",
        "none",
        "F_t = 0",
        (),
        "docs/laws/README.md",
        "-",
    ),
    Law(
        "tangential",
        "kinetic",
        "F_t = -min(c_t |v_t|, mu max(F_n, 0)) v_t/|v_t|  (no history, no static friction)",
        (
            Param("tangential_damping", "c_t", "kg/s", "required", "sliding damping"),
            _MU,
        ),
        "docs/laws/kinetic.md",
        "seed 000 model I, after Cundall & Strack, Geotechnique 29, 47 (1979)",
    ),
    Law(
        "tangential",
        "linear_history",
        "F_t = -k_t xi - c_t v_t, |F_t| <= mu max(F_n, 0), xi = int v_t dt (slip: rescaled)",
        (
            Param(
                "tangential_stiffness",
                "k_t",
                "N/m",
                "2/7 k (linear normal law); required with hertz",
                "tangential spring",
            ),
            Param("tangential_damping", "c_t", "kg/s", "0", "tangential dashpot"),
            _MU,
        ),
        "docs/laws/linear_history.md",
        "Cundall & Strack, Geotechnique 29, 47 (1979); seed 000 model II",
    ),
    Law(
        "tangential",
        "mindlin",
        "F_t = -k_t0 sqrt(R* delta) xi - gamma_t m* sqrt(R* delta) v_t, |F_t| <= mu max(F_n, 0)",
        (
            Param(
                "tangential_stiffness",
                "k_t0",
                "Pa",
                "8 G* of the pair",
                "k_t = k_t0 sqrt(R* delta), Mindlin's no-slip stiffness 8 G* a",
            ),
            Param(
                "tangential_damping",
                "gamma_t",
                "1/(m s)",
                "0",
                "c_t = gamma_t m* sqrt(R* delta)",
            ),
            _MU,
        ),
        "docs/laws/mindlin.md",
        "Mindlin, J. Appl. Mech. 16, 259 (1949); LAMMPS gran/hertz/history (tangential part)",
        ("the force is k_t(delta) times the whole displacement xi (not incremental)",),
    ),
    Law(
        "normal",
        "kuwabara_kono",
        "F_n = max(k_h sqrt(R* delta) delta - (3/2) A k_h sqrt(R* delta) v_n, 0)",
        (
            _k_h(),
            Param(
                "dissipation_constant",
                "A",
                "s",
                "required",
                "dashpot (3/2) A k_h sqrt(R* delta); A = 0 is undamped Hertz",
            ),
        ),
        "docs/laws/kuwabara_kono.md",
        "Kuwabara & Kono, Jpn. J. Appl. Phys. 26, 1230 (1987); Brilliantov, Spahn, "
        "Hertzsch & Poeschel, Phys. Rev. E 53, 5382 (1996); seed 004 (non-linear: "
        "k~ = k_h sqrt(R*), c~ = (3/2) A k~)",
        ("damping and restitution are refused; e falls with the impact speed, 1 - e ~ v^(1/5)",),
    ),
    Law(
        "normal",
        "hysteretic",
        "F_n = f - c v_n, f = k1 delta (loading), k2 (delta - delta0) (unloading), "
        ">= -kc delta; delta0 = (1 - k1/k2) delta_max",
        (
            Param("stiffness", "k1", "N/m", "required", "loading stiffness"),
            Param(
                "unloading_stiffness",
                "k2",
                "N/m",
                "required",
                "unloading and reloading stiffness, k2 >= k1",
            ),
            Param(
                "adhesive_stiffness",
                "kc",
                "N/m",
                "0 (no adhesion)",
                "adhesive limit f >= -kc delta (Luding 2008)",
            ),
            Param("damping", "c", "kg/s", "0", "dashpot (not clamped)"),
        ),
        "docs/laws/hysteretic.md",
        "Walton & Braun, J. Rheol. 30, 949 (1986); Luding, Granular Matter 10, 235 (2008); "
        "seed 004 (hysteretic: k, k*)",
        ("e = sqrt(k1/k2) for every speed without adhesion and damping; restitution is refused",),
    ),
    Law(
        "normal",
        "dmt",
        "F_n = max(k_h sqrt(R* delta) delta - c(delta) v_n, 0) - 4 pi gamma R*  "
        "(delta > 0; 0 apart)",
        (
            _k_h(),
            Param(
                "surface_energy",
                "gamma",
                "J/m^2",
                "required",
                "pull-off force 4 pi gamma R* while in contact",
            ),
            *_hertz_damping(),
        ),
        "docs/laws/dmt.md",
        "Derjaguin, Muller & Toporov, J. Colloid Interface Sci. 53, 314 (1975); "
        "LAMMPS pair granular, normal model dmt",
        ("rests at delta_eq = (4 pi gamma sqrt(R*) / k_h)^(2/3) under no other load",),
    ),
    Law(
        "normal",
        "jkr",
        "F_n = 4 E* a^3/(3 R*) - sqrt(8 pi w E* a^3), delta = a^2/R* - sqrt(2 pi w a/E*), "
        "w = 2 gamma, E* = 3/4 k_h; held apart until delta_c",
        (
            _k_h("E* = 3/4 k_h enters the JKR relations"),
            Param(
                "surface_energy",
                "gamma",
                "J/m^2",
                "required",
                "work of adhesion w = 2 gamma; pull-off force (3/2) pi w R*",
            ),
            *_hertz_damping(),
        ),
        "docs/laws/jkr.md",
        "Johnson, Kendall & Roberts, Proc. R. Soc. Lond. A 324, 301 (1971); "
        "Johnson, Contact Mechanics (1985), sec. 5.5",
        (
            "the neck forms on contact and breaks at delta_c = -(3/4) (pi^2 w^2 R* / E*^2)^(1/3)",
            "damping acts on the Hertz part 4 E* a^3/(3 R*); no capillary bridges with it",
        ),
    ),
    Law(
        "normal",
        "fractional",
        "F_n = max(k_h sqrt(R* delta) delta + c_f sqrt(delta) D^alpha delta, 0), D^alpha the "
        "Caputo derivative from contact onset (L1 scheme)",
        (
            _k_h(),
            Param(
                "fractional_damping",
                "c_f",
                "N s^alpha m^-3/2",
                "required",
                "coefficient of the fractional term",
            ),
            Param(
                "fractional_order",
                "alpha",
                "-",
                "required",
                "order in (0, 1]; 1 is the Kuwabara-Kono dashpot with c_f = (3/2) A k_h sqrt(R*)",
            ),
            Param(
                "fractional_memory",
                "L",
                "steps",
                "4000",
                "overlap differences kept per contact (short memory)",
            ),
        ),
        "docs/laws/fractional.md",
        "seed 004 (fractional, non-linear form: k~ = k_h sqrt(R*), c~ = c_f, alpha); L1 "
        "scheme: Oldham & Spanier, The Fractional Calculus (1974); short memory: Podlubny, "
        "Fractional Differential Equations (1999)",
        (
            "cost and memory per contact grow with min(steps in contact, L)",
            "damping and restitution are ignored (not refused)",
        ),
    ),
    Law(
        "cohesion",
        "constant",
        "F_n = F_n,law - F_c while delta > 0 (0 apart)",
        (
            Param("cohesion_force", "F_c", "N", "0", "the same for every pair"),
            Param(
                "cohesion_weight_ratio",
                "K",
                "-",
                "none",
                "scenario files only: F_c = K m_mean |g| (seed 003)",
            ),
        ),
        "docs/laws/cohesion.md",
        "seed 003 (cohesion as K times the particle weight)",
        ("the Coulomb limit uses the repulsive part only",),
    ),
    Law(
        "cohesion",
        "capillary",
        "F = 4 pi R* gamma cos(theta) / (1 + s/(2 d)), d = (s/2)(-1 + sqrt(1 + V/(pi R* s^2))), "
        "0 <= s < (1 + theta/2) V^(1/3)",
        (
            Param("bridge_volume", "V", "m^3", "none (no bridges)", "liquid volume per bridge"),
            Param(
                "surface_tension",
                "gamma",
                "N/m",
                "required with bridge_volume",
                "liquid surface tension",
            ),
            Param("contact_angle", "theta", "degrees", "0", "wetting angle, in [0, 90)"),
            Param(
                "water_content",
                "w",
                "-",
                "none",
                "scenario files only: V = 2 w m_mean / (rho_l C), liquid mass per dry mass",
            ),
            Param(
                "bridges_per_particle",
                "C",
                "-",
                "6",
                "scenario files only: bridges sharing one particle's liquid",
            ),
            Param(
                "liquid_density",
                "rho_l",
                "kg/m^3",
                "1000",
                "scenario files only: with water_content",
            ),
        ),
        "docs/laws/capillary.md",
        "Rabinovich, Esayanur & Moudgil, Langmuir 21, 10992 (2005) (force); Lian, Thornton & "
        "Adams, J. Colloid Interface Sci. 161, 138 (1993) (rupture distance)",
        (
            "a bridge forms on contact and holds until the rupture separation; in contact "
            "F = 4 pi R* gamma cos(theta)",
            "refused with the hysteretic and jkr laws",
        ),
    ),
    Law(
        "cohesion",
        "van_der_waals",
        "F = A R* / (6 max(s, s_min)^2) for s < s_cut (in contact s = s_min)",
        (
            Param("hamaker_constant", "A", "J", "none (off)", "Hamaker constant"),
            Param(
                "vdw_min_separation",
                "s_min",
                "m",
                "4e-10",
                "the force is held at its value at s_min below it",
            ),
            Param(
                "vdw_cutoff",
                "s_cut",
                "m",
                "required with hamaker_constant",
                "no force beyond it; > s_min",
            ),
        ),
        "docs/laws/van_der_waals.md",
        "Hamaker, Physica 4, 1058 (1937) (sphere-sphere, s << R)",
        ("acts between any two surfaces closer than s_cut, touched before or not",),
    ),
    Law(
        "rolling",
        "none",
        "M_r = 0",
        (),
        "docs/laws/rolling.md",
        "-",
    ),
    Law(
        "rolling",
        "constant",
        "M_r = -mu_r R* F_rep w_r/|w_r|, w_r = (w_i - w_j) - ((w_i - w_j).n) n",
        (
            Param(
                "rolling_friction",
                "mu_r",
                "-",
                "0",
                "rolling friction coefficient (a length mu_r R*)",
            ),
        ),
        "docs/laws/rolling.md",
        "Ai, Chen, Rotter & Ooi, Powder Technol. 206, 269 (2011), model A",
        ("a rolling sphere on a plane decelerates at (5/7) mu_r g",),
    ),
    Law(
        "rolling",
        "spring",
        "M_r = -k_r theta_r, |M_r| <= mu_r R* F_rep, theta_r = int w_r dt (rescaled at the cap)",
        (
            Param(
                "rolling_stiffness",
                "k_r",
                "N m/rad",
                "required",
                "rolling spring",
            ),
            Param("rolling_friction", "mu_r", "-", "0", "the cap mu_r R* F_rep"),
        ),
        "docs/laws/rolling.md",
        "Ai, Chen, Rotter & Ooi, Powder Technol. 206, 269 (2011), model C without its dashpot",
        ("holds a sphere at rest on an incline with tan(theta) < mu_r",),
    ),
    Law(
        "twisting",
        "none",
        "M_tw = 0",
        (),
        "docs/laws/twisting.md",
        "-",
    ),
    Law(
        "twisting",
        "spring",
        "M_tw = -k_tw theta_tw n, |M_tw| <= mu_tw R* F_rep, theta_tw = int (w_i - w_j).n dt",
        (
            Param(
                "twisting_stiffness",
                "k_tw",
                "N m/rad",
                "required",
                "twisting spring",
            ),
            Param("twisting_friction", "mu_tw", "-", "0", "the cap mu_tw R* F_rep"),
        ),
        "docs/laws/twisting.md",
        "the elastic-plastic spring of the rolling law about the normal (cf. LAMMPS pair "
        "granular, twisting sds)",
        ("a sphere spinning on a plane slows at (5/2) mu_tw g / R once sliding",),
    ),
)


def get_law(family: str, name: str) -> Law:
    """The law of that family and name (KeyError when there is none)."""
    for law in MODELS:
        if law.family == family and law.name == name:
            return law
    raise KeyError(f"no {family} law named {name!r}")


def format_models() -> str:
    """A plain-text description of every law in :data:`MODELS`."""
    out: list[str] = []
    for family, heading in FAMILIES.items():
        out.append(heading)
        out.append("=" * len(out[-1]))
        for law in (m for m in MODELS if m.family == family):
            out.append("")
            out.append(f'"{law.name}"    {law.equation}')
            if law.params:
                w_key = max(len(p.key) for p in law.params)
                w_sym = max(len(p.symbol) for p in law.params)
                w_un = max(len(p.units) for p in law.params)
                w_def = max(len(p.default) for p in law.params)
                for p in law.params:
                    out.append(
                        f"    {p.key:<{w_key}}  {p.symbol:<{w_sym}}  {p.units:<{w_un}}  "
                        f"default {p.default:<{w_def}}  {p.meaning}"
                    )
            else:
                out.append("    no parameters")
            for note in law.notes:
                out.append(f"    note: {note}")
            out.append(f"    page: {law.doc}")
            out.append(f"    source: {law.source}")
        out.append("")
    out.append(
        "Friction (contact.friction) and restitution can be overridden per material pair "
        "with contact.pairs; see docs/laws/README.md for the mixing rules."
    )
    return "\n".join(out)


# ---------------------------------------------------------------- mixing rules
def effective_youngs(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """E* = 1 / ((1 - nu1^2)/E1 + (1 - nu2^2)/E2) (Pa)."""
    return 1.0 / ((1.0 - nu1**2) / e1 + (1.0 - nu2**2) / e2)


def effective_shear(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """G* = 1 / ((2 - nu1)/G1 + (2 - nu2)/G2), G = E / (2 (1 + nu)) (Pa)."""
    g1 = e1 / (2.0 * (1.0 + nu1))
    g2 = e2 / (2.0 * (1.0 + nu2))
    return 1.0 / ((2.0 - nu1) / g1 + (2.0 - nu2) / g2)


# ---------------------------------------------------------------- linear law
def linear_from_restitution(
    e: float, t_c: float | None = None, k: float | None = None, *, m_eff: float
) -> tuple[float, float]:
    """Stiffness and damping ``(k, c)`` of the linear law for restitution ``e``.

    Give exactly one of ``t_c`` (contact time, s; then k follows) or ``k`` (N/m). With
    ``eta = c / (2 m*)``: ``e = exp(-eta t_c)`` and ``t_c = pi / sqrt(k/m* - eta^2)``.
    """
    if (t_c is None) == (k is None):
        raise ValueError("give exactly one of t_c or k")
    if not (0.0 < e <= 1.0):
        raise ValueError(f"restitution must be in (0, 1], got {e}")
    if m_eff <= 0:
        raise ValueError(f"m_eff must be positive, got {m_eff}")
    ln_e = math.log(e)
    if t_c is not None:
        if t_c <= 0:
            raise ValueError(f"t_c must be positive, got {t_c}")
        eta = -ln_e / t_c
        k = m_eff * ((math.pi / t_c) ** 2 + eta**2)
        return k, 2.0 * m_eff * eta
    assert k is not None
    if k <= 0:
        raise ValueError(f"k must be positive, got {k}")
    eta_hat = -ln_e / math.sqrt(math.pi**2 + ln_e**2)
    return k, 2.0 * eta_hat * math.sqrt(k * m_eff)


def linear_restitution(k: float, c: float, m_eff: float) -> tuple[float, float]:
    """Restitution and contact time ``(e, t_c)`` of the linear law with k (N/m), c (kg/s).

    ``eta = c/(2 m*)``, ``t_c = pi/sqrt(k/m* - eta^2)``, ``e = exp(-eta t_c)``. An
    overdamped contact (``eta^2 >= k/m*``) never separates: ``(0.0, inf)``.
    """
    eta = c / (2.0 * m_eff)
    w2 = k / m_eff - eta**2
    if w2 <= 0:
        return 0.0, math.inf
    t_c = math.pi / math.sqrt(w2)
    return math.exp(-eta * t_c), t_c


# ---------------------------------------------------------------- Hertz
def hertz_theory(E_star: float, R_star: float, m_star: float, v: float) -> dict[str, float]:
    """Undamped Hertz impact at approach speed ``v`` (m/s) with F = 4/3 E* sqrt(R*) d^1.5.

    Returns ``delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5)`` (m),
    ``f_max = 4/3 E* sqrt(R*) delta_max^(3/2)`` (N) and ``t_c = 2.9432 delta_max / v`` (s)
    (Johnson, Contact Mechanics, sec. 11.1).
    """
    delta_max = (15.0 * m_star * v**2 / (16.0 * E_star * math.sqrt(R_star))) ** 0.4
    f_max = 4.0 / 3.0 * E_star * math.sqrt(R_star) * delta_max**1.5
    return {"delta_max": delta_max, "f_max": f_max, "t_c": 2.9432 * delta_max / v}
