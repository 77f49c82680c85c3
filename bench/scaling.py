"""Cost per particle-step against particle count (1e3 to 1e6), engine memory per
particle, and the time to write one H5MD frame.

Workload: a dense bed (simple cubic stack at 0.99 d spacing, every neighbour touching)
on a floor, periodic in x and y, gravity, the contact law of bench/settled80k.toml
(LAMMPS gran/hertz/history numbers). Writes bench/scaling.png and prints a table.

Small beds repeat each measurement, best of up to 20 (see ``--work`` and
``--max-repeat``). A 1e3 bed runs 100 steps in about 10 ms, and this machine's noise
swings that by 50 %. Every size is measured at least ``--min-repeat`` times (3): the
machine's slow spells last seconds, as long as one window of the 1e6 bed, and the best of
one window against the best of twenty would count the noise against the large beds.
The windows are split over ``--rounds`` (3) rounds, each of which measures every size in
turn (the peers too): a spell of tens of seconds, which once held all three windows of
the 1e6 bed, then falls on one window of several sizes.
The step count is the same for every size, so that every bed is still the dense stack
when timed.
With ``--peers`` (the default when ``lmp`` or ``liggghts`` is on PATH) each bed is also
written as a LAMMPS data file and run by the peers' shipped benchmark inputs
(``lammps_hertz_history.in``, ``liggghts_hertz_history.in`` from ../shared/bench, through
``peers.run_peer``: only the data file, the step count and the thermo interval change),
on one MPI rank; the plot shows all codes.

Each window holds the list builds that the settling stack triggers (one, at step 79, at
every size); their share of the window is printed beside the cost, from the engine's
``rebuild`` timer.

    python bench/scaling.py [--sizes 1000,10000,100000,1000000] [--steps 100] [--threads 1]
                            [--min-repeat 3] [--rounds 3]
                            [--compact | --no-compact]
                            [--peers | --no-peers]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from grainflow import Simulation
from grainflow.io import H5MDWriter

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import peers  # noqa: E402  (bench/peers.py, next to this file)

PEER_KEYS = ("lammps", "liggghts")


def run_peers_on(
    sim: Simulation, steps: int, work: Path, repeat: int, rss: dict[str, float] | None = None
) -> dict[str, float]:
    """Best particle-steps per second of each installed peer on the state of ``sim``,
    over ``repeat`` runs of the same input; with ``rss``, each peer's peak resident
    memory (bytes, the largest rank) goes there too."""
    shared = Path(os.environ.get("GRAINFLOW_SHARED_BENCH", peers.DEFAULT_SHARED_BENCH))
    sim.write_lammps_data(work / "bed.data")
    out: dict[str, float] = {}
    for key in PEER_KEYS:
        peer = peers.PEERS[key]
        shutil.copyfile(shared / peer.input_file, work / peer.input_file)
        for _ in range(repeat):
            try:
                res = peers.run_peer(
                    peer, 1, steps, work_dir=work, prepare=False, data_file="bed.data"
                )
            except peers.PeerError as e:
                print(f"[scaling] {peer.code} failed on N={sim.n}: {e}")
                break
            if res is None:
                break
            out[key] = max(res["particle_steps_per_s"], out.get(key, 0.0))
            if rss is not None and res.get("peak_rss_kb"):
                rss[key] = max(1024.0 * res["peak_rss_kb"], rss.get(key, 0.0))
    return out


def _vm_kb(field: str) -> int:
    """A ``/proc/self/status`` figure in kB (``VmHWM``: the peak resident memory)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise KeyError(field)


def probe_memory(n: int, threads: int, steps: int, compact: bool | None = None) -> None:
    """In a fresh process: the bed of ``n`` particles through the measured window (10
    warm-up steps and ``steps`` more, one list build on the way), then print the
    process's peak resident memory, the peak before the bed was made (the interpreter
    with numpy and grainflow loaded), the engine's arrays and the memory the kernel may
    take back (``LazyFree``: freed blocks kept for the next list build), as JSON."""
    start = _vm_kb("VmHWM")
    sim = bed(n, threads, compact)
    sim.prepare()
    sim.run_steps(10 + steps)
    lazy = 0
    try:
        with open("/proc/self/smaps_rollup") as f:
            lazy = next(int(ln.split()[1]) for ln in f if ln.startswith("LazyFree:"))
    except (OSError, StopIteration):
        pass
    print(
        json.dumps(
            {
                "n": sim.n,
                "peak_rss_kb": _vm_kb("VmHWM"),
                "start_kb": start,
                "lazy_free_kb": lazy,
                "engine_bytes": sim.engine.memory_bytes,
            }
        )
    )


def grainflow_memory(n: int, threads: int, steps: int, compact: bool | None = None) -> dict | None:
    """:func:`probe_memory` in a child process (a process's peak memory is its own)."""
    if not Path("/proc/self/status").exists():
        return None
    cmd = [sys.executable, str(Path(__file__).resolve()), "--probe-memory", str(n)]
    cmd += ["--threads", str(threads), "--steps", str(steps)]
    if compact is not None:
        cmd.append("--compact" if compact else "--no-compact")
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        print(f"[scaling] memory probe for N={n} failed: {res.stderr[-500:]}")
        return None
    return json.loads(res.stdout.strip().splitlines()[-1])


def bed(n: int, threads: int, compact: bool | None = None) -> Simulation:
    d = 1e-3
    a = 0.99 * d
    layers = 10
    side = max(int(round(np.sqrt(n / layers))), 3)
    L = side * a
    sim = Simulation(
        3,
        (0, 0, 0),
        (L, L, layers * a + 0.01),
        (True, True, False),
        gravity=(0, 0, -9.81),
        dt=2.5e-6,
        skin=2e-4,
        threads=threads,
        compact_pairs=compact,
    )
    sim.add_material("bead", 2500.0, 1e8, 0.3)
    sim.set_contact(
        "hertz",
        stiffness=7.3e7,
        damping=2e5,
        tangential="mindlin",
        tangential_stiffness=2.1e7,
        tangential_damping=1e5,
        friction=0.5,
    )
    sim.add_wall([0, 0, 0], [0, 0, 1], "bead")
    g = (np.indices((side, side, layers)).reshape(3, -1).T + 0.5) * a
    sim.add_particles(0.5 * d, g)
    return sim


def describe(sim: Simulation) -> dict:
    """What a measured bed shows besides its time: its size, the engine's memory (in all,
    by array), listed pairs and contacts per particle, and the time to write one H5MD
    frame of it (position, velocity, spin, radius, id)."""
    o = sim.observables()
    with tempfile.TemporaryDirectory() as tmp:
        w = H5MDWriter(
            Path(tmp) / "f.h5",
            dimension=3,
            box_lo=sim.box[0],
            box_hi=sim.box[1],
            periodic=sim.box[2],
        )
        arrays = {
            k: sim.array(k) for k in ("position", "velocity", "angular_velocity", "radius", "id")
        }
        t1 = time.perf_counter()
        w.write_frame(sim.step, sim.time, arrays)
        t_h5 = time.perf_counter() - t1
        w.close()
    return {
        "n": sim.n,
        "bytes_per_particle": sim.engine.memory_bytes / sim.n,
        "memory": sim.engine.memory_breakdown(),
        "list_pairs_per_particle": sim.engine.list_pairs / sim.n,
        "contacts_per_particle": 2 * o["contact_count"] / sim.n,
        "h5_frame_s": t_h5,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000,100000,1000000")
    ap.add_argument("--steps", type=int, default=100, help="steps per measurement")
    ap.add_argument(
        "--work",
        type=float,
        default=2e7,
        help="small beds repeat the measurement (best of up to --max-repeat) to reach "
        "this many particle-steps; the step count stays the same, so that the bed stays "
        "dense",
    )
    ap.add_argument("--max-repeat", type=int, default=20)
    ap.add_argument(
        "--min-repeat",
        type=int,
        default=3,
        help="every size repeats the measurement at least this many times (best kept)",
    )
    ap.add_argument(
        "--rounds",
        type=int,
        default=3,
        help="split each size's measurements over this many rounds, each of which takes "
        "every size in turn (best kept over all)",
    )
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument(
        "--compact",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="grainflow with the compact pair layout on every bed (--compact), on none "
        "(--no-compact), or from 200,000 particles (the default)",
    )
    ap.add_argument("--png", default=str(HERE / "scaling.png"))
    have_peer = any(peers.find_executable(peers.PEERS[k].executable) for k in PEER_KEYS)
    ap.add_argument("--peers", action=argparse.BooleanOptionalAction, default=have_peer)
    ap.add_argument(
        "--memory",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="measure each code's peak resident memory per size (grainflow in a child "
        "process of its own)",
    )
    ap.add_argument("--probe-memory", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.probe_memory is not None:
        probe_memory(args.probe_memory, args.threads, args.steps, args.compact)
        return
    sizes = [int(s) for s in args.sizes.split(",")]
    # windows per size in all, and per round: the rounds take every size in turn, so a
    # slow spell of the machine (tens of seconds) falls on one window of several sizes
    # instead of on every window of one of them
    rounds = max(1, args.rounds)
    total = {
        n: int(min(args.max_repeat, max(args.min_repeat, args.work // (n * args.steps))))
        for n in sizes
    }
    per_round = {n: -(-total[n] // rounds) for n in sizes}
    # per size: the best window (its time and the list builds inside it), the peers'
    # best rates and peak memory, and what the first round's last bed showed
    best = {n: (float("inf"), 0.0) for n in sizes}
    peer_ps: dict[int, dict[str, float]] = {n: {} for n in sizes}
    peer_rss: dict[int, dict[str, float]] = {n: {} for n in sizes}
    shown: dict[int, dict] = {}
    for rnd in range(rounds):
        for n in sizes:
            if args.peers:
                # the peers take their windows in the same rounds (best kept over all)
                with tempfile.TemporaryDirectory() as tmp:
                    got = run_peers_on(
                        bed(n, args.threads),
                        args.steps,
                        Path(tmp),
                        per_round[n],
                        peer_rss[n] if args.memory else None,
                    )
                for key, v in got.items():
                    peer_ps[n][key] = max(v, peer_ps[n].get(key, 0.0))
            for _ in range(per_round[n]):
                sim = bed(n, args.threads, args.compact)
                sim.prepare()
                sim.run_steps(10)  # warm up
                b0 = sim.engine.timers()["rebuild"]
                t0 = time.perf_counter()
                sim.run_steps(args.steps)
                dt = time.perf_counter() - t0
                # with the list builds inside the window (the stack's settling moves
                # every bed's particles alike, so each window holds the same builds)
                best[n] = min(best[n], (dt, sim.engine.timers()["rebuild"] - b0))
            print(
                f"[scaling] round {rnd + 1}/{rounds} N={sim.n}: best so far "
                f"{best[n][0] / (sim.n * args.steps) * 1e9:.1f} ns per particle-step",
                flush=True,
            )
            if rnd == 0:
                gf_mem = (
                    grainflow_memory(n, args.threads, args.steps, args.compact)
                    if args.memory
                    else None
                )
                shown[n] = describe(sim) | {"gf_mem": gf_mem}
            del sim
    rows = []
    for n in sizes:
        (t, t_build), m = best[n], shown[n]["n"] * args.steps
        rows.append(
            shown[n]
            | {
                "steps": args.steps,
                "repeat": per_round[n] * rounds,
                "ps": m / t,
                "ns_per_ps": t / m * 1e9,
                "build_ns_per_ps": t_build / m * 1e9,
                "peers": peer_ps[n],
                "peer_rss": peer_rss[n],
            }
        )
    for r in rows:
        peer_ps, peer_rss, gf_mem = r["peers"], r["peer_rss"], r["gf_mem"]
        ratios = "  ".join(
            f"{k} {v:.3e} (grainflow/{k} {r['ps'] / v:.2f})" for k, v in peer_ps.items()
        )
        print(
            f"N={r['n']:>8d}  {r['steps']} steps best of {r['repeat']}  "
            f"{r['ps']:.3e} particle-steps/s  "
            f"{r['ns_per_ps']:.1f} ns (list builds {r['build_ns_per_ps']:.1f})  "
            f"{r['bytes_per_particle']:.0f} B/particle  C={r['contacts_per_particle']:.2f}  "
            f"H5MD frame {r['h5_frame_s']:.3f} s  {ratios}",
            flush=True,
        )
        if gf_mem or peer_rss:
            parts = []
            if gf_mem:
                parts.append(
                    f"grainflow {gf_mem['peak_rss_kb'] * 1024 / r['n']:.0f} "
                    f"({(gf_mem['peak_rss_kb'] - gf_mem['start_kb']) * 1024 / r['n']:.0f} above "
                    f"the {gf_mem['start_kb'] / 1024:.0f} MiB of the interpreter; "
                    f"{gf_mem['lazy_free_kb'] / 1024:.0f} MiB free to reclaim at the end)"
                )
            parts += [f"{k} {v / r['n']:.0f}" for k, v in peer_rss.items()]
            print("          peak resident memory, B/particle: " + ", ".join(parts), flush=True)
    # where the bytes of the largest bed go: per particle, and per listed pair for the
    # arrays that scale with the list
    big = rows[-1]
    per_pair = big["list_pairs_per_particle"]
    print(
        f"memory at N={big['n']}: {big['bytes_per_particle']:.0f} B/particle, "
        f"{per_pair:.2f} listed pairs and {big['contacts_per_particle']:.2f} contacts "
        "per particle:"
    )
    pair_arrays = {
        "nlist." + k
        for k in ("j", "pairs", "hist", "reduced", "shift", "rev_pos", "touched", "rev_pair")
    } | {"nlist.roll_hist", "nlist.couples", "nlist.frac_hist"}
    for name, b in sorted(big["memory"].items(), key=lambda kv: -kv[1]):
        if b:
            per_p = b / big["n"]
            note = f"  ({per_p / per_pair:.1f} B per listed pair)" if name in pair_arrays else ""
            print(f"  {name:<18s} {per_p:7.1f} B/particle{note}")
    costs = np.array([r["ns_per_ps"] for r in rows])
    print(f"cost spread (max/min - 1): {costs.max() / costs.min() - 1:.1%}")
    steps_only = np.array([r["ns_per_ps"] - r["build_ns_per_ps"] for r in rows])
    print(
        "cost spread without the list builds (max/min - 1): "
        f"{steps_only.max() / steps_only.min() - 1:.1%}"
    )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.semilogx(
        [r["n"] for r in rows],
        [r["ps"] for r in rows],
        "o-",
        label=f"grainflow, {args.threads} thread(s)"
        + {None: "", True: ", compact", False: ", full layout"}[args.compact],
    )
    for key in PEER_KEYS:
        pts = [(r["n"], r["peers"][key]) for r in rows if key in r["peers"]]
        if pts:
            ax.semilogx(
                [p[0] for p in pts],
                [p[1] for p in pts],
                "s--",
                label=f"{peers.PEERS[key].code} {peers.PEERS[key].style}, 1 rank",
            )
    ax.set_xlabel("particles")
    ax.set_ylabel("particle-steps per second")
    ax.set_ylim(bottom=0)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.png)
    print("wrote", args.png)


if __name__ == "__main__":
    main()
