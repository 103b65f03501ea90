//! Rollout videos of a run: `zerobot render RUN_DIR --rollout -o rollout.gif` and
//! `zerobot eval RUN_DIR --video DIR`. Greedy episodes, as the evaluation runs them (argmax
//! contacts, mean actions, the same seeds), recorded for a few envs from the task's camera.

use std::path::Path;

use zerobot_runtime::Vector;
use zerobot_runtime::learn::eval::{EvalHooks, EvalResult, Outcome};
use zerobot_runtime::render::Camera;
use zerobot_runtime::video::Recorder;

use crate::commands::train::{
    EvalSpec, EvalWorld, Learned, eval_learner, evaluate_learned, read_run, round_message,
};
use crate::progress::{CountProgress, Mode};
use crate::video::{Labels, check_video_path, compose, write_video};

/// Horizontal field of view of a `--camera` look-at camera, degrees.
const LOOK_AT_FOV_DEG: f32 = 60.0;

/// Where the video is seen from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraChoice {
    /// The task's camera (the plan's view).
    Task,
    /// `--camera EYE_X,EYE_Y,EYE_Z,TARGET_X,TARGET_Y,TARGET_Z` (world frame, metres).
    LookAt { eye: [f32; 3], target: [f32; 3] },
}

pub fn camera_flag(text: &str) -> Result<CameraChoice, String> {
    let values: Vec<f32> = text
        .split(',')
        .map(|t| t.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("`{text}`: every value must be a number (metres)"))?;
    match values.as_slice() {
        [ex, ey, ez, tx, ty, tz] if values.iter().all(|v| v.is_finite()) => {
            if (ex - tx).abs() + (ey - ty).abs() + (ez - tz).abs() < 1e-6 {
                return Err(format!(
                    "`{text}`: the eye and the target are the same point"
                ));
            }
            Ok(CameraChoice::LookAt {
                eye: [*ex, *ey, *ez],
                target: [*tx, *ty, *tz],
            })
        }
        _ => Err(format!(
            "`{text}` is not EYE_X,EYE_Y,EYE_Z,TARGET_X,TARGET_Y,TARGET_Z (for example 1.2,0,0.8,0.5,0,0.05)"
        )),
    }
}

/// What to record.
#[derive(Debug, Clone, Copy)]
pub struct RecordSpec {
    /// Envs shown, tiled (the first ones of the evaluation).
    pub tiles: usize,
    /// Rounds recorded (one episode per tile each).
    pub rounds: usize,
    /// Width of one tile, pixels.
    pub tile_width: u32,
    pub camera: CameraChoice,
}

/// Runs the evaluation `spec` on `envs` envs, records `record` of it and writes the video to
/// `path` (.gif, or .mp4 through ffmpeg). Returns the evaluation's result and the frame count.
pub fn record_run(
    run_dir: &Path,
    spec: &EvalSpec,
    envs: usize,
    record: &RecordSpec,
    path: &Path,
    mode: Mode,
    outcomes: Option<&mut Vec<Outcome>>,
) -> Result<(EvalResult, usize), String> {
    check_video_path(path)?;
    let (info, plan) = read_run(run_dir)?;
    let (mut learner, learned) = eval_learner(run_dir, spec, envs)?;
    let context = learner.vec_env.context();
    let scene = context.scene.clone();
    let aspect_view = scene.config.sim.view.clone();
    let camera = match record.camera {
        CameraChoice::Task => {
            let view = aspect_view.as_ref().ok_or_else(|| {
                "the plan has no view (`sim.view` is null): give a camera with \
                 --camera EYE_X,EYE_Y,EYE_Z,TARGET_X,TARGET_Y,TARGET_Z"
                    .to_string()
            })?;
            Camera::with_width(view, record.tile_width)
        }
        CameraChoice::LookAt { eye, target } => {
            let aspect = aspect_view.as_ref().map_or(0.75, |v| {
                v.intrinsics.height as f32 / v.intrinsics.width.max(1) as f32
            });
            let height = ((record.tile_width as f32 * aspect).round() as u32).max(1);
            Camera::look_at(
                Vector::from_array(eye),
                Vector::from_array(target),
                record.tile_width,
                height,
                LOOK_AT_FOV_DEG.to_radians(),
            )
        }
    };
    let tiles = record.tiles.clamp(1, learner.num_envs());
    let mut recorder =
        Recorder::new(scene.clone(), camera, (0..tiles).collect()).map_err(|e| e.to_string())?;
    let mut progress = CountProgress::new(mode, "eval", spec.episodes.max(1) as u64);
    let mut on_round = |done: usize, so_far: &EvalResult| {
        progress.report(done as u64, &round_message(so_far));
    };
    let mut hooks = EvalHooks {
        observer: &mut recorder,
        observed_rounds: record.rounds.max(1),
        on_round: &mut on_round,
        outcomes,
        sequential: None,
    };
    let result = evaluate_learned(&mut learner, &learned, spec, &mut hooks);
    progress.finish();
    let result = result?;
    let config = &scene.config;
    let step_s = config.sim.physics_dt * f64::from(config.sim.substeps.max(1));
    let world = match spec.world {
        EvalWorld::Trained => "trained world",
        EvalWorld::Transfer(_) => "real-object stand-in",
    };
    let kind = match learned {
        Learned::Policy(..) => "policy",
        Learned::Sequence(_) => "open-loop sequence",
    };
    let labels = Labels {
        tiles: (0..tiles).map(|k| format!("episode {}", k + 1)).collect(),
        horizon: learner.episode_steps,
        step_s,
        title: format!(
            "{} ({}) - {kind}, {world}, seed {}",
            plan.task.name, info.variant, spec.seed
        ),
    };
    let frames = compose(&recorder, &labels);
    write_video(path, &frames)?;
    Ok((result, frames.len()))
}
