//! Why contact candidates are refused, on the slide_bowl scene (or the microwave's door with the
//! argument `open_microwave`): 2,000 candidates per contact type, tallied by the first obstacle
//! the gripper would touch (`None` = valid) and by whether the sampled normal points up.
//! `cargo run --release -p zerobot-runtime --example contact_validity [open_microwave]`.

#[path = "../tests/common/mod.rs"]
mod common;
use std::collections::BTreeMap;
use zerobot_runtime::contact::{ContactKind, ContactSampler};
use zerobot_runtime::env::{Env, EnvContext};
use zerobot_runtime::math::SplitMix64;

fn main() {
    let config = match std::env::args().nth(1).as_deref() {
        Some("open_microwave") => common::open_microwave(),
        _ => common::slide_bowl(),
    };
    let context = EnvContext::new(&config).unwrap();
    let env = Env::new(&context, 0);
    let sampler = ContactSampler::new(&context);
    let pose = env.world.part_pose(&context.scene);
    let mut rng = SplitMix64::new(1);
    for kind in [ContactKind::Push, ContactKind::Grasp] {
        let mut roles: BTreeMap<String, usize> = BTreeMap::new();
        for _ in 0..2000 {
            let (p, n) = sampler.surface_point(&mut rng).unwrap();
            let roll = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI) as f32;
            let Some(tcp) = sampler.candidate_tcp(
                &pose,
                kind,
                p,
                n,
                roll,
                rng.uniform(0.0, f64::from(zerobot_runtime::contact::MAX_PUSH_TILT)) as f32,
            ) else {
                *roles.entry("none".into()).or_default() += 1;
                continue;
            };
            let palm = tcp * context.scene.gripper.palm_from_tcp.inverse();
            let q = if kind.open() {
                context.scene.gripper.open_value()
            } else {
                context.scene.gripper.closed_value()
            };
            let r = env.first_obstacle_near(&context, &palm, q);
            *roles
                .entry(format!("{r:?} n.z>{}", (pose.rotation * n).z > 0.5))
                .or_default() += 1;
        }
        println!("{kind:?}: {roles:?}");
    }
}
