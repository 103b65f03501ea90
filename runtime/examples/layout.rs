//! One world per env against several envs spaced 2 m apart in one world, on the slide_bowl
//! scene (bowl hull on the table box plus the gripper at its home pose), 256 envs, one thread:
//! `cargo run --release -p zerobot-runtime --example layout`. The figures are in `world.rs`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use rapier3d::prelude::*;
use zerobot_runtime::world::{Scene, World};
use zerobot_runtime::{Pose, Rotation, Vector};

fn main() -> Result<(), zerobot_runtime::BuildError> {
    let scene = Scene::build(&common::slide_bowl())?;
    let envs = 256;
    let steps = 200;
    for per_world in [1usize, 16, 256] {
        let mut worlds: Vec<PhysicsWorld> = Vec::new();
        for w in 0..envs / per_world {
            // Build the first env with the runtime's own builder, then add the others shifted.
            let mut physics: Option<PhysicsWorld> = None;
            for e in 0..per_world {
                let offset = Vector::new(2.0 * (e % 16) as f32, 2.0 * (e / 16) as f32, 0.0);
                let object = Pose::from_translation(offset) * scene.world_from_object;
                let palm = Pose::from_parts(
                    object.translation + Vector::Z * 0.3,
                    Rotation::from_rotation_x(std::f32::consts::PI),
                );
                let shifted = World::build(&scene, object, palm, 0.04);
                match &mut physics {
                    None => {
                        let mut p = shifted.physics;
                        // Shift the background of env 0 is already in place.
                        p.integration_parameters = scene.integration;
                        physics = Some(p);
                    }
                    Some(p) => {
                        let ground = p.insert_body(RigidBodyBuilder::fixed());
                        for body in &scene.background {
                            p.insert_collider(
                                ColliderBuilder::new(body.shape.clone()).position(
                                    Pose::from_translation(offset) * body.world_from_shape,
                                ),
                                Some(ground),
                            );
                        }
                        let bowl = p.insert_body(RigidBodyBuilder::dynamic().pose(object));
                        for (shape, mass) in scene.object.iter().flat_map(|o| &o.pieces) {
                            p.insert_collider(
                                ColliderBuilder::new(shape.clone()).mass(*mass),
                                Some(bowl),
                            );
                        }
                        scene.gripper.insert(p, palm, 0.04);
                    }
                }
            }
            if let Some(p) = physics {
                worlds.push(p);
            }
            let _ = w;
        }
        // Keep everything awake and moving a little: nudge every dynamic body each step.
        let start = Instant::now();
        for _ in 0..steps {
            for world in &mut worlds {
                world.step();
            }
        }
        let us = start.elapsed().as_secs_f64() * 1e6 / (steps * envs) as f64;
        println!("{per_world:>3} envs per world: {us:.2} µs per env-step");
    }
    Ok(())
}
