//! `zerobot render`: a picture of a variant's scene from the task's camera, written as a PNG.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use zerobot_runtime::render::render_scene;
use zerobot_runtime::world::Scene;

use crate::cli::PathFlags;
use crate::commands::prepare_with;

#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// The task file.
    pub task: PathBuf,
    /// Where to write the PNG.
    #[arg(short, long)]
    pub output: PathBuf,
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

/// Writes next to `path` and renames, so a reader never sees half a picture.
fn write_png_atomically(
    path: &Path,
    picture: &zerobot_runtime::render::RgbPicture,
) -> Result<(), String> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let name = path.file_name().map_or_else(
        || "picture.png".into(),
        |n| n.to_string_lossy().into_owned(),
    );
    let temporary = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    image::save_buffer_with_format(
        &temporary,
        &picture.pixels,
        picture.width,
        picture.height,
        image::ExtendedColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|e| format!("cannot write {}: {e}", temporary.display()))?;
    std::fs::rename(&temporary, path).map_err(|e| {
        let _ = std::fs::remove_file(&temporary);
        format!("cannot move the picture to {}: {e}", path.display())
    })
}
