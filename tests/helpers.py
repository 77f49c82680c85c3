"""Shared helpers of the physics tests: two-body collisions measured step by step."""

from __future__ import annotations

import numpy as np

from grainflow import Simulation


def measure_collision(sim: Simulation, wall: bool = False, max_steps: int = 200000) -> dict:
    """Step a two-body (or body-wall) collision until separation.

    Returns contact time (overlap crossings interpolated linearly), the largest overlap,
    the largest normal force, and the normal velocities before and after (particle 0
    relative to particle 1, or to the wall along z)."""
    r = sim.radii

    def overlap() -> float:
        x = sim.positions
        if wall:
            return r[0] - x[0, 2]
        return r[0] + r[1] - float(np.linalg.norm(x[0] - x[1]))

    def vrel() -> np.ndarray:
        v = sim.velocities
        return v[0] if wall else v[0] - v[1]

    sim.prepare()
    x = sim.positions
    n = np.array([0.0, 0.0, 1.0]) if wall else (x[0] - x[1]) / np.linalg.norm(x[0] - x[1])
    v_before = float(vrel() @ n)
    d_prev, t_prev = overlap(), sim.time
    t_start = t_end = None
    dmax = fmax = 0.0
    for _ in range(max_steps):
        sim.run_steps(1)
        d, t = overlap(), sim.time
        if t_start is None and d > 0 >= d_prev:
            t_start = t_prev + (t - t_prev) * (-d_prev) / (d - d_prev)
        if t_start is not None:
            dmax = max(dmax, d)
            f = sim.array("force")[0]
            fmax = max(fmax, abs(float(f @ n)))
            if d <= 0 < d_prev:
                t_end = t_prev + (t - t_prev) * d_prev / (d_prev - d)
                break
        d_prev, t_prev = d, t
    assert t_end is not None, "no separation"
    # a few more steps of free flight so that the velocity is the rebound velocity
    sim.run_steps(2)
    return {
        "contact_time": t_end - t_start,
        "max_overlap": dmax,
        "max_force": fmax,
        "v_before": v_before,
        "v_after": float(vrel() @ n),
    }
