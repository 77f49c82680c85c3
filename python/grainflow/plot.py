"""Plots of run results (matplotlib, Agg backend; files, not windows)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_energy(h5_path: str | Path, png_path: str | Path, title: str | None = None) -> Path:
    """Kinetic (translational + rotational) and elastic energy against time, log scale,
    from the ``/observables`` of an H5MD run file. Returns the PNG path."""
    import h5py
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with h5py.File(h5_path, "r") as f:
        obs = f["observables"]
        t = obs["kinetic_energy/time"][()]
        ek = obs["kinetic_energy/value"][()] + obs["rotational_energy/value"][()]
        ee = obs["elastic_energy/value"][()]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    # zero energies (no contacts yet, a bed at rest) have no place on a log axis
    ax.semilogy(t, np.where(ek > 0, ek, np.nan), label="kinetic (translational + rotational)")
    ax.semilogy(t, np.where(ee > 0, ee, np.nan), label="elastic (contacts)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("energy (J)")
    ax.set_title(title or Path(h5_path).parent.name)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    png_path = Path(png_path)
    fig.savefig(png_path)
    plt.close(fig)
    return png_path
