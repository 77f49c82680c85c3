"""Cost per particle-step against particle count (1e3 to 1e6), engine memory per
particle, and the time to write one H5MD frame.

Workload: a dense bed (simple cubic stack at 0.99 d spacing, every neighbour touching)
on a floor, periodic in x and y, gravity, the contact law of bench/settled80k.toml
(LAMMPS gran/hertz/history numbers). Writes bench/scaling.png and prints a table.

    python bench/scaling.py [--sizes 1000,10000,100000,1000000] [--steps 100] [--threads 1]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from grainflow import Simulation
from grainflow.io import H5MDWriter

HERE = Path(__file__).resolve().parent


def bed(n: int, threads: int) -> Simulation:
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000,100000,1000000")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--png", default=str(HERE / "scaling.png"))
    args = ap.parse_args()
    rows = []
    for n in [int(s) for s in args.sizes.split(",")]:
        sim = bed(n, args.threads)
        sim.prepare()
        sim.run_steps(10)  # warm up
        t0 = time.perf_counter()
        sim.run_steps(args.steps)
        t = time.perf_counter() - t0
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
                k: sim.array(k)
                for k in ("position", "velocity", "angular_velocity", "radius", "id")
            }
            t1 = time.perf_counter()
            w.write_frame(sim.step, sim.time, arrays)
            t_h5 = time.perf_counter() - t1
            w.close()
        rows.append(
            {
                "n": sim.n,
                "ps": sim.n * args.steps / t,
                "ns_per_ps": t / (sim.n * args.steps) * 1e9,
                "bytes_per_particle": sim.engine.memory_bytes / sim.n,
                "contacts_per_particle": 2 * o["contact_count"] / sim.n,
                "h5_frame_s": t_h5,
            }
        )
        r = rows[-1]
        print(
            f"N={r['n']:>8d}  {r['ps']:.3e} particle-steps/s  {r['ns_per_ps']:.1f} ns  "
            f"{r['bytes_per_particle']:.0f} B/particle  C={r['contacts_per_particle']:.2f}  "
            f"H5MD frame {r['h5_frame_s']:.3f} s",
            flush=True,
        )
    costs = np.array([r["ns_per_ps"] for r in rows])
    print(f"cost spread (max/min - 1): {costs.max() / costs.min() - 1:.1%}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.semilogx(
        [r["n"] for r in rows],
        [r["ps"] for r in rows],
        "o-",
        label=f"grainflow, {args.threads} thread(s)",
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
