"""Running a scenario to files: H5MD trajectory, VTK series, checkpoints, plots, summary.

Used by the ``grainflow run`` and ``grainflow resume`` commands; usable from Python.
A run that fails keeps what it wrote readable and leaves a checkpoint of the last good
state (``checkpoint.h5``) plus the failed state (``failed_checkpoint.h5``).
"""

from __future__ import annotations

import time as _time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from grainflow.io import H5MDWriter, VTKSeriesWriter, write_dump
from grainflow.plot import plot_energy
from grainflow.scenario import OutputSpec, Scenario, StopSpec
from grainflow.simulation import Simulation


@dataclass
class RunSummary:
    """What a finished run reports."""

    particles: int
    steps: int
    simulated_time: float
    contacts: int
    coordination_number: float
    floor_pressure: float | None
    wall_clock_s: float
    particle_steps_per_s: float
    stopped_early: bool
    out: str

    def text(self) -> str:
        """A human-readable summary."""
        fp = "n/a" if self.floor_pressure is None else f"{self.floor_pressure:.6g} Pa"
        return "\n".join(
            [
                f"particles            {self.particles}",
                f"steps                {self.steps}  (simulated {self.simulated_time:.6g} s"
                + (", stopped at rest)" if self.stopped_early else ")"),
                f"contacts             {self.contacts}",
                f"coordination number  {self.coordination_number:.4f}",
                f"floor pressure       {fp}",
                f"wall-clock time      {self.wall_clock_s:.2f} s",
                f"particle-steps/s     {self.particle_steps_per_s:.4g}",
                f"output               {self.out}",
            ]
        )


def floor_pressure(sim: Simulation, obs: dict[str, Any]) -> float | None:
    """Normal force on the floor divided by its area; the floor is the wall whose normal
    points against gravity (None without one)."""
    g = np.asarray(sim._gravity)
    if not np.any(g) or not sim.walls:
        return None
    lo, hi, _ = sim.box
    L = (hi - lo)[: sim.dimension]
    for k, w in enumerate(sim.walls):
        n = np.asarray(w["normal"], dtype=float)
        n /= np.linalg.norm(n)
        if np.dot(n, g) < -0.99 * np.linalg.norm(g):
            axis = int(np.argmax(np.abs(n)))
            area = float(np.prod(np.delete(L, axis)))
            return float(-np.dot(obs["wall_forces"][k], n)) / area
    return None


class _Writers:
    def __init__(self, sim: Simulation, out: Path, output: OutputSpec, append: bool) -> None:
        self.sim = sim
        self.out = out
        self.output = output
        lo, hi, per = sim.box
        self.h5 = (
            H5MDWriter(
                out / "run.h5",
                dimension=sim.dimension,
                box_lo=lo[: sim.dimension],
                box_hi=hi[: sim.dimension],
                periodic=per[: sim.dimension],
                scenario_text=sim.scenario_text,
                mode="a" if append else "w",
                compression=output.compression,
            )
            if output.h5
            else None
        )
        self.vtk = VTKSeriesWriter(out / "vtk", append=append) if output.vtk else None
        self.dump = out / "particles.dump" if output.lammps_dump else None
        if self.dump is not None and not append and self.dump.exists():
            self.dump.unlink()
        self.frames = 0

    def write(self) -> dict[str, Any]:
        sim = self.sim
        step, t = sim.step, sim.time
        obs = sim.observables()
        # each particle array is read from the engine once per frame and shared by the
        # writers (each read orders the engine's slots by id)
        cache: dict[str, np.ndarray] = {}

        def arr(name: str) -> np.ndarray:
            if name not in cache:
                cache[name] = sim.array(name)
            return cache[name]

        frame = ("position", "velocity", "angular_velocity", "radius", "id")
        if self.h5 is not None:
            self.h5.write_frame(step, t, {k: arr(k) for k in frame})
            o = {k: v for k, v in obs.items() if k not in ("step", "wall_forces")}
            for k, f in enumerate(obs["wall_forces"]):
                o[f"wall_force_{k}"] = f
            self.h5.write_observables(step, t, o)
            if self.output.contacts:
                self.h5.write_contacts(step, t, sim.contacts())
        if self.dump is not None:
            lo, hi, per = sim.box
            write_dump(
                self.dump,
                step,
                arr("id"),
                arr("material") + 1,
                arr("position"),
                arr("velocity"),
                arr("radius"),
                lo,
                hi,
                append=True,
                periodic=per,
            )
        if self.vtk is not None:
            self.vtk.write(step, t, {k: arr(k) for k in frame})
        self.frames += 1
        return obs

    def close(self) -> None:
        if self.h5 is not None:
            self.h5.close()


def _at_rest(stop: StopSpec, obs: dict[str, Any], t: float) -> bool:
    if t < stop.min_time:
        return False
    if stop.energy_ratio_below is not None and obs["energy_ratio"] < stop.energy_ratio_below:
        return True
    ek = obs["kinetic_energy"] + obs["rotational_energy"]
    return stop.kinetic_energy_below is not None and ek < stop.kinetic_energy_below


def execute(
    sim: Simulation,
    *,
    duration: float,
    output: OutputSpec,
    stop: StopSpec,
    out: Path,
    progress: bool = True,
    append: bool = False,
) -> RunSummary:
    """Run ``sim`` until ``duration`` (absolute simulated time) writing into ``out``."""
    sim.prepare()  # bad input fails here, before any file is written
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    writers = _Writers(sim, out, output, append)
    extra = {"out": str(out), "duration": duration, "output": asdict(output), "stop": asdict(stop)}
    start_step = sim.step
    t0 = _time.perf_counter()
    state: dict[str, Any] = {"stopped": False, "obs": None}
    try:
        if not append:
            state["obs"] = writers.write()

        def on_frame(s: Simulation) -> bool:
            obs = writers.write()
            state["obs"] = obs
            if writers.frames % output.checkpoint_every == 0:
                s.save_checkpoint(out / "checkpoint.h5", extra)
            if _at_rest(stop, obs, s.time):
                state["stopped"] = True
                return True
            return False

        remaining = duration - sim.time
        if remaining > 0.5 * sim.dt:
            sim.run(remaining, every=output.every, callback=on_frame, progress=progress)
    except Exception:
        writers.close()
        try:
            sim.save_checkpoint(out / "failed_checkpoint.h5", extra)
        except Exception:  # noqa: BLE001 - the original error matters more
            pass
        raise
    wall = _time.perf_counter() - t0
    sim.save_checkpoint(out / "checkpoint.h5", extra)
    writers.close()
    if output.h5:
        plot_energy(out / "run.h5", out / "energy.png")
    obs = state["obs"] or sim.observables()
    steps = sim.step - start_step
    return RunSummary(
        particles=sim.n,
        steps=steps,
        simulated_time=sim.time,
        contacts=int(obs["contact_count"]),
        coordination_number=float(obs["coordination_number"]),
        floor_pressure=floor_pressure(sim, obs),
        wall_clock_s=wall,
        particle_steps_per_s=sim.n * steps / wall if wall > 0 else 0.0,
        stopped_early=bool(state["stopped"]),
        out=str(out),
    )


def run_scenario(
    sc: Scenario, out: str | Path, *, threads: int | None = None, progress: bool = True
) -> RunSummary:
    """Run a validated scenario into the folder ``out``."""
    if threads is not None:
        sc.sim.set_threads(threads)
    return execute(
        sc.sim,
        duration=sc.duration,
        output=sc.output,
        stop=sc.stop,
        out=Path(out),
        progress=progress,
    )


def resume(
    checkpoint: str | Path, *, threads: int | None = None, progress: bool = True
) -> RunSummary:
    """Continue a run from its checkpoint, appending to its output folder."""
    sim, extra = Simulation.load_checkpoint(checkpoint, threads=threads)
    return execute(
        sim,
        duration=float(extra["duration"]),
        output=OutputSpec(**extra["output"]),
        stop=StopSpec(**extra["stop"]),
        out=Path(extra["out"]),
        progress=progress,
        append=True,
    )
