"""The verification suite (``grainflow verify``, docs/verify.md) and the law registry
(``grainflow models``).

``run_suite(quick=True)`` runs once per session (about 15 s). Its rows are known only
after it has run, so the per-row test is parametrised in ``pytest_generate_tests`` from
the same cached run that the ``quick_rows`` fixture returns.
"""

from __future__ import annotations

import functools
import inspect
import json
import math

import pytest

from grainflow import Simulation, cli, scenario
from grainflow.models import (
    COHESION_KEYS,
    FAMILIES,
    MODELS,
    format_models,
    get_law,
    hertz_theory,
    linear_from_restitution,
    linear_restitution,
)
from grainflow.simulation import NORMAL_LAWS, ROLLING_LAWS, TANGENTIAL_LAWS, TWISTING_LAWS
from grainflow.verify import (
    LAW_CHECKS,
    ROW_KEYS,
    Row,
    check_name,
    dissipation_measure,
    run_suite,
    write_json,
)

SCOPE = {
    "normal": ("linear", "hertz"),
    "tangential": ("none", "kinetic", "linear_history", "mindlin"),
}
#: Every law the engine has, by family: the tuples of grainflow.simulation and the
#: cohesion sub-models (each switched on by its set_contact keyword, COHESION_KEYS).
ENGINE_LAWS = {
    "normal": NORMAL_LAWS,
    "tangential": TANGENTIAL_LAWS,
    "rolling": ROLLING_LAWS,
    "twisting": TWISTING_LAWS,
    "cohesion": tuple(COHESION_KEYS),
}
#: set_contact keywords that choose a law rather than parametrise one.
SELECTORS = {"normal", "tangential", "rolling", "twisting", "pairs"}


@functools.cache
def _quick_rows() -> tuple[Row, ...]:
    return tuple(run_suite(quick=True))


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "row" in metafunc.fixturenames:
        rows = _quick_rows()
        metafunc.parametrize("row", rows, ids=[f"{r.test}: {r.quantity}" for r in rows])


@pytest.fixture(scope="module")
def quick_rows() -> tuple[Row, ...]:
    return _quick_rows()


def test_row_passes(row: Row):
    assert row.passed, (
        f"{row.test}: {row.quantity}: reference {row.reference:.6g}, value {row.value:.6g}, "
        f"relative error {row.rel_error:.3g} > tolerance {row.tolerance:.3g}"
    )


def test_suite_covers_every_benchmark_and_law(quick_rows):
    tests = {r.test for r in quick_rows}
    for k in range(1, 9):
        assert any(t.startswith(f"co{k}_") for t in tests), f"Chung & Ooi test {k} missing"
    for seed in ("seed001_units", "seed003_aluminium", "seed004_linear", "seed004_models"):
        assert seed in tests
    assert "seed004_dissipation" in tests
    for law in MODELS:
        assert check_name(law.family, law.name) in tests


def test_json_has_exactly_the_row_keys(quick_rows, tmp_path):
    path = tmp_path / "rows.json"
    write_json(quick_rows, path)
    data = json.loads(path.read_text())
    assert isinstance(data, list) and len(data) == len(quick_rows)
    for obj, row in zip(data, quick_rows, strict=True):
        assert list(obj) == list(ROW_KEYS)
        assert obj["test"] == row.test and obj["passed"] is row.passed
        assert obj["value"] == pytest.approx(row.value, rel=1e-15)


def test_cli_verify_prints_writes_and_sets_the_exit_code(quick_rows, tmp_path, monkeypatch, capsys):
    import grainflow.verify as verify

    monkeypatch.setattr(verify, "run_suite", lambda **kw: list(quick_rows))
    out = tmp_path / "v.json"
    assert cli.main(["verify", "--quick", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "PASS" in text and "rel. error" in text
    assert [list(o) for o in json.loads(out.read_text())] == [list(ROW_KEYS)] * len(quick_rows)
    bad = Row("fake", "a failing row", 1.0, 2.0, 1.0, 0.01, False)
    monkeypatch.setattr(verify, "run_suite", lambda **kw: [*quick_rows, bad])
    assert cli.main(["verify"]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_models_lists_every_law(capsys):
    assert cli.main(["models"]) == 0
    text = capsys.readouterr().out
    assert text.strip() == format_models().strip()
    for law in MODELS:
        assert f'"{law.name}"' in text
        for p in law.params:
            assert p.key in text and p.units in text
    for family, names in SCOPE.items():
        for name in names:
            assert get_law(family, name).family == family


def test_models_and_engine_laws_are_the_same_set():
    """Both directions: every law the engine has is in MODELS, and every MODELS entry is a
    law the engine has (one entry per family and name)."""
    registry = [(law.family, law.name) for law in MODELS]
    assert len(registry) == len(set(registry)), "a law is listed twice"
    engine = {(family, name) for family, names in ENGINE_LAWS.items() for name in names}
    assert set(FAMILIES) == set(ENGINE_LAWS)
    missing = engine - set(registry)
    assert not missing, f"engine laws not in MODELS: {sorted(missing)}"
    extra = set(registry) - engine
    assert not extra, f"MODELS entries the engine does not have: {sorted(extra)}"


def test_every_law_has_checks_and_real_parameters():
    keywords = set(inspect.signature(Simulation.set_contact).parameters)
    # [contact] keys of scenario files only
    scenario_keys = {
        "cohesion_weight_ratio",
        "water_content",
        "bridges_per_particle",
        "liquid_density",
    }
    scenario_src = inspect.getsource(scenario)
    for key in scenario_keys:
        assert f'"{key}"' in scenario_src
    for law in MODELS:
        assert (law.family, law.name) in LAW_CHECKS, f"no checks for {law.family} {law.name}"
        for p in law.params:
            assert p.key in keywords | scenario_keys, (
                f"{law.name}: {p.key} is not a set_contact keyword"
            )
    # every parameter keyword of set_contact belongs to some law of MODELS
    listed = {p.key for law in MODELS for p in law.params}
    unlisted = keywords - SELECTORS - {"self"} - listed
    assert not unlisted, f"set_contact keywords no law of MODELS lists: {sorted(unlisted)}"
    # a cohesion sub-model is switched on by its keyword, which is one of its parameters
    for name, key in COHESION_KEYS.items():
        assert key in {p.key for p in get_law("cohesion", name).params}
    assert {c for (f, c) in LAW_CHECKS if f == "cohesion"} == set(COHESION_KEYS)


def test_dissipation_measure_of_the_linear_law_is_the_geometric_mean():
    """With a speed-independent restitution e, contact k rebounds at e^k u_imp, so
    epsilon = 1 - (1/n) sum_k e^(2k); for n = 1 that is 1 - e^2."""
    e = 0.7
    for n in (1, 3):
        d = dissipation_measure(
            {"normal": "linear", "stiffness": 2e5, "restitution": e}, n, steps_per_contact=1000
        )
        assert len(d["rebound_speeds"]) == n
        ref = 1.0 - sum(e ** (2 * k) for k in range(1, n + 1)) / n
        assert d["epsilon"] == pytest.approx(ref, abs=2e-3)


@pytest.mark.parametrize("e", [0.05, 0.3, 0.8, 0.99, 1.0])
def test_linear_helpers_round_trip(e: float):
    m = 2.3e-4
    k, c = linear_from_restitution(e, k=2e5, m_eff=m)
    assert k == 2e5
    e2, tc = linear_restitution(k, c, m)
    assert e2 == pytest.approx(e, rel=1e-12)
    k3, c3 = linear_from_restitution(e, t_c=tc, m_eff=m)
    assert k3 == pytest.approx(k, rel=1e-12)
    assert c3 == pytest.approx(c, rel=1e-12, abs=1e-300)
    e4, tc4 = linear_restitution(k3, c3, m)
    assert (e4, tc4) == pytest.approx((e, tc), rel=1e-12)


def test_linear_helpers_refuse_bad_input_and_overdamping():
    with pytest.raises(ValueError):
        linear_from_restitution(0.5, m_eff=1.0)
    with pytest.raises(ValueError):
        linear_from_restitution(0.5, t_c=1.0, k=1.0, m_eff=1.0)
    with pytest.raises(ValueError):
        linear_from_restitution(0.0, k=1.0, m_eff=1.0)
    assert linear_restitution(1.0, 10.0, 1.0) == (0.0, math.inf)


def test_hertz_theory_is_consistent():
    es, rs, ms, v = 3.3e10, 3.75e-4, 2.4e-6, 0.05
    h = hertz_theory(es, rs, ms, v)
    k = 4 / 3 * es * math.sqrt(rs)
    # energy balance 1/2 m* v^2 = 2/5 K delta_max^(5/2), and F = K delta^(3/2)
    assert 0.5 * ms * v**2 == pytest.approx(0.4 * k * h["delta_max"] ** 2.5, rel=1e-12)
    assert h["f_max"] == pytest.approx(k * h["delta_max"] ** 1.5, rel=1e-12)
    assert h["t_c"] == pytest.approx(2.9432 * h["delta_max"] / v, rel=1e-12)
