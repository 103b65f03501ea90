//! `zerobot render`: a picture of a variant's scene from the task's camera, written as a PNG;
//! with `--rollout`, a video of a run's greedy episodes (see [`crate::commands::rollout`]).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use zerobot_runtime::render::render_scene;
use zerobot_runtime::world::Scene;

use crate::cli::PathFlags;
use crate::commands::prepare_with;
use crate::commands::rollout::{CameraChoice, RecordSpec, record_run};
use crate::commands::train::{EvalSpec, EvalWorld, SuccessAt};

#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// The task file; with --rollout, a run directory written by `zerobot train`.
    pub task: PathBuf,
    /// Where to write the PNG; with --rollout, the video (.gif, or .mp4 where ffmpeg is
    /// installed).
    #[arg(short, long)]
    pub output: PathBuf,
    /// A video of the run's greedy episodes (argmax contacts, mean actions, the evaluation's
    /// seeds): the goal as the ghost, each chosen contact marked, a few envs tiled, each
    /// episode's outcome written in its tile.
    #[arg(long)]
    pub rollout: bool,
    /// With --rollout: envs shown side by side (1 to 16).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u16).range(1..=16), requires = "rollout")]
    pub envs: u16,
    /// With --rollout: episodes per env, one after the other (1 to 20).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=20), requires = "rollout")]
    pub episodes: u16,
    /// With --rollout: the evaluation seed (the same episodes as `zerobot eval --seed`).
    #[arg(long, default_value_t = 0, requires = "rollout")]
    pub seed: u64,
    /// With --rollout: on the real-object stand-in (as `zerobot eval --transfer`).
    #[arg(long, requires = "rollout")]
    pub transfer: bool,
    /// With --rollout: view from `EYE_X,EYE_Y,EYE_Z,TARGET_X,TARGET_Y,TARGET_Z` (world, metres)
    /// instead of the task's camera.
    #[arg(long, value_parser = crate::commands::rollout::camera_flag, requires = "rollout", allow_hyphen_values = true)]
    pub camera: Option<CameraChoice>,
    /// With --rollout: width of one tile, pixels (64 to 1280).
    #[arg(long, default_value_t = 320, value_parser = clap::value_parser!(u32).range(64..=1280), requires = "rollout")]
    pub width: u32,
    /// The plan variant to draw (its object mesh and initial pose).
    #[arg(long, default_value = "zerobot")]
    pub variant: String,
    /// Directory for the plan and assets. Default: build/<task name>.
    #[arg(long)]
    pub build_dir: Option<PathBuf>,
    /// Skip the real2sim stage: only an articulated scene built from its URDF's meshes
    /// (`articulation.geometry: urdf`) renders then.
    #[arg(long)]
    pub no_assets: bool,
    #[command(flatten)]
    pub path_flags: PathFlags,
}

pub fn render(args: &RenderArgs) -> ExitCode {
    if args.rollout {
        return render_rollout(args);
    }
    let prepared = match prepare_with(
        &args.task,
        args.build_dir.as_deref(),
        &args.variant,
        !args.no_assets,
        &args.path_flags,
    ) {
        Ok(prepared) => prepared,
        Err(code) => return code,
    };
    let started = Instant::now();
    let picture = match Scene::build(&prepared.config).and_then(|scene| render_scene(&scene)) {
        Ok(picture) => picture,
        Err(error) => {
            eprintln!("error: {}: {error}", args.task.display());
            return ExitCode::FAILURE;
        }
    };
    let seconds = started.elapsed().as_secs_f64();
    if let Err(message) = write_png_atomically(&args.output, &picture) {
        eprintln!("error: {message}");
        return ExitCode::FAILURE;
    }
    println!(
        "rendered {} (variant {}) → {} ({}×{}, {:.0} ms)",
        args.task.display(),
        args.variant,
        args.output.display(),
        picture.width,
        picture.height,
        seconds * 1e3
    );
    ExitCode::SUCCESS
}

fn render_rollout(args: &RenderArgs) -> ExitCode {
    let started = Instant::now();
    let spec = EvalSpec {
        envs: usize::from(args.envs),
        episodes: usize::from(args.episodes),
        sampling: zerobot_runtime::learn::episodes::Sampling::GREEDY,
        world: if args.transfer {
            EvalWorld::Transfer(Default::default())
        } else {
            EvalWorld::Trained
        },
        success_at: SuccessAt::End,
        seed: args.seed,
    };
    let record = RecordSpec {
        tiles: usize::from(args.envs),
        rounds: usize::from(args.episodes),
        tile_width: args.width,
        camera: args.camera.unwrap_or(CameraChoice::Task),
    };
    let mode = crate::progress::Mode::for_stderr(true);
    match record_run(
        &args.task,
        &spec,
        spec.envs,
        &record,
        &args.output,
        mode,
        None,
    ) {
        Ok((result, frames)) => {
            println!(
                "rendered {} episodes of {} → {} ({frames} frames, {:.1} s); {} of {} succeeded",
                result.episodes,
                args.task.display(),
                args.output.display(),
                started.elapsed().as_secs_f64(),
                result.successes,
                result.episodes
            );
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// Encodes the PNG in memory and writes it atomically: a reader never sees half a picture.
fn write_png_atomically(
    path: &Path,
    picture: &zerobot_runtime::render::RgbPicture,
) -> Result<(), String> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut png = std::io::Cursor::new(Vec::new());
    image::write_buffer_with_format(
        &mut png,
        &picture.pixels,
        picture.width,
        picture.height,
        image::ExtendedColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|e| format!("cannot encode the picture: {e}"))?;
    zerobot_plan::files::write_atomic(path, png.get_ref())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}
