//! Simulation throughput on the slide_bowl scene (the bowl's reference mesh at its scene.json pose
//! on the table box), 256 envs, random actions, 1 and 2 threads:
//! `cargo run --release -p zerobot-runtime --example bench_sim`.

#[path = "../tests/common/mod.rs"]
mod common;

fn main() -> Result<(), zerobot_runtime::BenchError> {
    let config = common::slide_bowl();
    for threads in [1, 2] {
        let result = zerobot_runtime::bench_sim(&config, 256, threads, 100)?;
        println!(
            "{} envs, {} thread(s): {:.0} physics steps/s, {:.0} control steps/s, {:.2} µs per world step",
            result.envs,
            result.threads,
            result.physics_steps_per_s,
            result.control_steps_per_s,
            result.us_per_world_step
        );
    }
    Ok(())
}
