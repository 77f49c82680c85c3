"""Conservation laws, periodic images, thread independence and restart, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from grainflow import Simulation


def dense_periodic(
    n_side: int = 8,
    law: str = "linear",
    tangential: str = "none",
    friction: float = 0.0,
    threads: int = 1,
    seed: int = 3,
    dt: float | None = None,
    compact: bool | None = None,
) -> Simulation:
    """A compressed simple-cubic crystal (1% overlap) with random velocities in a fully
    periodic box: every particle is in contact most of the time."""
    r = 5e-4
    a = 2 * r * 0.99
    L = n_side * a
    sim = Simulation(
        3, (0, 0, 0), (L, L, L), (True, True, True), threads=threads, dt=dt, seed=seed,
        compact_pairs=compact,
    )  # fmt: skip
    sim.add_material("m", 2500.0, 1e8, 0.3)
    if law == "linear":
        sim.set_contact(
            "linear",
            stiffness=1e4,
            tangential=tangential,
            friction=friction,
            restitution=1.0 if tangential == "none" else 0.9,
        )
    else:
        sim.set_contact(
            "hertz",
            tangential=tangential,
            friction=friction,
            restitution=1.0 if tangential == "none" else 0.8,
        )
    rng = np.random.default_rng(seed)
    g = (np.indices((n_side,) * 3).reshape(3, -1).T + 0.5) * a
    g += rng.uniform(-0.002 * a, 0.002 * a, g.shape)
    radii = r * rng.uniform(0.995, 1.0, len(g))
    v = rng.normal(0, 0.01, g.shape)
    w = rng.normal(0, 10.0, g.shape) if tangential != "none" else None
    sim.add_particles(radii, g, v, w)
    return sim


def total_energy(sim: Simulation) -> float:
    o = sim.observables()
    return o["kinetic_energy"] + o["rotational_energy"] + o["elastic_energy"]


@pytest.mark.parametrize("law", ["linear", "hertz"])
def test_energy_drift_elastic_frictionless(law: str):
    """Velocity Verlet is symplectic: the energy fluctuates at O(dt^2) but does not drift.
    Drift = |slope of a straight-line fit of E(t)| * duration / <E> < 1e-5, at
    dt = t_c/200. (Measured drift over 1e4 steps: 1.4e-4 at the automatic dt = t_c/50,
    3e-5 at t_c/100, 7e-7 at t_c/200; the contact onset is not smooth, see
    docs/decisions/time-step.md.)"""
    probe = dense_periodic(law=law)
    sim = dense_periodic(law=law, dt=probe.contact_time / 200)
    sim.prepare()
    assert sim.observables()["contact_count"] > sim.n  # dense: many contacts
    energies = []
    for _ in range(1000):  # 1e4 steps
        sim.run_steps(10)
        energies.append(total_energy(sim))
    e = np.array(energies)
    slope = np.polyfit(np.arange(len(e)), e, 1)[0]
    assert abs(slope) * len(e) / e.mean() < 1e-5
    assert np.abs(e - e[0]).max() / e[0] < 1e-3


# the compact pair layout (pairs within a block of 2048 rows add their force to j in
# the pair pass) on 14^3 = 2744 particles, two blocks: Newton's third law holds pair by
# pair there too
@pytest.mark.parametrize("compact", [None, True])
def test_momentum_conserved_periodic_with_friction(compact: bool | None):
    n_side = 14 if compact else 8
    sim = dense_periodic(n_side, tangential="linear_history", friction=0.5, compact=compact)
    m = sim.array("mass")
    p0 = (m[:, None] * sim.velocities).sum(axis=0)
    scale = (m[:, None] * np.abs(sim.velocities)).sum()
    sim.run_steps(2000)
    p1 = (m[:, None] * sim.velocities).sum(axis=0)
    assert np.abs(p1 - p0).max() < 1e-12 * scale


def pair_sim(x: list[list[float]], periodic: bool) -> Simulation:
    sim = Simulation(3, (0, 0, 0), (1.0, 1.0, 1.0), (periodic,) * 3, dt=2.0**-20)
    sim.add_material("m", 1000.0, 1e6, 0.3)
    sim.set_contact(
        "hertz", tangential="mindlin", friction=0.5, restitution=0.8, tangential_damping=1.0
    )
    sim.add_particles(
        0.0625, x, [[0.25, 0.125, 0.0], [-0.25, 0.0, 0.125]], [[1.0, 2.0, 0.5], [0.0, -1.0, 4.0]]
    )
    sim.prepare()
    return sim


def test_contact_across_periodic_boundary_equals_interior_contact():
    """The same contact (dyadic coordinates: the minimum image is exact) gives identical
    forces and torques across the boundary and inside the box; after 50 steps the two
    runs agree to round-off (positions near 0 and near 0.5 round differently)."""
    a = pair_sim([[0.53125, 0.5, 0.5], [0.408203125, 0.5, 0.5]], False)
    b = pair_sim([[0.03125, 0.5, 0.5], [0.908203125, 0.5, 0.5]], True)
    assert np.abs(a.array("force")).max() > 0
    assert np.abs(a.array("torque")).max() > 0
    for k in ("force", "torque"):
        np.testing.assert_array_equal(a.array(k), b.array(k), err_msg=k)
    a.run_steps(50)
    b.run_steps(50)
    for k in ("force", "torque", "velocity", "angular_velocity"):
        np.testing.assert_allclose(a.array(k), b.array(k), rtol=1e-10, atol=0, err_msg=k)
    assert b.array("image")[1, 0] == 0 and b.positions[1, 0] > 0.9


def settling_bed(threads: int) -> Simulation:
    sim = Simulation(
        3,
        (0, 0, 0),
        (0.02, 0.02, 0.03),
        (True, True, False),
        gravity=(0, 0, -9.81),
        threads=threads,
        seed=7,
    )
    sim.add_material("glass", 2500.0, 1e7, 0.3)
    sim.set_contact("hertz", tangential="mindlin", friction=0.5, restitution=0.7)
    sim.add_wall([0, 0, 0], [0, 0, 1], "glass")
    rng = np.random.default_rng(11)
    a = 1.3e-3
    g = (np.indices((14, 14, 10)).reshape(3, -1).T + 0.5) * a  # 1960 spheres, 4 chunks
    sim.add_particles(rng.uniform(0.45e-3, 0.55e-3, len(g)), g, rng.normal(0, 0.3, g.shape))
    return sim


def snapshot(sim: Simulation) -> dict[str, np.ndarray]:
    return {
        k: sim.array(k)
        for k in ("position", "velocity", "angular_velocity", "force", "torque", "image")
    }


def test_results_identical_for_1_and_2_threads():
    out = []
    for threads in (1, 2):
        sim = settling_bed(threads)
        sim.run_steps(1500)
        assert sim.engine.threads == threads
        out.append((snapshot(sim), sim.engine.builds, sim.observables()["elastic_energy"]))
    assert out[0][1] > 1  # the list was rebuilt (and re-sorted) on the way
    for k in out[0][0]:
        np.testing.assert_array_equal(out[0][0][k], out[1][0][k], err_msg=k)
    assert out[0][2] == out[1][2]


_FORKED: Simulation | None = None


def _continue_in_child(tmp: str) -> tuple[dict[str, np.ndarray], float]:
    """In a forked worker: 200 more steps of the parent's simulation, and a LAMMPS data
    file (written by the core's row formatter on its own thread pool)."""
    sim = _FORKED
    assert sim is not None
    sim.run_steps(200)
    sim.write_lammps_data(f"{tmp}/child.data")
    return snapshot(sim), sim.observables()["elastic_energy"]


@pytest.mark.skipif(
    "fork" not in __import__("multiprocessing").get_all_start_methods(), reason="no fork"
)
def test_a_run_continues_in_forked_workers_with_the_same_bits(tmp_path):
    """A simulation that has run (thread pools started) and written a file is handed
    to ``multiprocessing`` workers by fork, as a parameter sweep on Linux does. The
    workers used to wait forever for the parent's worker threads, which a fork does
    not copy; now each builds its own, and continues with the bits the parent gets."""
    import multiprocessing as mp

    global _FORKED
    sim = settling_bed(2)
    sim.run_steps(300)
    sim.write_lammps_data(tmp_path / "parent.data")
    _FORKED = sim
    try:
        with mp.get_context("fork").Pool(2) as workers:
            got = workers.map_async(_continue_in_child, [str(tmp_path)] * 2).get(timeout=120)
    finally:
        _FORKED = None
    sim.run_steps(200)
    want = snapshot(sim)
    for snap, elastic in got:
        for k in want:
            np.testing.assert_array_equal(snap[k], want[k], err_msg=k)
        assert elastic == sim.observables()["elastic_energy"]
    assert (tmp_path / "child.data").read_bytes().count(b"\n") > sim.n


def test_observers_identical_for_1_and_2_threads_and_match_the_arrays():
    """``observables()`` and ``contacts()`` run per block of 4096 particles in parallel
    and join the blocks in order: on a bed of three blocks they give the same bits on 1
    and 2 threads, and they agree with sums over the particle arrays and the snapshot
    (kinetic energies, contact counts, the virial of the contact forces)."""
    out = []
    for threads in (1, 2):
        sim = Simulation(
            3, (0, 0, 0), (0.03, 0.03, 0.03), (True, True, False), gravity=(0, 0, -9.81),
            threads=threads, seed=3,
        )  # fmt: skip
        sim.add_material("glass", 2500.0, 1e7, 0.3)
        sim.set_contact("hertz", tangential="mindlin", friction=0.5, restitution=0.7)
        sim.add_wall([0, 0, 0], [0, 0, 1], "glass")
        rng = np.random.default_rng(5)
        a = 0.99e-3
        g = (np.indices((30, 30, 14)).reshape(3, -1).T + 0.5) * a  # 12,600 spheres
        sim.add_particles(0.5e-3, g, rng.normal(0, 0.05, g.shape))
        sim.run_steps(60)
        assert sim.n > 2 * 4096
        out.append((sim.observables(), sim.contacts(), sim))
    (o1, c1, sim), (o2, c2, _) = out
    for k in o1:
        np.testing.assert_array_equal(o1[k], o2[k], err_msg=k)
    for k in c1:
        np.testing.assert_array_equal(c1[k], c2[k], err_msg=k)
    m = sim.array("mass")
    v = sim.array("velocity")
    assert o1["kinetic_energy"] == pytest.approx(0.5 * np.sum(m * np.sum(v * v, axis=1)), rel=1e-12)
    pairs = c1["j"] >= 0
    assert o1["contact_count"] == int(pairs.sum()) > 10_000
    assert o1["wall_contact_count"] == int((~pairs).sum()) > 0
    # the contact part of the stress: branch (x) force over the snapshot's pairs (no
    # bridges here, so every stored force is a contact's), and for the floor contacts
    # the branch R n from the centre to the wall; the kinetic part is the rest
    f = c1["force_normal"] + c1["force_tangential"]
    branch = c1["branch"].copy()
    radius = sim.array("radius")[c1["i"][~pairs] - 1]  # ids 1..N in array order
    branch[~pairs] = c1["normal"][~pairs] * radius[:, None]
    virial = np.einsum("ka,kb->ab", branch, f)
    vol = 0.03**3
    vm = np.sum(m[:, None] * v, axis=0) / m.sum()
    dv = v - vm
    kinetic = np.einsum("k,ka,kb->ab", m, dv, dv)
    np.testing.assert_allclose(np.array(o1["stress"]) * vol, virial + kinetic, rtol=1e-9)


def test_arrays_in_id_order_survive_list_builds_and_additions():
    """The arrays come in id order through a slot order kept between calls: a list
    build permutes the slots (the same values must come back, in the same order), and
    an added particle appears at its id."""
    sim = settling_bed(1)
    sim.run_steps(200)
    names = ("id", "position", "velocity", "radius", "image")
    before = {k: sim.array(k) for k in names}
    sim.array("position")  # a second read, through the kept order
    sim.engine.rebuild_now()
    after = {k: sim.array(k) for k in names}
    for k in names:
        np.testing.assert_array_equal(after[k], before[k], err_msg=k)
    assert np.all(np.diff(after["id"]) > 0)
    sim.add_particles(0.5e-3, [[0.01, 0.01, 0.025]], ids=[5000])
    x = sim.array("position")
    got = sim.array("id")
    assert got[-1] == 5000 and len(got) == len(before["id"]) + 1
    np.testing.assert_array_equal(x[-1], [0.01, 0.01, 0.025])
    np.testing.assert_array_equal(x[:-1], before["position"])


def test_a_progress_bar_cuts_the_run_into_pieces_without_changing_it():
    """With ``progress`` the run goes to the engine in pieces of at most 1 %, so the bar
    moves between callbacks; the callbacks come at the same steps and the bed ends with
    the same bits."""

    class Counting:
        def __init__(self, engine: object) -> None:
            self.engine = engine
            self.calls: list[int] = []

        def run_steps(self, n: int) -> None:
            self.calls.append(n)
            self.engine.run_steps(n)  # type: ignore[attr-defined]

        def __getattr__(self, name: str) -> object:
            return getattr(self.engine, name)

    out = []
    for progress in (False, True):
        sim = settling_bed(1)
        sim.prepare()
        counting = Counting(sim._engine)
        sim._engine = counting
        seen: list[int] = []

        def record(s: Simulation, seen: list[int] = seen) -> None:
            seen.append(s.step)

        sim.run(450 * sim.dt, every=200 * sim.dt, callback=record, progress=progress)
        out.append((seen, counting.calls, snapshot(sim)))
    (seen0, calls0, snap0), (seen1, calls1, snap1) = out
    assert seen0 == seen1 == [200, 450]
    assert calls0 == [200, 250]
    assert len(calls1) >= 100 and max(calls1) <= 4 and sum(calls1) == 450
    for k in snap0:
        np.testing.assert_array_equal(snap0[k], snap1[k], err_msg=k)


def test_a_forced_list_build_carries_the_contacts_over():
    """``rebuild_now`` (a list build at an arbitrary step, a diagnostic for timing the
    build) re-sorts the particles and carries every contact's history over: the
    settling bed 100 steps later is the bed without the extra build, up to the rounding
    of sums taken in another order (positions to 1e-12 m, elastic energy to 1e-9)."""
    out = []
    for extra in (False, True):
        sim = settling_bed(1)
        sim.run_steps(150)
        b0 = sim.engine.builds
        t0 = sim.engine.timers()["rebuild"]
        if extra:
            sim.engine.rebuild_now()
            assert sim.engine.builds == b0 + 1
            assert sim.engine.timers()["rebuild"] > t0
            # the pair forces come with the next evaluation (a diagnostic: documented)
            c = sim.engine.contacts()
            pair = c["j"] >= 0
            assert pair.any() and not c["force_normal"][pair].any()
        sim.run_steps(100)
        out.append((snapshot(sim), sim.observables()["elastic_energy"]))
    (a, ea), (b, eb) = out
    assert ea > 0
    np.testing.assert_allclose(a["position"], b["position"], rtol=0, atol=1e-12)
    assert abs(ea - eb) <= 1e-9 * ea


def test_lane_pass_gives_the_scalar_bits():
    """The AVX-512 lane pass (Hertz + Mindlin with the restitution's relative damping,
    here) and the scalar pass give the same bits through a settling run with rebuilds;
    where the CPU lacks AVX-512 both runs take the scalar pass."""
    out = []
    for lanes in (True, False):
        sim = settling_bed(1)
        sim.engine.lanes = lanes
        sim.run_steps(1500)
        assert sim.engine.lanes is lanes
        assert not (sim.engine.lanes_apply() and not lanes)
        out.append((snapshot(sim), sim.engine.builds))
    assert out[0][1] > 1
    for k in out[0][0]:
        np.testing.assert_array_equal(out[0][0][k], out[1][0][k], err_msg=k)


def test_wall_skip_gives_the_same_bits():
    """The gather's skip of walls out of reach (per chunk of 512 particles) changes no
    bit: the settling bed (4 chunks over a floor, rebuilds, particles leaving and
    touching the floor) with the skip on and off; the skip does take place."""
    out = []
    for cull in (True, False):
        sim = settling_bed(2)
        sim.engine.wall_cull = cull
        sim.run_steps(300)
        skipped = sim.engine.walls_skipped()
        sim.run_steps(900)
        assert (skipped > 0) is cull
        out.append((snapshot(sim), sim.observables(), sim.engine.builds))
    assert out[0][2] > 1
    for k in out[0][0]:
        np.testing.assert_array_equal(out[0][0][k], out[1][0][k], err_msg=k)
    for k in out[0][1]:
        np.testing.assert_array_equal(out[0][1][k], out[1][1][k], err_msg=k)


def test_restart_continues_bit_for_bit(tmp_path):
    ref = settling_bed(2)
    ref.run_steps(1200)
    sim = settling_bed(2)
    sim.run_steps(600)
    sim.save_checkpoint(tmp_path / "c.h5")
    back, _ = Simulation.load_checkpoint(tmp_path / "c.h5", threads=1)
    back.run_steps(600)
    a, b = snapshot(ref), snapshot(back)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    oa, ob = ref.observables(), back.observables()
    for k in oa:
        np.testing.assert_array_equal(oa[k], ob[k], err_msg=k)


def test_restart_continues_the_random_placement(tmp_path):
    """Particles placed at random after a restart continue the generator's sequence
    (its state is in the checkpoint), as if the run had not stopped."""

    def bed() -> Simulation:
        sim = Simulation(3, (0, 0, 0), (0.01, 0.01, 0.01), (True, True, True), seed=7)
        sim.add_material("m", 2500.0, 1e7, 0.3)
        sim.set_contact("hertz", restitution=0.5)
        sim.add_random(20, (2e-4, 3e-4))
        return sim

    ref = bed()
    ref.run_steps(5)
    ref.save_checkpoint(tmp_path / "c.h5")
    ref.add_random(20, (2e-4, 3e-4))
    back, _ = Simulation.load_checkpoint(tmp_path / "c.h5")
    back.add_random(20, (2e-4, 3e-4))
    np.testing.assert_array_equal(ref.positions, back.positions)
    np.testing.assert_array_equal(ref.array("radius"), back.array("radius"))


@pytest.mark.parametrize(("angle", "mu"), [(20.0, 0.5), (35.0, 0.5), (35.0, 0.1)])
def test_sphere_on_incline_rolls_or_slides(angle: float, mu: float):
    """A sphere on an incline rolls without slip at a = (5/7) g sin(theta) when
    mu >= (2/7) tan(theta) (the tangential spring with history holds the contact point),
    else slides at a = g (sin(theta) - mu cos(theta)) (Coulomb limit)."""
    th = np.radians(angle)
    g = 9.81 * np.array([np.sin(th), 0.0, -np.cos(th)])
    sim = Simulation(3, (0, 0, 0), (0.1, 0.1, 0.1), (True, True, False), gravity=g)
    sim.add_material("m", 2500.0, 1e7, 0.3)
    sim.set_contact("hertz", tangential="mindlin", friction=mu, restitution=0.5)
    sim.add_wall([0, 0, 0], [0, 0, 1], "m")
    sim.add_particles(1e-3, [[0.05, 0.05, 1e-3 - 2e-7]])
    sim.run(0.01)  # settle the normal contact
    v0, t0 = sim.velocities[0, 0], sim.time
    sim.run(0.05)
    acc = (sim.velocities[0, 0] - v0) / (sim.time - t0)
    if mu >= 2 / 7 * np.tan(th):
        expected = 5 / 7 * 9.81 * np.sin(th)
    else:
        expected = 9.81 * (np.sin(th) - mu * np.cos(th))
    assert acc == pytest.approx(expected, rel=0.01)


def test_memory_breakdown_adds_up_to_the_reported_total():
    """The per-array breakdown sums to ``memory_bytes``; the list arrays hold their
    element size per listed pair (by capacity, so at least that), the particle arrays
    per particle, and a run without walls, couples or a scalar history slot holds none
    of that memory."""
    sim = dense_periodic(6, "hertz", "mindlin", friction=0.5)
    sim.run_steps(20)
    e = sim.engine
    b = e.memory_breakdown()
    assert sum(b.values()) == e.memory_bytes
    n, pairs = sim.n, e.list_pairs
    assert pairs > 2 * n  # a dense crystal: about 3 listed pairs per particle
    for name, size in [("nlist.j", 4), ("nlist.pairs", 48), ("nlist.hist", 24)]:
        assert size * pairs <= b[name] <= 2 * size * pairs, name
    for name, size in [("pos", 24), ("vel", 24), ("radius", 8), ("id", 8)]:
        assert size * n <= b[name] <= 2 * size * n, name
    # Hertz + Mindlin has no scalar history (slot 3), no couples, no memory
    for name in ("nlist.hist_s", "nlist.roll_hist", "nlist.couples", "nlist.frac_hist"):
        assert b[name] == 0, name
    # no walls: the sparse wall store holds only its (empty) per-chunk buffers
    assert b["wall_contacts"] < 2 * n
    # [R*, m*] is computed per contact from the particles, not stored per pair
    assert not any("reduced" in name for name in b)


def test_wall_contacts_are_stored_for_touching_particles_only():
    """The sparse wall store grows with the particles on the floor, not with N: after
    the bed has settled, its bytes are those of the floor contacts' records (120 B
    each, twice for the second buffer, with growth slack), far below the 57 B per
    particle and wall of dense storage."""
    sim = settling_bed(1)
    sim.run_steps(16000)
    c = sim.contacts()
    on_floor = int(np.sum(c["j"] == -1))
    assert on_floor > 20  # part of the bottom layer (196 sites) has come down
    b = sim.engine.memory_breakdown()
    assert b["wall_contacts"] <= 4 * 120 * on_floor + 64 * sim.n / 512 + 4096
    assert b["wall_contacts"] < 0.5 * 57 * sim.n


def test_scalar_history_slot_is_kept_where_the_law_uses_it():
    """The hysteretic law keeps delta_max in the history's slot 3 (``nlist.hist_s``, 8 B
    per listed pair), carried over at rebuilds: a compressed crystal with random
    velocities, through several rebuilds, gives the same bits with 1 and 2 threads."""
    out = []
    for threads in (1, 2):
        sim = Simulation(3, (0, 0, 0), (0.01, 0.01, 0.01), (True,) * 3, threads=threads, seed=5)
        sim.add_material("m", 2500.0, 1e8, 0.3)
        sim.set_contact("hysteretic", stiffness=100.0, unloading_stiffness=300.0)
        rng = np.random.default_rng(2)
        a = 2 * 5e-4 * 0.99
        g = (np.indices((8, 8, 8)).reshape(3, -1).T + 0.5) * a
        sim.add_particles(np.full(len(g), 5e-4), g, rng.normal(0, 0.02, g.shape))
        sim.run_steps(3000)
        b = sim.engine.memory_breakdown()
        assert b["nlist.hist_s"] >= 8 * sim.engine.list_pairs > 0
        assert sim.engine.builds > 1
        out.append(snapshot(sim))
    for k in out[0]:
        np.testing.assert_array_equal(out[0][k], out[1][k], err_msg=k)
