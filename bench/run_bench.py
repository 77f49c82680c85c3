#!/usr/bin/env python3
"""Settled-bed benchmark: grainflow against LAMMPS and LIGGGHTS, same machine, same run.

For every core count asked for (default: 1 and all cores), runs grainflow and then
each peer one after the other on the 80,000-sphere settled bed, prints a table of
particle-steps per second (atoms*steps/loop time) with the ratio grainflow/peer,
cross-checks grainflow's final kinetic energy against the peers', and appends a
dated section to bench/RESULTS.md.

    python3 bench/run_bench.py                      # full run (3000 steps)
    python3 bench/run_bench.py --quick              # smoke check, nothing written
    python3 bench/run_bench.py --no-peers --cores 1
    python3 bench/run_bench.py --no-grainflow --peers lammps,liggghts

Each grainflow configuration runs in a fresh subprocess (``--grainflow-worker``
mode of this script) so that thread-pool settings do not leak from one run to the
next and its peak resident memory is its own (os.wait4 on the child).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH_DIR))

import peers  # noqa: E402  (bench/peers.py)

REPO_ROOT = BENCH_DIR.parent
TOML = BENCH_DIR / "settled80k.toml"
RESULTS = BENCH_DIR / "RESULTS.md"
QUICK_STEPS = 300
RESULT_TAG = "GRAINFLOW_RESULT "

RESULTS_HEADER = """# Benchmark results: settled bed, 80,000 spheres

Workload: `../shared/bench/` (see its README): 80,000 polydisperse spheres at rest on a
frictional floor, periodic in x and y, Hertz normal contact with viscous damping and a
tangential history spring capped by Coulomb friction (mu = 0.5), dt = 2.5e-6 s, gravity,
neighbour skin 0.2 mm checked every step. grainflow runs `bench/settled80k.toml`, the
equivalent of `lammps_hertz_history.in`.

Method (`python3 bench/run_bench.py`, see `bench/README.md`):
- particle-steps/s = atoms x steps / loop time. For the peers the loop time is the one
  LAMMPS/LIGGGHTS print (`Loop time of ...`); for grainflow it is the wall time of
  `run_steps(steps)` after `prepare()` (set-up and neighbour-list build not timed).
- "cores" is MPI ranks for the peers (one OpenMP thread each) and threads for grainflow.
- Every ratio grainflow/peer is taken from one run of this script, in which the codes
  ran one after the other on the same machine; figures from different sections (or
  different machines) are not comparable.
- Kinetic energy: translational, sum(m v^2)/2, at the last step (LAMMPS/LIGGGHTS thermo
  `ke`). Unless a section says "best of R repetitions", each figure is one measurement:
  expect a few percent of noise, more on a shared or virtual machine.
"""


# --------------------------------------------------------------------------- machine


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def mem_total_gib() -> float | None:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemTotal:"):
                    return int(line.split()[1]) / 2**20
    except OSError:
        pass
    return None


def _first_line(argv: list[str]) -> str | None:
    try:
        out = subprocess.run(argv, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    for line in (out.stdout + out.stderr).splitlines():
        if line.strip():
            return line.strip()
    return None


def machine_info() -> dict:
    info = {
        "cpu_model": cpu_model(),
        "cores": os.cpu_count(),
        "mem_gib": mem_total_gib(),
        "os": platform.platform(),
        "python": platform.python_version(),
        "executables": peers.executables(),
    }
    if info["executables"].get("mpirun"):
        info["mpirun_version"] = _first_line([info["executables"]["mpirun"], "--version"])
    try:
        git = subprocess.run(
            ["git", "-C", str(REPO_ROOT), "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            timeout=30,
        )
        info["git"] = git.stdout.strip() if git.returncode == 0 else "no commit yet"
    except (OSError, subprocess.TimeoutExpired):
        info["git"] = None
    return info


# --------------------------------------------------------------------------- grainflow


def grainflow_worker(toml: str, threads: int, steps: int) -> int:
    """Child-process side: build, time run_steps, print one JSON line, exit."""
    import resource

    out: dict = {"threads": threads, "steps": steps}
    try:
        try:
            import grainflow
        except ImportError:
            sys.path.insert(0, str(REPO_ROOT / "python"))
            import grainflow
        from grainflow import Simulation

        out["version"] = getattr(grainflow, "__version__", None)
        t0 = time.perf_counter()
        sim = Simulation.from_toml(toml, overrides={"threads": threads})
        sim.prepare()  # neighbour lists etc., not timed
        out["prepare_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        sim.run_steps(steps)
        out["loop_time_s"] = time.perf_counter() - t0
        obs = sim.observables()
        out["kinetic_energy"] = float(obs["kinetic_energy"])
        if "rotational_energy" in obs:
            out["rotational_kinetic_energy"] = float(obs["rotational_energy"])
        try:
            out["atoms"] = int(len(sim.positions))
        except Exception:  # particle count then comes from the data file header
            pass
    except Exception as exc:  # reported to the parent, which carries on with the peers
        out["error"] = f"{type(exc).__name__}: {exc}"
    out["peak_rss_kb_self"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(RESULT_TAG + json.dumps(out), flush=True)
    return 0 if "error" not in out else 3


def run_grainflow(
    threads: int, steps: int, work_dir: Path, atoms: int, timeout_s: float | None
) -> dict | None:
    """Run one grainflow configuration in a fresh subprocess; None (printed) on failure."""
    argv = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--grainflow-worker",
        "--threads",
        str(threads),
        "--steps",
        str(steps),
        "--toml",
        str(TOML),
    ]
    env = dict(os.environ)
    for var in ("RAYON_NUM_THREADS", "OMP_NUM_THREADS", "GRAINFLOW_THREADS"):
        env[var] = str(threads)
    out_path = work_dir / f"grainflow.t{threads}.s{steps}.out"
    res = peers.run_command(argv, cwd=REPO_ROOT, stdout_path=out_path, timeout_s=timeout_s, env=env)
    text = out_path.read_text(errors="replace")
    data = None
    for line in text.splitlines():
        if line.startswith(RESULT_TAG):
            data = json.loads(line[len(RESULT_TAG) :])
    if res["timed_out"]:
        print(f"[grainflow] threads={threads}: timed out after {timeout_s} s; see {out_path}")
        return None
    if data is None or "error" in data:
        why = data["error"] if data else f"exit {res['returncode']}, no result line"
        print(f"[grainflow] threads={threads} unavailable: {why} (see {out_path})")
        return {"error": why}
    n = data.get("atoms", atoms)
    return {
        "code": "grainflow",
        "style": "hertz + mindlin history",
        "key": "grainflow",
        "ranks": threads,
        "steps": steps,
        "atoms": n,
        "loop_time_s": data["loop_time_s"],
        "particle_steps_per_s": n * steps / data["loop_time_s"],
        "kinetic_energy": data["kinetic_energy"],
        "rotational_kinetic_energy": data.get("rotational_kinetic_energy"),
        "prepare_s": data.get("prepare_s"),
        "version": f"grainflow {data.get('version') or '?'}",
        "wall_s": res["wall_s"],
        "peak_rss_kb": res["peak_rss_kb"],
        "log": str(out_path),
    }


# --------------------------------------------------------------------------- report


def _label(r: dict) -> str:
    return f"{r['code']} {r['style']}"


def _fmt(x, spec: str, missing: str = "—") -> str:
    return missing if x is None else format(x, spec)


def build_rows(results: list[dict]) -> list[dict]:
    """Table rows with the ratio grainflow/peer at the same core count."""
    gf = {r["ranks"]: r for r in results if r["code"] == "grainflow"}
    rows = []
    for r in results:
        g = gf.get(r["ranks"])
        ratio = None
        if r["code"] != "grainflow" and g is not None:
            ratio = g["particle_steps_per_s"] / r["particle_steps_per_s"]
        ke_rel = None  # only against a peer with the same contact law
        same = r.get("same_law", getattr(peers.PEERS.get(r["key"]), "same_law", False))
        if r["code"] != "grainflow" and g is not None and r.get("kinetic_energy") and same:
            ke_rel = g["kinetic_energy"] / r["kinetic_energy"] - 1.0
        rows.append({**r, "ratio": ratio, "ke_rel": ke_rel})
    return rows


def format_table(rows: list[dict], markdown: bool = False) -> str:
    head = [
        "code / style",
        "cores",
        "particle-steps/s",
        "loop time (s)",
        "grainflow / peer",
        "final KE (J)",
        "grainflow KE / peer KE - 1",
        "peak RSS (MiB)",
    ]
    body = []
    for r in rows:
        body.append(
            [
                _label(r),
                str(r["ranks"]),
                _fmt(r["particle_steps_per_s"], ".3e"),
                _fmt(r["loop_time_s"], ".2f"),
                _fmt(r["ratio"], ".2f") if r["code"] != "grainflow" else "—",
                _fmt(r.get("kinetic_energy"), ".6e"),
                _fmt(r["ke_rel"], "+.2e")
                if r["ratio"] is None or r["ke_rel"] is not None
                else "other law",
                _fmt(r["peak_rss_kb"] / 1024 if r.get("peak_rss_kb") else None, ".0f"),
            ]
        )
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
        lines += ["| " + " | ".join(b) + " |" for b in body]
        return "\n".join(lines)
    widths = [
        max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)
    ]
    fmt = "  ".join(f"{{:<{w}}}" if i == 0 else f"{{:>{w}}}" for i, w in enumerate(widths))
    lines = [fmt.format(*head), fmt.format(*("-" * w for w in widths))]
    lines += [fmt.format(*b) for b in body]
    return "\n".join(lines)


def format_thermo(results: list[dict]) -> str:
    """Kinetic energy at each thermo step of the peers (translational, J)."""
    lines = []
    for r in results:
        if r.get("thermo"):
            cols = ", ".join(f"{t['step']}: {t['ke']:.6e}" for t in r["thermo"])
            lines.append(f"- {_label(r)}, {r['ranks']} core(s): {cols}")
    return "\n".join(lines)


def results_section(
    info: dict,
    args,
    results: list[dict],
    notes: list[str],
    now: _dt.datetime | None = None,
    per_rep: list[str] | None = None,
) -> str:
    now = now or _dt.datetime.now(_dt.UTC)
    rows = build_rows(results)
    versions = sorted({r["version"] for r in results if r.get("version")})
    # executable names only: no paths of the machine in the committed results
    exes = ", ".join(f"`{k}` {'found' if v else 'missing'}" for k, v in info["executables"].items())
    mem = f", {info['mem_gib']:.0f} GiB RAM" if info.get("mem_gib") else ""
    out = [
        f"## {now:%Y-%m-%d %H:%M} UTC: {info['cpu_model']}, {info['cores']} cores",
        "",
        f"- machine: {info['cpu_model']}, {info['cores']} logical cores{mem}; {info['os']}",
        f"- date: {now.isoformat(timespec='seconds')}",
        f"- workload: settled80k, {args.steps} steps, cores {','.join(map(str, args.cores))}",
        f"- codes: {', '.join(versions) if versions else '—'}; {exes}"
        + (f"; {info['mpirun_version']}" if info.get("mpirun_version") else ""),
        f"- grainflow tree: {info.get('git') or 'unknown'}",
    ]
    out += [f"- note: {n}" for n in notes]
    out += ["", format_table(rows, markdown=True), ""]
    spread = [
        f"- {_label(r)}, {r['ranks']} core(s): " + ", ".join(f"{t:.2f}" for t in r["loop_times_s"])
        for r in results
        if len(r.get("loop_times_s", [])) > 1
    ]
    if spread:
        out += ["Loop times of all repetitions (s):", "", *spread, ""]
    if per_rep:
        out += ["Ratios within each repetition (grainflow then the peers):", "", *per_rep, ""]
    thermo = format_thermo(results)
    if thermo:
        out += ["Peer kinetic energy (translational, J) at each thermo step:", "", thermo, ""]
    rot = [
        f"- {_label(r)}, {r['ranks']} core(s): {r['rotational_kinetic_energy']:.7e}"
        for r in results
        if r.get("rotational_kinetic_energy") is not None
    ]
    if rot:
        out += ["Rotational kinetic energy at the last step (J):", "", *rot, ""]
    return "\n".join(out) + "\n"


def append_results(section: str, path: Path = RESULTS) -> None:
    if not path.exists() or not path.read_text().strip():
        path.write_text(RESULTS_HEADER + "\n")
    with open(path, "a") as fh:
        fh.write("\n" + section)


def best_of(runs: list[dict]) -> list[dict]:
    """One result per (code/style, cores): the fastest run, with all loop times kept."""
    best: dict[tuple, dict] = {}
    for r in runs:
        k = (r["key"], r["ranks"])
        times = best.get(k, {}).get("loop_times_s", []) + [r["loop_time_s"]]
        if k not in best or r["particle_steps_per_s"] > best[k]["particle_steps_per_s"]:
            best[k] = dict(r)
        best[k]["loop_times_s"] = times
    order = {k: i for i, k in enumerate(["grainflow", *peers.PEERS])}
    return sorted(best.values(), key=lambda r: (r["ranks"], order.get(r["key"], 99)))


def ratios_by_repetition(runs: list[dict]) -> list[str]:
    """grainflow / peer within each repetition, per peer and core count (one line each).

    The table's ratio divides each code's best repetition, which may come from different
    minutes of a noisy machine; these ratios (`build_rows` of one repetition's runs)
    pair runs that followed each other.
    """
    lines: dict[tuple, list[str]] = {}
    for rep in sorted({r["rep"] for r in runs}):
        for row in build_rows([r for r in runs if r["rep"] == rep]):
            if row["ratio"] is not None:
                lines.setdefault((row["ranks"], _label(row)), []).append(f"{row['ratio']:.2f}")
    return [
        f"- grainflow / {label}, {ranks} core(s): {', '.join(v)}"
        for (ranks, label), v in sorted(lines.items())
    ]


# --------------------------------------------------------------------------- main


def _int_list(text: str) -> list[int]:
    vals = []
    for tok in text.split(","):
        if tok.strip():
            v = int(tok)
            if v < 1:
                raise argparse.ArgumentTypeError("core counts must be >= 1")
            if v not in vals:
                vals.append(v)
    if not vals:
        raise argparse.ArgumentTypeError("empty core list")
    return vals


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ncpu = os.cpu_count() or 1
    default_cores = "1" if ncpu == 1 else f"1,{ncpu}"
    ap = argparse.ArgumentParser(
        description="grainflow vs LAMMPS/LIGGGHTS on the settled 80k-sphere bed."
    )
    ap.add_argument(
        "--steps",
        type=int,
        default=None,
        help=f"time steps per run (default {peers.DEFAULT_STEPS}; {QUICK_STEPS} with --quick)",
    )
    ap.add_argument(
        "--peers",
        default=",".join(peers.PEERS),
        help=f"comma-separated peers to run (default: {','.join(peers.PEERS)})",
    )
    ap.add_argument(
        "--cores",
        type=_int_list,
        default=_int_list(default_cores),
        help=f"comma-separated core counts (default {default_cores}: 1 and os.cpu_count())",
    )
    ap.add_argument("--no-peers", action="store_true", help="run grainflow only")
    ap.add_argument("--no-grainflow", action="store_true", help="run the peers only")
    ap.add_argument(
        "--quick",
        action="store_true",
        help=f"smoke check: {QUICK_STEPS} steps, results not written (unless --write)",
    )
    ap.add_argument("--write", action="store_true", help="append to RESULTS.md even with --quick")
    ap.add_argument("--no-write", action="store_true", help="do not append to RESULTS.md")
    ap.add_argument(
        "--results",
        type=Path,
        default=RESULTS,
        help="results file to append to (default bench/RESULTS.md)",
    )
    ap.add_argument("--json", type=Path, default=None, help="also dump raw results here")
    ap.add_argument(
        "--note",
        action="append",
        default=[],
        help="free-text note for the results section (repeatable)",
    )
    ap.add_argument(
        "--erot",
        action="store_true",
        help="peers also print the rotational KE (compute erotate/sphere)",
    )
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="repeat the whole sequence R times and keep the fastest run of "
        "each configuration (default 1)",
    )
    ap.add_argument(
        "--timeout",
        type=float,
        default=peers.DEFAULT_TIMEOUT_S,
        help="seconds allowed per run (default %(default)s)",
    )
    # child-process mode (internal)
    ap.add_argument("--grainflow-worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--threads", type=int, default=1, help=argparse.SUPPRESS)
    ap.add_argument("--toml", default=str(TOML), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.steps is None:
        args.steps = QUICK_STEPS if args.quick else peers.DEFAULT_STEPS
    if args.steps < 1:
        ap.error("--steps must be >= 1")
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    args.peer_keys = (
        [] if args.no_peers else [p.strip() for p in args.peers.split(",") if p.strip()]
    )
    bad = [p for p in args.peer_keys if p not in peers.PEERS]
    if bad:
        ap.error(f"unknown peer(s) {bad}; choose from {','.join(peers.PEERS)}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.grainflow_worker:
        return grainflow_worker(args.toml, args.threads, args.steps)

    work = peers.prepare_workdir()  # settled80k.toml reads bench/_work/settled80k.data
    atoms = peers.read_data_box(work / peers.DATA_NAME).get("atoms", 80000)
    info = machine_info()
    print(
        f"machine: {info['cpu_model']}, {info['cores']} cores; steps {args.steps}; "
        f"cores {args.cores}; peers {args.peer_keys or 'none'}"
    )

    runs: list[dict] = []
    notes: list[str] = list(args.note)
    gf_reason = None
    for n, rep in ((n, rep) for rep in range(args.repeat) for n in args.cores):
        if args.repeat > 1 and n == args.cores[0]:
            print(f"== repetition {rep + 1}/{args.repeat}")
        if not args.no_grainflow:
            print(f"-- grainflow, {n} thread(s), {args.steps} steps ...", flush=True)
            r = run_grainflow(n, args.steps, work, atoms, args.timeout)
            if r is not None and "error" not in r:
                runs.append({**r, "rep": rep})
                print(
                    f"   {r['particle_steps_per_s']:.3e} particle-steps/s, "
                    f"KE {r['kinetic_energy']:.6e} J"
                )
            else:
                gf_reason = (r or {}).get("error", "timed out")
        for key in args.peer_keys:
            p = peers.PEERS[key]
            print(f"-- {p.code} {p.style}, {n} rank(s), {args.steps} steps ...", flush=True)
            try:
                r = peers.run_peer(
                    key,
                    ranks=n,
                    steps=args.steps,
                    work_dir=work,
                    timeout_s=args.timeout,
                    rotational_ke=args.erot,
                    prepare=False,
                )
            except peers.PeerError as exc:
                print(f"   failed: {exc}")
                notes.append(
                    f"{p.code} {p.style} on {n} rank(s) failed: {str(exc).splitlines()[0]}"
                )
                continue
            if r is not None:
                runs.append({**r, "rep": rep})
                print(
                    f"   {r['particle_steps_per_s']:.3e} particle-steps/s, "
                    f"KE {r['kinetic_energy']:.6e} J"
                )

    results = best_of(runs)
    per_rep = ratios_by_repetition(runs) if args.repeat > 1 else []
    if args.repeat > 1:
        notes.append(
            f"best of {args.repeat} repetitions (each: grainflow then the peers, every core count)"
        )
    if not any(r["code"] == "grainflow" for r in results):
        notes.append(
            "peers only, grainflow pending"
            + (f" ({gf_reason})" if gf_reason and not args.no_grainflow else "")
        )
    if args.quick:
        notes.append(f"quick smoke check ({args.steps} steps)")

    print()
    print(format_table(build_rows(results)))
    if per_rep:
        print("\nRatios within each repetition:\n" + "\n".join(per_rep))
    thermo = format_thermo(results)
    if thermo:
        print("\nPeer kinetic energy (translational, J) at each thermo step:\n" + thermo)

    if args.json is not None:
        args.json.write_text(
            json.dumps(
                {"machine": info, "steps": args.steps, "results": results, "notes": notes}, indent=1
            )
        )
    write = not args.no_write and (args.write or not args.quick)
    if write and results:
        append_results(results_section(info, args, results, notes, per_rep=per_rep), args.results)
        print(f"\nappended to {args.results}")
    return 0 if results else 1


if __name__ == "__main__":
    sys.exit(main())
