"""The contact laws the engine has, as data: ``MODELS``, and their exact helper formulas.

``MODELS`` describes every law: its family (normal or tangential), its name (the value of
``contact.normal`` / ``contact.tangential``), its parameters with the keys, units and
defaults of ``Simulation.set_contact`` and ``docs/laws``, a one-line equation and the
source. ``grainflow models`` prints it (:func:`format_models`).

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
    """A contact law: family ("normal" or "tangential"), name, parameters, equation."""

    family: str
    name: str
    equation: str
    params: tuple[Param, ...]
    doc: str
    source: str
    notes: tuple[str, ...] = field(default_factory=tuple)


_MU = Param("friction", "mu", "-", "0", "Coulomb coefficient, |F_t| <= mu max(F_n, 0)")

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
    for family in ("normal", "tangential"):
        out.append(f"{family} laws (contact.{family} = ...)")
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
