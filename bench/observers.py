"""What observing a run costs, against the step it observes.

Workload: the dense bed of ``bench/scaling.py`` (default 1e6 particles), after 20 steps.
Measured, each the best of ``--repeat`` (with one step run before each, so every frame
is a new step that the writers store):

- one step of the engine (``run_steps(10)`` / 10);
- the engine's observers: ``observables()`` (energies, stress, counts), ``contacts()``
  (the contact snapshot) and one particle array in id order (``array("position")``);
- one output frame of the scenario runner (``runner._Writers.write``, what a run writes
  at every ``[output] every``) for three output settings: H5MD particles only, the
  default (H5MD particles and contacts), and every writer (H5MD with contacts, VTK,
  LAMMPS dump).

Each cost is printed in seconds and in steps of the same bed, with the share of a run
that writes one frame every 1000 steps. The frames go to a temporary folder under
``--dir`` (default: the system's temporary folder). A frame with contacts writes about
0.4 GB at 1e6 particles, so on a disk the frame times include the disk's; a folder in
memory (``--dir /dev/shm`` on Linux) leaves the writers' own work.

    python bench/observers.py [--n 1000000] [--threads 1] [--repeat 3] [--dir PATH]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from grainflow.runner import _Writers
from grainflow.scenario import OutputSpec

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from scaling import bed  # noqa: E402  (bench/scaling.py, next to this file)

EVERY = 1000  # steps between frames for the share column


def best(f: Callable[[], object], before: Callable[[], object], repeat: int) -> float:
    """Best wall time of ``f`` over ``repeat`` calls, ``before`` run (untimed) first."""
    t = float("inf")
    for _ in range(repeat):
        before()
        t0 = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - t0)
    return t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--dir", default=None, help="where the frames are written (a temp folder in it)"
    )
    args = ap.parse_args()
    sim = bed(args.n, args.threads)
    sim.prepare()
    sim.run_steps(20)
    step = best(lambda: sim.run_steps(10), lambda: None, args.repeat) / 10
    one = lambda: sim.run_steps(1)  # noqa: E731
    rows: list[tuple[str, float]] = [
        ("observables()", best(sim.observables, one, args.repeat)),
        ("contacts()", best(sim.contacts, one, args.repeat)),
        ('array("position")', best(lambda: sim.array("position"), one, args.repeat)),
    ]
    settings = {
        "frame: H5MD particles": OutputSpec(every=1.0, contacts=False),
        "frame: H5MD particles + contacts (default)": OutputSpec(every=1.0),
        "frame: H5MD + contacts, VTK, LAMMPS dump": OutputSpec(
            every=1.0, vtk=True, lammps_dump=True
        ),
    }
    for name, spec in settings.items():
        with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
            w = _Writers(sim, Path(tmp), spec, append=False)
            w.write()  # creates the files and datasets
            rows.append((name, best(w.write, one, args.repeat)))
            w.close()
    print(
        f"N={sim.n}, {args.threads} thread(s): one step {step * 1e3:.1f} ms (best of {args.repeat})"
    )
    print(f"| observer | time (s) | in steps | share at one frame per {EVERY} steps |")
    print("| --- | --- | --- | --- |")
    for name, t in rows:
        print(f"| {name} | {t:.3f} | {t / step:.1f} | {t / (t + EVERY * step):.2%} |")


if __name__ == "__main__":
    main()
