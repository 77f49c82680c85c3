"""The benchmark report's arithmetic (bench/run_bench.py), on made-up runs."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


@pytest.fixture(scope="module")
def run_bench():
    sys.path.insert(0, str(BENCH))  # run_bench imports its neighbour peers.py
    try:
        spec = importlib.util.spec_from_file_location("run_bench", BENCH / "run_bench.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        yield mod
    finally:
        sys.path.remove(str(BENCH))


def _run(code: str, key: str, ranks: int, rate: float, rep: int) -> dict:
    return {
        "code": code,
        "style": "s",
        "key": key,
        "ranks": ranks,
        "particle_steps_per_s": rate,
        "loop_time_s": 1.0 / rate,
        "rep": rep,
    }


def test_ratios_pair_runs_of_the_same_repetition(run_bench):
    # grainflow is fastest in repetition 0, the peer in repetition 1: the table's
    # best-of ratio (8/5 = 1.6) is neither of the ratios within a repetition
    runs = [
        _run("grainflow", "grainflow", 1, 8.0, 0),
        _run("LAMMPS", "lammps", 1, 4.0, 0),
        _run("grainflow", "grainflow", 1, 7.0, 1),
        _run("LAMMPS", "lammps", 1, 5.0, 1),
        _run("grainflow", "grainflow", 2, 12.0, 1),
        _run("LAMMPS", "lammps", 2, 10.0, 1),
    ]
    lines = run_bench.ratios_by_repetition(runs)
    assert lines == [
        "- grainflow / LAMMPS s, 1 core(s): 2.00, 1.40",
        "- grainflow / LAMMPS s, 2 core(s): 1.20",
    ]
    best = {(r["key"], r["ranks"]): r for r in run_bench.best_of(runs)}
    assert best[("grainflow", 1)]["particle_steps_per_s"] == 8.0
    assert best[("lammps", 1)]["particle_steps_per_s"] == 5.0
    assert best[("lammps", 1)]["loop_times_s"] == [0.25, 0.2]


def test_a_peer_without_a_grainflow_run_in_its_repetition_has_no_ratio(run_bench):
    runs = [
        _run("grainflow", "grainflow", 1, 8.0, 0),
        _run("LAMMPS", "lammps", 1, 4.0, 1),
    ]
    assert run_bench.ratios_by_repetition(runs) == []
