"""Type stubs of ``grainflow._core``, the compiled PyO3 module (crates/grainflow-py).

The module only converts and delegates to the Rust engine (crates/grainflow-core).
Errors of the core become:

- ``ValueError("key = value: reason")`` for refused values; ``grainflow.Simulation``
  turns these into ``grainflow.ScenarioError``;
- ``FloatingPointError`` when the state becomes non-finite during a run;
- ``RuntimeError("checkpoint: ...")`` for unreadable checkpoints.

Array arguments must be numpy arrays of exactly the dtype given (no conversion is done;
a list or another dtype raises ``TypeError``). Arrays returned are new copies, ordered
by particle id.
"""

from typing import Any, Literal, TypedDict, final, overload

import numpy as np
from numpy.typing import NDArray

__all__ = ["Engine", "format_rows", "hertz_restitution", "__version__"]

__version__: str
"""Version of the grainflow-core crate the module was built from."""

class _Observables(TypedDict):
    """Return type of :meth:`Engine.observables` (a plain ``dict`` at run time)."""

    step: int
    time: float
    kinetic_energy: float
    rotational_energy: float
    elastic_energy: float
    energy_ratio: float
    contact_count: int
    wall_contact_count: int
    coordination_number: float
    stress: NDArray[np.float64]
    pressure: float
    wall_forces: NDArray[np.float64]

class _Contacts(TypedDict):
    """Return type of :meth:`Engine.contacts` (a plain ``dict`` at run time)."""

    i: NDArray[np.uint64]
    j: NDArray[np.int64]
    point: NDArray[np.float64]
    normal: NDArray[np.float64]
    overlap: NDArray[np.float64]
    force_normal: NDArray[np.float64]
    force_tangential: NDArray[np.float64]
    branch: NDArray[np.float64]

_Float3Name = Literal["position", "velocity", "angular_velocity", "force", "torque"]
_Float1Name = Literal["radius", "mass", "inertia"]

@final
class Engine:
    """The soft-sphere DEM engine (3D spheres or 2D discs).

    Built from the JSON of an engine configuration (see
    ``grainflow.Simulation.engine_config``), with no particles; add them with
    :meth:`add_particles`. The first :meth:`prepare` or :meth:`run_steps` chooses the
    time step, builds the neighbour list and computes the initial forces.
    """

    def __new__(cls, config_json: str) -> Engine:
        """Build an engine from a JSON configuration and check every value.

        Raises:
            ValueError: ``"engine configuration: ..."`` when the JSON does not match the
                configuration schema (unknown or missing keys, wrong types), or
                ``"key = value: reason"`` for a refused value.
        """

    @staticmethod
    def from_checkpoint(data: bytes, threads: int = 0) -> Engine:
        """Restore an engine from bytes written by :meth:`checkpoint`.

        The engine is already prepared and continues bit for bit. ``threads`` is the
        worker count (0 = all cores); results do not depend on it.

        Raises:
            RuntimeError: bad header (not ``GFCKPT07``; a checkpoint of another format
                version is named as such) or undecodable bytes.
        """

    def checkpoint(self) -> bytes:
        """The whole engine state as bytes: the magic ``GFCKPT07`` then bincode.

        This includes particles, neighbour list with contact history, walls, step,
        time, dt and the configuration (as JSON text).
        """

    def add_particles(
        self,
        radius: NDArray[np.float64],
        position: NDArray[np.float64],
        velocity: NDArray[np.float64],
        angular_velocity: NDArray[np.float64],
        material: NDArray[np.uint32],
        frozen: NDArray[np.bool_],
        ids: NDArray[np.uint64] | None = None,
    ) -> NDArray[np.uint64]:
        """Add N particles and return their ids, shape (N,).

        Args:
            radius: (N,) radii, m, > 0.
            position: (N, 3) centres, m; inside the box on non-periodic axes; z = 0 in 2D.
            velocity: (N, 3) velocities, m/s; vz = 0 in 2D.
            angular_velocity: (N, 3) angular velocities, rad/s; only the z component
                may be non-zero in 2D.
            material: (N,) material indices, in the order of the configuration.
            frozen: (N,) flags; frozen particles are never accelerated.
            ids: (N,) explicit ids, unique; default: consecutive from the next free id.

        After this call, the next run prepares again. That re-estimates the contact
        time and restarts the pair contact histories.

        Raises:
            ValueError: wrong shape (``"particles.position = array of shape ...:
                expected (N, 3)"``) or a refused value (``"particles.radius[i] = ...:
                must be positive"``, ``"particles.id = ...: duplicate particle id"``, ...).
            TypeError: an argument is not a numpy array of the given dtype.
        """

    def prepare(self) -> None:
        """Choose dt, build the neighbour list and compute the initial forces.

        Running does this by itself the first time. It does nothing when already
        prepared. The GIL is released.

        Raises:
            ValueError: ``dt`` above t_c/10, no particles with ``dt = "auto"``, a
                periodic length below twice the neighbour cutoff, or an initial overlap
                above ``max_initial_overlap``.
        """

    def run_steps(self, n: int) -> None:
        """Advance ``n`` time steps (velocity Verlet). Prepares first if needed.

        The GIL is released.

        Raises:
            FloatingPointError: ``"non-finite position or velocity of particle id I at
                step S"``; the state stays at that step.
            ValueError: as :meth:`prepare`.
            OverflowError: ``n`` negative.
        """

    def set_threads(self, n: int) -> None:
        """Use ``n`` worker threads (0 = all cores); results do not depend on it."""

    @property
    def threads(self) -> int:
        """Worker threads in use."""

    @property
    def lanes(self) -> bool:
        """Whether a lane pass (Hertz + Mindlin, linear + linear history; eight AVX-512
        lanes, or four AVX2 lanes on CPUs without AVX-512) may be used (default
        ``True``); switch it off to compare with the scalar pass: the results are the
        same bits."""
    @lanes.setter
    def lanes(self, on: bool) -> None: ...
    def lanes_apply(self) -> bool:
        """Whether the pair pass takes the lane pass: the law is Hertz (either damping
        term) + Mindlin, or linear + linear history; one material, no reach, no rolling
        or fractional state; and the CPU has either AVX-512 (F, VL, BW, DQ), where the
        bed's list window must also fit the cache or the list have the compact layout
        (on larger full-layout beds the scalar pass with its prefetch is faster), or
        AVX2 and FMA, whose four-lane pass prefetches for itself and takes every bed."""
    @property
    def wall_cull(self) -> bool:
        """Whether the gather skips, per chunk of 512 particles, the walls that none of
        its particles can reach in the step (default ``True``); switch it off to
        compare: the results are the same bits."""
    @wall_cull.setter
    def wall_cull(self, on: bool) -> None: ...
    @property
    def front_prefetch(self) -> bool:
        """Whether the four-lane (AVX2) pair pass prefetches, at each row, the position,
        radius and ``1/m`` of the particle that far ahead which the rows just ahead will
        first meet as a partner (the list's 99th percentile of the rows' reach ahead;
        default ``True``); switch it off to compare: the results are the same bits."""
    @front_prefetch.setter
    def front_prefetch(self, on: bool) -> None: ...
    @property
    def prune_lists(self) -> bool:
        """Whether each neighbour-list build keeps its candidate pairs (those within the
        skin) and the list the pair pass scans is pruned to the pairs within a tenth of
        the skin of each other, again whenever a particle has moved half that inner skin
        since the last prune (default ``True``; read at each build). Laws with state
        beyond contact (reach, rolling, twisting, fractional, slot 3) are not pruned.
        Switch it off to compare: the results are the same bits."""
    @prune_lists.setter
    def prune_lists(self, on: bool) -> None: ...
    @property
    def prunes(self) -> int:
        """Prunes of the neighbour list so far (see ``prune_lists``)."""
    @property
    def plain_gather(self) -> bool:
        """Whether the gather runs each chunk of 512 particles whose walls are all out
        of reach, and which has no rolling or twisting couples, in a loop without the
        wall and couple code (default ``True``); switch it off to compare: the results
        are the same bits."""
    @plain_gather.setter
    def plain_gather(self, on: bool) -> None: ...
    @property
    def stream_sums(self) -> bool | None:
        """Whether the lane pass of the compact pair layout writes each block's force and
        torque sums with streaming stores, which skip reading the old lines: ``None``
        (the default) lets the engine decide by the bed's size (beds well beyond the
        cache), ``True`` or ``False`` force it, to compare: the results are the same
        bits."""
    @stream_sums.setter
    def stream_sums(self, on: bool | None) -> None: ...
    def walls_skipped(self) -> int:
        """How many (chunk, wall) pairs the next evaluation skips as out of reach."""

    @property
    def step(self) -> int:
        """Steps done."""

    @property
    def time(self) -> float:
        """Simulated time, s (step × dt)."""

    @property
    def dt(self) -> float:
        """Time step, s; 0 before the first prepare."""

    @property
    def contact_time(self) -> float:
        """Shortest contact time estimate used for dt, s; 0 before the first prepare."""

    @property
    def n(self) -> int:
        """Number of particles."""

    def rebuild_now(self) -> None:
        """Rebuild the neighbour list now (spatial sort, candidate search, history
        carried over), as a step does once a particle has moved more than half the
        skin; the time goes to the ``rebuild`` timer. A diagnostic for timing the
        build: the pair forces are filled by the next step, so ``contacts()`` and the
        contact stress read before it show the pair contacts without force."""

    @property
    def builds(self) -> int:
        """Neighbour-list builds so far."""

    def timers(self) -> dict[str, float]:
        """Wall-clock seconds spent per phase of the step loop since the engine was
        built or restored (not saved in checkpoints).

        The keys are ``kick_drift``, ``rebuild_check``, ``rebuild``, ``pair_forces``,
        ``gather_walls`` and ``kick``. The closing half kick, the finiteness test and
        (on every step of a ``run_steps`` call but the last) the next step's opening
        kick and drift run inside ``gather_walls``, so ``kick_drift`` times only the
        opening of a call's first step, and ``kick`` (kept for its name) reads about
        zero.
        """

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the engine's arrays (particles, list, contact history, scratch)."""

    def memory_breakdown(self) -> dict[str, int]:
        """Bytes held by each engine array (by capacity), keyed by array name
        (``pos``, ``nlist.hist``, ``wall_contacts``, ...); the values sum to ``memory_bytes``."""

    @property
    def list_pairs(self) -> int:
        """Pairs in the Verlet list (touching or within the skin), each counted once."""

    @overload
    def array(self, name: _Float3Name) -> NDArray[np.float64]: ...
    @overload
    def array(self, name: _Float1Name) -> NDArray[np.float64]: ...
    @overload
    def array(self, name: Literal["id"]) -> NDArray[np.uint64]: ...
    @overload
    def array(self, name: Literal["material"]) -> NDArray[np.uint32]: ...
    @overload
    def array(self, name: Literal["frozen"]) -> NDArray[np.bool_]: ...
    @overload
    def array(self, name: Literal["image"]) -> NDArray[np.int32]: ...
    @overload
    def array(self, name: str) -> NDArray[Any]:
        """A particle array by name, ordered by id (a copy).

        The names are:

        - ``position`` (m; wrapped into the box on periodic axes), ``velocity`` (m/s),
          ``angular_velocity`` (rad/s), ``force`` (N), ``torque`` (N m): (N, 3) float64;
        - ``radius`` (m), ``mass`` (kg), ``inertia`` (kg m²): (N,) float64;
        - ``id``: (N,) uint64;
        - ``material``: (N,) uint32;
        - ``frozen``: (N,) bool;
        - ``image``: (N, 3) int32 periodic image counters (unwrapped = position +
          image × box length).

        Forces and torques are those of the last evaluation.

        Raises:
            ValueError: ``'array name = "...": unknown'``.
        """

    def observables(self) -> _Observables:
        """Global observables at the current state, as a dict (fixed summation order).

        The entries are:

        - ``step``, ``time`` (s);
        - ``kinetic_energy`` (Σ m v²/2, J), ``rotational_energy`` (Σ I ω²/2, J),
          ``elastic_energy`` (stored in contacts, walls included, J);
        - ``energy_ratio`` ((kinetic + rotational) / elastic, inf without contacts);
        - ``contact_count`` (particle pairs M), ``wall_contact_count``,
          ``coordination_number`` (2 M / N);
        - ``stress`` (3, 3) Pa: contact plus kinetic, positive in compression, over the
          box volume (area in 2D);
        - ``pressure`` (tr(stress) / dimension, Pa);
        - ``wall_forces`` (n_walls, 3) N: the force of the particles on each wall.

        The contact stress uses the pair forces of the last evaluation. In the compact
        pair layout (``[neighbor] compact``, by default from 200,000 particles) the pairs
        within a block of 2048 slots have none stored; theirs are evaluated again at the
        current state (stored history, no increment, velocities at the end of the step
        instead of at its half kick).
        """

    def contacts(self) -> _Contacts:
        """Every touching contact, particle pairs first, then walls (wall by wall).

        The entries are:

        - ``i`` (M,) uint64: id of particle i;
        - ``j`` (M,) int64: id of particle j, or ``-1-k`` for wall k;
        - ``point`` (M, 3) m: contact point (midway in the overlap; on the plane for walls);
        - ``normal`` (M, 3): unit normal from j to i;
        - ``overlap`` (M,) m;
        - ``force_normal``, ``force_tangential`` (M, 3) N: force on i, split along the
          normal;
        - ``branch`` (M, 3) m: x_i − x_j (minimum image), or centre minus contact point
          for walls.

        The forces are those of the last evaluation, but for the pairs without a stored
        force in the compact pair layout, which are evaluated again at the current state
        (see :meth:`observables`).
        """

def format_rows(columns: list[np.ndarray]) -> bytes:
    """Rows of text from 1-D columns (int64 or float64 arrays of one length).

    Values are separated by one space and each row ends in a newline; floats are written
    in the shortest form that reads back the same number (``nan``, ``inf``, ``-inf``
    when not finite). Used by the LAMMPS data and dump writers. Raises ValueError for a
    column of another dtype or shape, or columns of different lengths.
    """

def hertz_restitution(alpha: float) -> tuple[float, float]:
    """Restitution and dimensionless contact time of the damped Hertz law.

    Solves ``x'' = -x^{3/2} - alpha x^{1/4} x'`` with ``x(0) = 0``, ``x'(0) = 1`` and the
    force clamped at 0 (RK4, step 2e-4) until separation. It returns
    ``(e, tau_c)``: the rebound speed (= the restitution coefficient) and the contact
    time in units of ``T = (m*^2 / (K^2 v))^{1/5}``, ``K = k_h sqrt(R*)``. The law is
    scale free, so ``e(alpha)`` holds for every mass, radius, stiffness and speed.
    ``alpha = 0`` gives ``(1.0, 3.218...)``. If there is no separation before
    ``tau = 100``, it returns ``(0.0, tau)``. See docs/laws/hertz.md.
    """
