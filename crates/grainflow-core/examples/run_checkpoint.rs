//! Profiling helper: restore an engine from raw checkpoint bytes and run N steps.
//!
//! `cargo run --release --example run_checkpoint -- STATE.bin STEPS [THREADS]`
//! (write STATE.bin from Python with `open(p, "wb").write(sim.checkpoint_bytes())`).
use grainflow_core::Engine;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: run_checkpoint STATE.bin STEPS [THREADS]");
        std::process::exit(2);
    }
    let bytes = std::fs::read(&args[1]).expect("read state");
    let steps: u64 = args[2].parse().expect("steps");
    let threads: usize = args
        .get(3)
        .map(|t| t.parse().expect("threads"))
        .unwrap_or(1);
    let mut e = Engine::from_checkpoint(&bytes, threads).expect("restore");
    let t0 = std::time::Instant::now();
    e.run_steps(steps).expect("run");
    let t = t0.elapsed().as_secs_f64();
    let n = e.particles.len() as f64;
    println!(
        "{} particles, {steps} steps, {threads} threads: {t:.3} s, {:.4e} particle-steps/s",
        n,
        n * steps as f64 / t
    );
    println!("timers {:?}", e.timers);
}
