//! Engine-level tests of the core, without Python.
use grainflow_core::config::*;
use grainflow_core::contact;
use grainflow_core::sim::NewParticles;
use grainflow_core::{Engine, Error};

fn config(normal: NormalKind, periodic: [bool; 3], hi: [f64; 3]) -> EngineConfig {
    EngineConfig {
        dimension: 3,
        domain: DomainConfig {
            lo: [0.0; 3],
            hi,
            periodic,
        },
        gravity: [0.0; 3],
        background_damping: 0.0,
        materials: vec![MaterialConfig {
            name: "m".into(),
            density: 2500.0,
            youngs_modulus: 1e7,
            poisson_ratio: 0.3,
        }],
        contact: ContactConfig {
            normal,
            stiffness: if normal == NormalKind::Linear {
                Some(1e3)
            } else {
                None
            },
            damping: None,
            restitution: Some(0.9),
            tangential: TangentialKind::LinearHistory,
            tangential_stiffness: Some(300.0),
            tangential_damping: None,
            friction: 0.5,
            ..Default::default()
        },
        walls: vec![],
        dt: None,
        skin: None,
        compact_pairs: None,
        prune_lists: None,
        max_initial_overlap: 0.05,
        threads: 1,
    }
}

/// A fixed floor at z = 0 of material "m".
fn floor() -> WallConfig {
    WallConfig {
        point: [0.0; 3],
        normal: [0.0, 0.0, 1.0],
        material: "m".into(),
        motion: MotionConfig::Fixed,
    }
}

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

/// Random non-overlapping polydisperse spheres, radii in [r, 3r] (size ratio 3).
fn random_particles(n: usize, l: f64, r: f64, seed: u64) -> NewParticles {
    let mut s = seed;
    let mut np = NewParticles::default();
    while np.radius.len() < n {
        let rad = r * (1.0 + 2.0 * lcg(&mut s));
        let x = [lcg(&mut s) * l, lcg(&mut s) * l, lcg(&mut s) * l];
        let ok = np.position.iter().zip(&np.radius).all(|(y, ry)| {
            let mut d2 = 0.0;
            for a in 0..3 {
                let mut d = x[a] - y[a];
                d -= l * (d / l).round();
                d2 += d * d;
            }
            d2 > (rad + ry) * (rad + ry)
        });
        if ok {
            np.radius.push(rad);
            np.position.push(x);
            np.velocity
                .push([lcg(&mut s) - 0.5, lcg(&mut s) - 0.5, lcg(&mut s) - 0.5]);
            np.angular_velocity.push([0.0; 3]);
            np.material.push(0);
            np.frozen.push(false);
        }
    }
    np
}

/// A simple cubic stack of `m` x `m` x `layers` spheres at spacing `a`, lowest centres at
/// `a / 2 + z0`; `each` gives the radius, velocity and frozen flag of the sphere at
/// lattice index `[x, y, z]` (drawing from the generator in `seed`).
fn lattice(
    (m, layers, a, z0): (usize, usize, f64, f64),
    seed: u64,
    mut each: impl FnMut(&mut u64, [usize; 3]) -> (f64, [f64; 3], bool),
) -> NewParticles {
    let mut s = seed;
    let mut np = NewParticles::default();
    for k in 0..m * m * layers {
        let c = [k % m, (k / m) % m, k / (m * m)];
        np.position.push([
            (c[0] as f64 + 0.5) * a,
            (c[1] as f64 + 0.5) * a,
            (c[2] as f64 + 0.5) * a + z0,
        ]);
        let (r, v, frozen) = each(&mut s, c);
        np.radius.push(r);
        np.velocity.push(v);
        np.angular_velocity.push([0.0; 3]);
        np.material.push(0);
        np.frozen.push(frozen);
    }
    np
}

/// An `m` x `m` x `m` simple cubic stack at spacing `a`, just above a floor at z = 0,
/// shaken: radii 0.4996 to 0.5002 of the spacing (neighbours overlap by up to 0.04 % of
/// `a` or are up to 0.08 % of `a` apart), random horizontal velocities and a fall at
/// 0.1 m/s, the bottom layer frozen (frozen pairs that touch take the lane pass's scalar
/// branch: their m* has the other formula).
fn shaken_stack(m: usize, a: f64) -> NewParticles {
    lattice((m, m, a, 1e-5), 5, |s, [_, _, z]| {
        let r = a * (0.5002 - 0.0006 * lcg(s));
        let v = [0.2 * (lcg(s) - 0.5), 0.2 * (lcg(s) - 0.5), -0.1];
        (r, v, z == 0)
    })
}

/// issue 2: the Verlet list holds every touching pair, for size ratios of 3, across
/// periodic boundaries, after many rebuilds (brute force comparison).
#[test]
fn neighbour_list_finds_every_contact_size_ratio_3() {
    let l = 0.02;
    let mut e = Engine::new(config(NormalKind::Hertz, [true, true, true], [l; 3])).unwrap();
    e.add_particles(random_particles(600, l, 4e-4, 5)).unwrap();
    e.prepare().unwrap();
    for _ in 0..20 {
        e.run_steps(200).unwrap();
        let p = &e.particles;
        let mut brute = 0;
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let d = e.domain.delta(p.pos[i], p.pos[j]);
                let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if r < p.radius[i] + p.radius[j] {
                    brute += 1;
                }
            }
        }
        assert_eq!(e.observables().contact_count, brute);
    }
    assert!(e.nlist.builds > 3, "rebuilt {} times", e.nlist.builds);
}

#[test]
fn linear_damping_maps_restitution_exactly() {
    for &e in &[0.1, 0.5, 0.9, 1.0] {
        let r2 = contact::linear_damping_ratio(e); // c / sqrt(k m*)
        let eta = r2 / 2.0; // eta / w0
        let w = (1.0f64 - eta * eta).sqrt();
        let got = (-eta * std::f64::consts::PI / w).exp();
        assert!((got - e).abs() < 1e-12, "{got} vs {e}");
    }
}

/// Undamped Hertz in scaled units: contact time 2.9432 delta_max / v with
/// delta_max = (5/4)^{2/5} for unit mass, stiffness and speed.
#[test]
fn hertz_scaled_contact_time_and_elastic_rebound() {
    let (e, t) = contact::hertz_restitution(0.0);
    assert!((e - 1.0).abs() < 1e-6);
    let dmax = 1.25f64.powf(0.4);
    assert!((t - 2.9432 * dmax).abs() / t < 1e-3, "t = {t}");
    let a = contact::hertz_alpha_for_restitution(0.7);
    assert!((contact::hertz_restitution(a).0 - 0.7).abs() < 1e-9);
}

#[test]
fn bad_values_name_key_value_and_reason() {
    let mut c = config(NormalKind::Hertz, [false; 3], [0.01; 3]);
    c.materials[0].density = 0.0;
    match Engine::new(c) {
        Err(Error::Invalid { key, value, reason }) => {
            assert_eq!(key, "materials[0].density");
            assert_eq!(value, "0");
            assert!(reason.contains("positive"));
        }
        _ => panic!("zero density accepted"),
    }
    let mut e = Engine::new(config(NormalKind::Hertz, [false; 3], [0.01; 3])).unwrap();
    let mut np = random_particles(1, 0.005, 1e-4, 1);
    np.radius[0] = -1e-4;
    let err = e.add_particles(np).unwrap_err().to_string();
    assert!(err.starts_with("particles.radius[0] = -0.0001"), "{err}");
    let mut np = random_particles(1, 0.005, 1e-4, 1);
    np.position[0][2] = 0.02;
    let err = e.add_particles(np).unwrap_err().to_string();
    assert!(err.contains("outside the non-periodic box"), "{err}");
    // a bad value among good ones is found and named (the keys are only formatted for
    // the particle that fails)
    for (what, key) in [
        (0, "particles.velocity[3][1]"),
        (1, "particles.angular_velocity[3][2]"),
        (2, "particles.position[3][0]"),
        (3, "particles.radius[3]"),
    ] {
        let mut np = random_particles(5, 0.005, 1e-4, 2);
        match what {
            0 => np.velocity[3][1] = f64::NAN,
            1 => np.angular_velocity[3][2] = f64::INFINITY,
            2 => np.position[3][0] = f64::NEG_INFINITY,
            _ => np.radius[3] = f64::NAN,
        }
        let err = e.add_particles(np).unwrap_err().to_string();
        assert!(err.starts_with(key), "{err}");
        assert!(err.contains("finite"), "{err}");
    }
}

#[test]
fn dt_above_safe_fraction_is_refused_with_numbers() {
    let mut c = config(NormalKind::Linear, [true; 3], [0.02; 3]);
    c.dt = Some(1e-3);
    let mut e = Engine::new(c).unwrap();
    e.add_particles(random_particles(10, 0.02, 4e-4, 3))
        .unwrap();
    let err = e.prepare().unwrap_err().to_string();
    assert!(err.starts_with("dt = 0.001: too large"), "{err}");
    assert!(err.contains("contact time"), "{err}");
}

#[test]
fn checkpoint_restart_is_bit_for_bit() {
    let mk = || {
        let mut e = Engine::new(config(NormalKind::Hertz, [true; 3], [0.02; 3])).unwrap();
        e.add_particles(random_particles(300, 0.02, 4e-4, 9))
            .unwrap();
        e
    };
    let mut a = mk();
    a.run_steps(1000).unwrap();
    let mut b = mk();
    b.run_steps(400).unwrap();
    let bytes = b.to_checkpoint().unwrap();
    let mut c = Engine::from_checkpoint(&bytes, 2).unwrap();
    c.run_steps(600).unwrap();
    assert_eq!(a.particles.pos, c.particles.pos);
    assert_eq!(a.particles.vel, c.particles.vel);
    assert_eq!(a.particles.omega, c.particles.omega);
    assert_eq!(a.observables(), c.observables());
    assert!(Engine::from_checkpoint(b"garbage!", 1).is_err());
    // a checkpoint of another format version says which one it is and which one is read
    let mut old = bytes.clone();
    old[6..8].copy_from_slice(b"06");
    let msg = match Engine::from_checkpoint(&old, 1) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a checkpoint of format 06 was read"),
    };
    assert!(
        msg.contains("format 06") && msg.contains("format 07"),
        "{msg}"
    );
}

/// issue 4 regression: a contact whose history was carried over a neighbour-list rebuild
/// and that then separates must drop its tangential history (else a later contact of
/// the same pair starts from a stale spring).
#[test]
fn issue_4_history_carried_over_a_rebuild_is_cleared_on_separation() {
    let mut c = config(NormalKind::Hertz, [false; 3], [0.02; 3]);
    c.skin = Some(5e-5);
    c.contact.restitution = None; // no damping: the separating pair keeps a normal force
    let mut e = Engine::new(c).unwrap();
    let r = 1e-3;
    e.add_particles(NewParticles {
        radius: vec![r, r],
        position: vec![[0.01, 0.01, 0.01], [0.01 + 2.0 * r - 1e-6, 0.01, 0.01]],
        // sliding against each other (y) and slowly separating (x)
        velocity: vec![[-0.002, 0.05, 0.0], [0.002, -0.05, 0.0]],
        angular_velocity: vec![[0.0; 3]; 2],
        material: vec![0, 0],
        frozen: vec![true, true],
        id: None,
    })
    .unwrap();
    e.prepare().unwrap();
    e.run_steps(20).unwrap();
    let h = e.nlist.hist[0];
    assert!(h[1].abs() > 0.0, "no tangential history built: {h:?}");
    // run until apart, through at least one rebuild (frozen spheres keep their speed)
    let builds = e.nlist.builds;
    e.run_steps(20_000).unwrap();
    assert!(e.nlist.builds > builds);
    assert_eq!(e.observables().contact_count, 0);
    for h in &e.nlist.hist {
        assert_eq!(*h, [0.0; 3]);
    }
}

/// The automatic dt resolves the tangential spring too: with a stiff linear-history
/// spring, 20 steps per half period pi sqrt(m_t / k_t) (1/m_t = 3.5/m* for spheres,
/// the rotation of both included) is finer than 50 steps per normal contact and sets
/// dt, and a given dt above a quarter of the half period is refused; with a soft spring
/// the normal contact time sets dt. The reported contact time stays the normal one.
#[test]
fn auto_dt_resolves_a_stiff_tangential_spring() {
    let np = random_particles(10, 0.02, 4e-4, 3);
    let rmin = np.radius.iter().cloned().fold(f64::INFINITY, f64::min);
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * rmin.powi(3);
    let m_t = 0.5 * m / 3.5;
    let mut dts = Vec::new();
    for kt in [100.0, 3000.0] {
        let mut c = config(NormalKind::Linear, [true; 3], [0.02; 3]);
        c.contact.tangential_stiffness = Some(kt);
        let mut e = Engine::new(c).unwrap();
        e.add_particles(np.clone()).unwrap();
        e.prepare().unwrap();
        let ts = std::f64::consts::PI * (m_t / kt).sqrt();
        use grainflow_core::sim::{DT_AUTO_FRACTION, DT_SPRING_AUTO_FRACTION};
        if kt > 1000.0 {
            let want = DT_SPRING_AUTO_FRACTION * ts;
            assert!(want < DT_AUTO_FRACTION * e.contact_time);
            assert!((e.dt - want).abs() < 1e-12 * e.dt, "{} vs {want}", e.dt);
            // a dt that resolves the collision but not the spring is refused
            let mut c = config(NormalKind::Linear, [true; 3], [0.02; 3]);
            c.contact.tangential_stiffness = Some(kt);
            c.dt = Some(0.3 * ts);
            let mut e2 = Engine::new(c).unwrap();
            e2.add_particles(np.clone()).unwrap();
            assert!(0.3 * ts < 0.1 * e.contact_time);
            let err = e2.prepare().unwrap_err().to_string();
            assert!(err.contains("spring half period"), "{err}");
        } else {
            assert!(DT_SPRING_AUTO_FRACTION * ts > DT_AUTO_FRACTION * e.contact_time);
            assert!((e.dt - DT_AUTO_FRACTION * e.contact_time).abs() < 1e-12 * e.dt);
        }
        dts.push((e.dt, e.contact_time));
    }
    // same normal law: same contact time either way
    assert_eq!(dts[0].1, dts[1].1);
}

/// The AVX-512 variants of the pair and gather passes (`pair_chunk_wide`,
/// `gather_chunk_wide`), the AVX-512 lane pass (`pair_lanes`), the four-lane AVX2 pass
/// (`pair_lanes4`, forced with `lanes4_only` on a CPU with AVX-512), and the passes with their
/// prefetches forced on, give the same bits as the baseline passes: a dense polydisperse
/// lattice on a floor under gravity, periodic in x and y (Hertz and Mindlin, with the
/// LAMMPS gran/hertz/history damping and again with relative damping from a
/// restitution; the linear spring-dashpot with the linear history spring), stirred by random velocities, with many sticking and sliding contacts
/// that form and end. On a CPU without AVX-512 every run takes the baseline passes (and
/// the test says so).
#[test]
fn wide_passes_match_the_baseline_bit_for_bit() {
    let (m, a) = (8usize, 1.0e-3);
    // 0: Hertz + Mindlin with the LAMMPS damping; 1: the same with relative damping (a
    // restitution maps onto it); 2: linear spring-dashpot + linear history spring
    // lanes: 0 off, 1 the CPU's lane pass, 2 the four-lane pass (even with AVX-512)
    let run = |baseline: bool, prefetch: bool, lanes: u8, law: u8| {
        let l = m as f64 * a;
        let normal = if law == 2 {
            NormalKind::Linear
        } else {
            NormalKind::Hertz
        };
        let mut c = config(normal, [true, true, false], [l, l, 2.0 * l]);
        c.gravity = [0.0, 0.0, -9.81];
        c.contact.stiffness = Some(if law == 2 { 2.0e3 } else { 7.3e7 });
        if law == 0 {
            c.contact.restitution = None;
            c.contact.damping = Some(2.0e5);
        } else {
            c.contact.restitution = Some(0.6);
            c.contact.damping = None;
        }
        if law == 2 {
            c.contact.tangential = TangentialKind::LinearHistory;
            c.contact.tangential_stiffness = Some(1.0e3);
        } else {
            c.contact.tangential = TangentialKind::Mindlin;
            c.contact.tangential_stiffness = Some(2.1e7);
            c.contact.tangential_damping = Some(1.0e5);
        }
        c.walls = vec![floor()];
        let mut e = Engine::new(c).unwrap();
        e.add_particles(shaken_stack(m, a)).unwrap();
        e.baseline_only = baseline;
        e.prefetch = Some(prefetch);
        e.lanes = lanes > 0;
        e.lanes4_only = lanes == 2;
        // a lane pass takes this law wherever the CPU has AVX-512 (F, VL, BW, DQ) or
        // AVX2 and FMA, and the pass is not made to prefetch
        assert_eq!(
            e.lanes_apply(),
            lanes > 0
                && !baseline
                && !prefetch
                && (grainflow_core::sim::lanes_isa() || grainflow_core::sim::lanes4_isa())
        );
        // the most contacts seen at once, and the steps with a contact sliding somewhere
        let mut most = 0;
        for _ in 0..8 {
            e.run_steps(500).unwrap();
            most = most.max(e.observables().contact_count);
        }
        (e, most)
    };
    for law in [0, 1, 2] {
        let (a, most) = run(true, false, 0, law);
        assert!(most > 500, "too few contacts: {most}");
        // left to itself, a bed this small (512 particles) prefetches in neither pass,
        // and the L2 size read from the system is plausible
        let l2 = grainflow_core::neighbor::l2_bytes();
        assert!(
            (64.0 * 1024.0..=1024.0 * 1024.0 * 1024.0).contains(&l2),
            "L2 {l2} B"
        );
        assert!(!a.nlist.prefetch_pays() && !a.nlist.stream_prefetch_pays());
        assert!(a.nlist.mean_reach_ahead > 0.0);
        // the wide scalar pass (with and without prefetch), the lane pass, the
        // four-lane pass, and the baseline with prefetch
        let others = [
            run(false, false, 0, law),
            run(false, true, 0, law),
            run(false, false, 1, law),
            run(false, false, 2, law),
            run(true, true, 1, law),
        ];
        for (b, _) in others {
            assert_eq!(a.particles.pos, b.particles.pos);
            assert_eq!(a.particles.vel, b.particles.vel);
            assert_eq!(a.particles.omega, b.particles.omega);
            assert_eq!(a.nlist.hist, b.nlist.hist);
            assert_eq!(a.observables(), b.observables());
        }
    }
    if !grainflow_core::sim::wide_isa() {
        eprintln!("no AVX-512 on this CPU: all runs used the baseline passes");
    }
}

/// Wall contacts are sparse records (`wall_contacts.rs`). Spheres dropped on a frictional
/// floor bounce, roll and leave it again, through list rebuilds (which move the records
/// to the new slots): at every check, a particle apart from the floor has no record (so
/// zero wall history and wall force), and the floor's total is minus the sum of the
/// stored forces.
#[test]
fn wall_slots_of_particles_apart_from_a_wall_are_zero() {
    let mut c = config(NormalKind::Hertz, [true, true, false], [0.01, 0.01, 0.05]);
    c.gravity = [0.0, 0.0, -9.81];
    c.skin = Some(1e-3);
    // tangential damping: a contact that ends sliding leaves a spring -c_t v_t / k_t
    c.contact.tangential_damping = Some(0.05);
    c.walls = vec![floor()];
    let mut e = Engine::new(c).unwrap();
    let mut np = random_particles(60, 0.01, 4e-4, 3);
    for (x, v) in np.position.iter_mut().zip(np.velocity.iter_mut()) {
        x[2] += 1e-3;
        v[2] = -0.5 - 2.0 * v[2].abs(); // onto the floor, at different speeds
    }
    e.add_particles(np).unwrap();
    let (mut touched, mut left) = (0, 0);
    let mut was = [false; 60];
    let builds = e.nlist.builds;
    for _ in 0..1500 {
        e.run_steps(20).unwrap();
        let mut sum = [0.0; 3];
        let order = e.order_by_id();
        for (q, &i) in order.iter().enumerate() {
            let (x, r) = (e.particles.pos[i], e.particles.radius[i]);
            let on = x[2] < r;
            if on {
                // (a separating contact may have a clipped normal force, and then none)
                if e.wall_contacts.force(i, 0) != [0.0; 3] {
                    touched += 1;
                }
            } else {
                // apart, and no bridge: no record at all
                assert!(
                    e.wall_contacts.get(i, 0).is_none(),
                    "particle {i} apart: record"
                );
                assert_eq!(
                    e.wall_contacts.hist(i, 0),
                    [0.0; 4],
                    "particle {i} apart: history"
                );
                assert_eq!(
                    e.wall_contacts.force(i, 0),
                    [0.0; 3],
                    "particle {i} apart: force"
                );
                if was[q] {
                    left += 1;
                }
            }
            was[q] = on;
            for (s, f) in sum.iter_mut().zip(e.wall_contacts.force(i, 0)) {
                *s += f;
            }
        }
        for a in 0..3 {
            let tot = e.walls[0].force[a];
            assert!(
                (tot + sum[a]).abs() <= 1e-12 * (1.0 + sum[a].abs()),
                "{tot} vs {sum:?}"
            );
        }
    }
    assert!(touched > 20 && left > 5, "touched {touched}, left {left}");
    assert!(e.nlist.builds > builds + 1);
}

/// The gather skips, per chunk, the walls that none of its particles can reach
/// (`Engine::wall_cull`): a column of several chunks in a box with a floor, two side
/// walls (one moving in), an oscillating lid and capillary bridges (a reach beyond
/// contact) gives the same bits with the skip on and off, through list rebuilds, and
/// the skip does take place.
#[test]
fn walls_out_of_reach_are_skipped_bit_for_bit() {
    let (m, layers, a) = (12usize, 20usize, 1.0e-3);
    let l = m as f64 * a;
    let run = |cull: bool| {
        let mut c = config(NormalKind::Hertz, [false, true, false], [l, l, 0.04]);
        c.gravity = [0.0, 0.0, -9.81];
        c.contact.tangential = TangentialKind::Mindlin;
        c.contact.surface_tension = Some(0.07);
        c.contact.contact_angle = Some(20.0);
        c.contact.bridge_volume = Some(1e-13);
        let wall = |point: [f64; 3], normal: [f64; 3], motion| WallConfig {
            point,
            normal,
            material: "m".into(),
            motion,
        };
        c.walls = vec![
            floor(),
            wall([0.0; 3], [1.0, 0.0, 0.0], MotionConfig::Fixed),
            wall(
                [l, 0.0, 0.0],
                [-1.0, 0.0, 0.0],
                MotionConfig::Velocity {
                    velocity: [-0.05, 0.0, 0.0],
                },
            ),
            wall(
                [0.0, 0.0, layers as f64 * a + 2e-4],
                [0.0, 0.0, -1.0],
                MotionConfig::Oscillation {
                    amplitude: [0.0, 0.0, 3e-4],
                    frequency: 200.0,
                },
            ),
        ];
        let mut e = Engine::new(c).unwrap();
        e.wall_cull = cull;
        let np = lattice((m, layers, a, 0.0), 9, |s, _| {
            let r = a * (0.49 - 0.02 * lcg(s));
            (
                r,
                [0.1 * (lcg(s) - 0.5), 0.1 * (lcg(s) - 0.5), -0.05],
                false,
            )
        });
        e.add_particles(np).unwrap();
        e.run_steps(1).unwrap();
        let skipped_first = e.walls_skipped();
        e.run_steps(3000).unwrap();
        (e, skipped_first)
    };
    let ((mut on, skipped), (mut off, none)) = (run(true), run(false));
    // several chunks, most of them far from the floor, the lid or a side wall
    assert!(on.particles.len() > 4 * 512);
    assert!(skipped >= 4, "skipped {skipped}");
    assert!(on.walls_skipped() > 0 && none == 0 && off.walls_skipped() == 0);
    assert!(on.nlist.builds > 2, "builds {}", on.nlist.builds);
    assert!(on.nlist.reach > 0.0);
    assert_eq!(on.particles.pos, off.particles.pos);
    assert_eq!(on.particles.vel, off.particles.vel);
    assert_eq!(on.particles.omega, off.particles.omega);
    assert_eq!(on.particles.force, off.particles.force);
    assert_eq!(on.observables(), off.observables());
    for w in 0..4 {
        for i in 0..on.particles.len() {
            assert_eq!(on.wall_contacts.hist(i, w), off.wall_contacts.hist(i, w));
            assert_eq!(on.wall_contacts.force(i, w), off.wall_contacts.force(i, w));
        }
    }
    let touching = (0..on.particles.len())
        .filter(|&i| (0..4).any(|w| on.wall_contacts.force(i, w) != [0.0; 3]))
        .count();
    assert!(touching > 100, "wall contacts {touching}");
}

/// The gather in lanes (`gather_lanes`, for blocks with every wall out of reach and no
/// couples) gives the scalar gather's bits: a settling column of 1815 spheres (three
/// full blocks of 512 and one of 279, whose last seven particles take the scalar code)
/// between a floor and a lid that oscillates far above, under gravity and background
/// damping, with Hertz + Mindlin; with the lanes on and off, through list rebuilds.
/// Non-finite state is caught at the same particle both ways. On a CPU without AVX-512
/// both runs take the scalar passes (and the test says so). The same for the plain loop
/// (`Engine::plain_gather`, the same blocks on any CPU): on and off, with the lanes off.
#[test]
fn gather_lanes_match_the_scalar_gather_bit_for_bit() {
    let (m, layers, a) = (11usize, 15usize, 1.0e-3);
    let l = m as f64 * a;
    let build = |lanes: bool, plain: bool| {
        let mut c = config(NormalKind::Hertz, [true, true, false], [l, l, 0.05]);
        c.gravity = [0.0, 0.0, -9.81];
        c.background_damping = 3.0;
        c.contact.tangential = TangentialKind::Mindlin;
        c.walls = vec![
            floor(),
            WallConfig {
                point: [0.0, 0.0, 0.04],
                normal: [0.0, 0.0, -1.0],
                material: "m".into(),
                motion: MotionConfig::Oscillation {
                    amplitude: [0.0, 0.0, 1e-3],
                    frequency: 50.0,
                },
            },
        ];
        let mut e = Engine::new(c).unwrap();
        e.lanes = lanes;
        e.plain_gather = plain;
        let np = lattice((m, layers, a, 2e-4), 21, |s, _| {
            let r = a * (0.49 - 0.03 * lcg(s));
            let v = [
                0.2 * (lcg(s) - 0.5),
                0.2 * (lcg(s) - 0.5),
                0.2 * (lcg(s) - 0.5),
            ];
            (r, v, false)
        });
        e.add_particles(np).unwrap();
        e
    };
    let run = |lanes: bool, plain: bool| {
        let mut e = build(lanes, plain);
        e.run_steps(1).unwrap();
        let blocks = (e.gather_lane_blocks(), e.gather_plain_blocks());
        e.run_steps(2000).unwrap();
        (e, blocks)
    };
    let ((on, (blocks, _)), (off, (none, no_plain))) = (run(true, false), run(false, false));
    let (plain, (_, plains)) = run(false, true);
    assert_eq!(on.particles.len(), 1815);
    assert_eq!((none, no_plain), (0, 0));
    if grainflow_core::sim::lanes_isa() {
        // the blocks above the floor's reach and below the lid's
        assert!(blocks >= 2, "lane blocks {blocks}");
    } else {
        eprintln!("no AVX-512 on this CPU: the lane runs used the scalar gather");
    }
    // the same blocks, on any CPU
    assert!(plains >= 2, "plain blocks {plains}");
    assert!(on.nlist.builds > 1, "builds {}", on.nlist.builds);
    for other in [&on, &plain] {
        assert_eq!(other.particles.pos, off.particles.pos);
        assert_eq!(other.particles.vel, off.particles.vel);
        assert_eq!(other.particles.omega, off.particles.omega);
        assert_eq!(other.particles.force, off.particles.force);
        assert_eq!(other.particles.torque, off.particles.torque);
        assert_eq!(other.nlist.hist, off.nlist.hist);
        assert_eq!(other.observables(), off.observables());
    }
    // a NaN spin in the middle of a lane (or plain) block: the same error every way
    let fail = |lanes: bool, plain: bool| {
        let mut e = build(lanes, plain);
        e.run_steps(10).unwrap();
        e.particles.omega[700] = [f64::NAN, 0.0, 0.0];
        e.run_steps(5).unwrap_err().to_string()
    };
    let (a, b, c) = (fail(true, false), fail(false, false), fail(false, true));
    assert!(a.contains("non-finite"), "{a}");
    assert_eq!(a, b);
    assert_eq!(c, b);
}

/// The lane pass scans the list eight entries at a time across rows, each lane's row
/// from its step's first row and a per-entry delta (`NeighborList::step_row`,
/// `row_delta`); where a step spans 255 rows or more (many particles without partners
/// in between) the rows come from a search. Two stirred clusters with 300 isolated
/// spheres between them, with the lanes on and off: the same bits, and the step across
/// the gap takes the search.
#[test]
fn lane_scan_across_empty_rows_matches_the_scalar_pass() {
    let run = |lanes: bool| {
        let mut c = config(NormalKind::Linear, [false; 3], [0.04, 0.04, 0.04]);
        c.skin = Some(2e-4);
        let mut e = Engine::new(c).unwrap();
        e.lanes = lanes;
        let a = 1.0e-3;
        let cluster = |z0: f64, seed: u64| {
            lattice((6, 2, a, z0), seed, |s, _| {
                let r = a * (0.5005 - 0.001 * lcg(s));
                (
                    r,
                    [
                        0.05 * (lcg(s) - 0.5),
                        0.05 * (lcg(s) - 0.5),
                        0.05 * (lcg(s) - 0.5),
                    ],
                    false,
                )
            })
        };
        e.add_particles(cluster(0.0, 3)).unwrap();
        let mut iso = NewParticles::default();
        for k in 0..300 {
            let (x, y, z) = (k % 10, (k / 10) % 10, k / 100);
            iso.position.push([
                2e-3 + 3e-3 * x as f64,
                2e-3 + 3e-3 * y as f64,
                6e-3 + 3e-3 * z as f64,
            ]);
            iso.radius.push(3e-4);
            iso.velocity.push([0.0; 3]);
            iso.angular_velocity.push([0.0; 3]);
            iso.material.push(0);
            iso.frozen.push(false);
        }
        e.add_particles(iso).unwrap();
        e.add_particles(cluster(0.03, 4)).unwrap();
        e.prepare().unwrap();
        let searched = e.nlist.row_delta.contains(&255);
        let mut most = 0;
        for _ in 0..8 {
            e.run_steps(50).unwrap();
            most = most.max(e.observables().contact_count);
        }
        (e, searched, most)
    };
    let ((on, searched, contacts), (off, _, _)) = (run(true), run(false));
    assert!(searched, "no step spans 255 rows");
    if grainflow_core::sim::lanes_isa() || grainflow_core::sim::lanes4_isa() {
        assert!(on.lanes_apply());
    }
    assert!(contacts > 100, "contacts {contacts}");
    assert_eq!(on.particles.pos, off.particles.pos);
    assert_eq!(on.particles.vel, off.particles.vel);
    assert_eq!(on.particles.omega, off.particles.omega);
    assert_eq!(on.nlist.hist, off.nlist.hist);
}

/// issue 4: the compact pair layout (`compact_pairs`, `NeighborList::local_adds`): the
/// pair pass adds a pair within one block of rows to j's sums itself and stores no slot
/// for it. On a bed of 4096 (two blocks of 2048 rows), for three laws (Hertz +
/// Mindlin, the same with a rolling spring, which has per-pair couples, and Hertz with
/// a capillary bridge, which pulls pairs apart): the same bits on 1, 2 and 3 threads and
/// across a restart; the same motion as with every slot, up to the order of the force
/// sums; fewer slots; and the observers' forces of the pairs without a slot (evaluated
/// again at the current state) close to the forces the step used.
#[test]
fn local_adds_keep_the_forces_and_the_bits_for_any_thread_count() {
    let (m, a) = (16usize, 1.0e-3);
    let make = |law: u8, local: bool, threads: usize| {
        let l = m as f64 * a;
        let mut c = config(NormalKind::Hertz, [true, true, false], [l, l, 2.0 * l]);
        c.gravity = [0.0, 0.0, -9.81];
        hertz_mindlin(&mut c);
        if law == 1 {
            c.contact.rolling = RollingKind::Spring;
            c.contact.rolling_friction = 0.1;
            c.contact.rolling_stiffness = Some(1e-5);
        }
        if law == 2 {
            c.contact.surface_tension = Some(0.072);
            c.contact.contact_angle = Some(0.0);
            c.contact.bridge_volume = Some(1e-12);
        }
        c.walls = vec![floor()];
        c.threads = threads;
        c.compact_pairs = Some(local);
        let mut e = Engine::new(c).unwrap();
        e.add_particles(shaken_stack(m, a)).unwrap();
        e
    };
    // left to itself, a bed takes the layout from 200,000 particles
    use grainflow_core::neighbor::{compact_by_default, PAIR_BLOCK};
    assert!(!compact_by_default(199_999) && compact_by_default(200_000));
    for law in [0u8, 1, 2] {
        let mut full = make(law, false, 1);
        let mut loc = make(law, true, 1);
        full.run_steps(1).unwrap();
        loc.run_steps(1).unwrap();
        assert!(loc.nlist.local_adds && !full.nlist.local_adds);
        assert_eq!(full.nlist.couples.is_empty(), law != 1);
        assert_eq!(full.nlist.reach > 0.0, law == 2);
        // the slots left: the pairs between blocks only (here about half of them)
        let cross = (0..loc.particles.len())
            .flat_map(|i| {
                let nl = &loc.nlist;
                (nl.row_start[i]..nl.row_start[i + 1]).map(move |k| (i, nl.j[k as usize]))
            })
            .filter(|&(i, j)| i / PAIR_BLOCK != j as usize / PAIR_BLOCK)
            .count();
        assert_eq!(loc.nlist.pairs.len(), cross);
        assert_eq!(full.nlist.pairs.len(), full.nlist.j.len());
        eprintln!(
            "law {law}: {cross} of {} pairs between blocks",
            full.nlist.j.len()
        );
        assert!(cross > 0 && 4 * cross < 3 * full.nlist.j.len());
        assert!(loc.memory_bytes() < full.memory_bytes());
        // one evaluation: the same forces up to the order of the sums
        let fmax = full
            .particles
            .force
            .iter()
            .map(|f| f[2].abs())
            .fold(0.0, f64::max);
        for (x, y) in full.particles.force.iter().zip(&loc.particles.force) {
            for c in 0..3 {
                assert!((x[c] - y[c]).abs() <= 1e-12 * fmax, "{x:?} {y:?}");
            }
        }
        // the observers: the step's forces (slots) against those evaluated again at the
        // current state, which differ by the damping of the half kick's velocity change
        let (o1, o2) = (full.observables(), loc.observables());
        assert_eq!(o1.contact_count, o2.contact_count);
        assert!(o1.contact_count > 2000, "{}", o1.contact_count);
        let dp = (o1.pressure - o2.pressure).abs() / o1.pressure.abs();
        eprintln!(
            "law {law}: pressure {:.6e} Pa, evaluated again {dp:.1e} apart",
            o1.pressure
        );
        assert!(o1.pressure != 0.0 && dp < 1e-5);
        let (c1, c2) = (full.contacts(), loc.contacts());
        assert_eq!(c1.i, c2.i);
        let fn_max = c1.force_normal.iter().map(|f| norm(*f)).fold(0.0, f64::max);
        for (x, y) in c1.force_normal.iter().zip(&c2.force_normal) {
            assert!(norm(sub(*x, *y)) < 1e-3 * fn_max);
        }
        // a while on: the same motion up to rounding
        full.run_steps(300).unwrap();
        loc.run_steps(300).unwrap();
        let dmax = full
            .particles
            .pos
            .iter()
            .zip(&loc.particles.pos)
            .map(|(x, y)| norm(sub(*x, *y)))
            .fold(0.0, f64::max);
        eprintln!("law {law}: positions apart by {dmax:.1e} m after 300 steps");
        assert!(dmax < 1e-12 * a, "law {law}: positions apart by {dmax} m");
        // the same bits for any thread count, and across a restart; for Hertz +
        // Mindlin, the same bits in the lane pass and the scalar pass
        let mut reference = make(law, true, 1);
        reference.run_steps(301).unwrap();
        assert_eq!(reference.particles.pos, loc.particles.pos);
        let mut scalar = make(law, true, 1);
        scalar.lanes = false;
        assert_eq!(
            loc.lanes_apply(),
            law == 0 && (grainflow_core::sim::lanes_isa() || grainflow_core::sim::lanes4_isa()),
            "law {law}"
        );
        assert!(!scalar.lanes_apply());
        scalar.run_steps(301).unwrap();
        assert_eq!(scalar.particles.pos, loc.particles.pos);
        assert_eq!(scalar.particles.vel, loc.particles.vel);
        assert_eq!(scalar.particles.omega, loc.particles.omega);
        assert_eq!(scalar.nlist.hist, loc.nlist.hist);
        // the four-lane pass, also where the CPU has the eight-lane one
        let mut four = make(law, true, 1);
        four.lanes4_only = true;
        four.run_steps(301).unwrap();
        assert_eq!(four.particles.pos, loc.particles.pos);
        assert_eq!(four.particles.vel, loc.particles.vel);
        assert_eq!(four.particles.omega, loc.particles.omega);
        assert_eq!(four.nlist.hist, loc.nlist.hist);
        if loc.lanes_apply() {
            // the lane pass's row sums with streaming stores (the engine takes them on
            // large beds only): the same bits
            assert!(!loc.nlist.stream_sums_pay());
            for threads in [1, 2] {
                let mut st = make(law, true, threads);
                st.stream_sums = Some(true);
                st.run_steps(301).unwrap();
                assert_eq!(st.particles.pos, loc.particles.pos);
                assert_eq!(st.particles.vel, loc.particles.vel);
                assert_eq!(st.particles.omega, loc.particles.omega);
                assert_eq!(st.nlist.hist, loc.nlist.hist);
            }
        }
        for threads in [2, 3] {
            let mut e = make(law, true, threads);
            e.run_steps(150).unwrap();
            let bytes = e.to_checkpoint().unwrap();
            let mut e = Engine::from_checkpoint(&bytes, threads).unwrap();
            assert!(e.nlist.local_adds);
            e.run_steps(151).unwrap();
            assert_eq!(reference.particles.pos, e.particles.pos);
            assert_eq!(reference.particles.vel, e.particles.vel);
            assert_eq!(reference.particles.omega, e.particles.omega);
            assert_eq!(reference.nlist.hist, e.nlist.hist);
            assert_eq!(reference.observables(), e.observables());
        }
    }
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Hertz + Mindlin as in the bench (the law of the lane passes).
fn hertz_mindlin(c: &mut EngineConfig) {
    c.contact.stiffness = Some(7.3e7);
    c.contact.restitution = None;
    c.contact.damping = Some(2.0e5);
    c.contact.tangential = TangentialKind::Mindlin;
    c.contact.tangential_stiffness = Some(2.1e7);
    c.contact.tangential_damping = Some(1.0e5);
}

/// The pruned neighbour list (`Engine::prune_lists`, `NeighborList::prune`: the pairs
/// within a tenth of the skin, drawn from the build's candidates whenever a particle
/// has moved half that inner skin) gives the bits of the full list: a gas of 600
/// polydisperse spheres in a periodic box (many prunes and builds; every touching pair
/// is in the list, by brute force) and a settling stack on a floor under gravity, in
/// the full and the compact layout, on 1 and 2 threads, and across a checkpoint. A law
/// with a reach beyond contact (capillary bridges) keeps the full list.
#[test]
fn pruned_lists_give_the_same_bits() {
    let l = 0.02;
    let gas = |prune: bool, threads: usize| {
        let mut c = config(NormalKind::Hertz, [true; 3], [l; 3]);
        hertz_mindlin(&mut c);
        c.threads = threads;
        let mut e = Engine::new(c).unwrap();
        e.prune_lists = prune;
        // prune at every chance, whether or not it pays
        e.prune_keep_max = 1.0;
        e.prune_payback = 0.0;
        e.add_particles(random_particles(600, l, 4e-4, 7)).unwrap();
        e
    };
    let same = |a: &Engine, b: &Engine| {
        assert_eq!(a.particles.pos, b.particles.pos);
        assert_eq!(a.particles.vel, b.particles.vel);
        assert_eq!(a.particles.omega, b.particles.omega);
        assert_eq!(a.particles.force, b.particles.force);
        assert_eq!(a.particles.torque, b.particles.torque);
        assert_eq!(a.observables(), b.observables());
    };
    let mut off = gas(false, 1);
    let mut on = gas(true, 1);
    let mut on2 = gas(true, 2);
    for _ in 0..15 {
        for e in [&mut off, &mut on, &mut on2] {
            e.run_steps(100).unwrap();
        }
        same(&on, &off);
        same(&on2, &off);
        let p = &on.particles;
        let mut brute = 0;
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let d = on.domain.delta(p.pos[i], p.pos[j]);
                if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < p.radius[i] + p.radius[j] {
                    brute += 1;
                }
            }
        }
        assert_eq!(on.observables().contact_count, brute);
    }
    assert!(
        rows_within_candidates(&on) && on.nlist.prunes > 10,
        "prunes {}",
        on.nlist.prunes
    );
    assert!(on.nlist.builds > 3 && off.nlist.prunes == 0 && off.nlist.outer_j.is_empty());
    assert!(on.nlist.j.len() < on.nlist.outer_j.len());
    assert_eq!(on.nlist.builds, off.nlist.builds);

    let (m, a) = (12usize, 1.0e-3);
    let stack = |prune: bool, local: bool, threads: usize, bridges: bool| {
        let ls = m as f64 * a;
        let mut c = config(NormalKind::Hertz, [true, true, false], [ls, ls, 2.0 * ls]);
        hertz_mindlin(&mut c);
        c.gravity = [0.0, 0.0, -9.81];
        if bridges {
            c.contact.surface_tension = Some(0.072);
            c.contact.contact_angle = Some(0.0);
            c.contact.bridge_volume = Some(1e-12);
        }
        c.walls = vec![floor()];
        c.threads = threads;
        c.compact_pairs = Some(local);
        let mut e = Engine::new(c).unwrap();
        e.prune_lists = prune;
        e.prune_keep_max = 1.0;
        e.prune_payback = 0.0;
        e.add_particles(shaken_stack(m, a)).unwrap();
        e
    };
    for local in [false, true] {
        let mut off = stack(false, local, 1, false);
        off.run_steps(1200).unwrap();
        for threads in [1, 2] {
            let mut on = stack(true, local, threads, false);
            on.run_steps(1200).unwrap();
            assert!(on.nlist.prunes > 2, "prunes {}", on.nlist.prunes);
            assert_eq!(on.nlist.local_adds, local);
            same(&on, &off);
        }
        // across a checkpoint of a pruned run
        let mut b = stack(true, local, 1, false);
        b.run_steps(500).unwrap();
        let bytes = b.to_checkpoint().unwrap();
        let mut c = Engine::from_checkpoint(&bytes, 2).unwrap();
        // (the policy is a setting, not state: set again after the restore)
        c.prune_keep_max = 1.0;
        c.prune_payback = 0.0;
        let before = c.nlist.prunes;
        c.run_steps(700).unwrap();
        assert!(c.nlist.prunes > before);
        same(&c, &off);
    }
    let mut br = stack(true, false, 1, true);
    br.run_steps(300).unwrap();
    assert!(br.nlist.reach > 0.0 && br.nlist.prunes == 0 && br.nlist.outer_j.is_empty());

    // left to itself, the engine prunes only while it pays (the same bits either way):
    // not the stack, whose listed pairs nearly all touch, and the gas only until its
    // prunes come too often for the pairs they drop
    let mut st = stack(true, false, 1, false);
    st.prune_keep_max = grainflow_core::neighbor::PRUNE_KEEP_MAX;
    st.prune_payback = grainflow_core::neighbor::PRUNE_PAYBACK;
    st.run_steps(1200).unwrap();
    assert!(st.nlist.prunes == 0 && st.nlist.outer_j.is_empty());
    let mut off = stack(false, false, 1, false);
    off.run_steps(1200).unwrap();
    same(&st, &off);
    let mut g = gas(true, 1);
    g.prune_keep_max = grainflow_core::neighbor::PRUNE_KEEP_MAX;
    g.prune_payback = 1e9;
    let mut goff = gas(false, 1);
    g.run_steps(1500).unwrap();
    goff.run_steps(1500).unwrap();
    assert!(g.nlist.builds > 3 && g.nlist.prunes <= g.nlist.builds);
    same(&g, &goff);
}

/// Whether every pair the list holds is a candidate of the build (the pruned list is a
/// part of the candidate list, row by row and in its order).
fn rows_within_candidates(e: &Engine) -> bool {
    let nl = &e.nlist;
    (0..e.particles.len()).all(|i| {
        let cand = &nl.outer_j[nl.outer_start[i] as usize..nl.outer_start[i + 1] as usize];
        let mut it = cand.iter();
        nl.j[nl.row_start[i] as usize..nl.row_start[i + 1] as usize]
            .iter()
            .all(|j| it.any(|c| c == j))
    })
}
