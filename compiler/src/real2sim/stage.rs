//! The real2sim stage of `zerobot compile`: for every distinct object mesh of the plan's
//! variants, a metric mesh in the object frame, its convex decomposition and the object's initial
//! pose, cached in the build directory by the content hash of everything they come from.
//!
//! [`run_stage`] reads the view's cloud once, fits the sources in parallel, then compares each
//! with the reference and cuts articulated objects into links. One source's fit
//! (`fit_source`) runs in named stages, each a function here:
//!
//! 1. `produce`: the image-to-3D generator's mesh (`generate: true` only);
//! 2. `cache_key`, then `read_cache`: a finished fit with the same key is reused;
//! 3. `register`: the source on the view's cloud: `register_file` (ICP of a given or
//!    generated mesh), `reconstruct_from_view` (zb_noprior's Poisson surface) or
//!    `retrieve_from_library` (ACDC-NN's retrieval, then ICP);
//! 4. `to_object_frame`: the metric mesh and the object's initial pose;
//! 5. `quality_gate`: how much of the cloud it explains;
//! 6. the convex decomposition (`decompose.rs`);
//! 7. `write_fit`: the files, `fit.json` last.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use zerobot_spec::{Diagnostic, Span, TaskFile};

use super::clean::{MeshReport, clean_mesh};
use super::cloud::{ObservedDepth, PointCloud, back_project};
use super::decimate::{DECIMATE_ABOVE, DECIMATE_TARGET, decimate};
use super::decompose::{ConvexHull, convex_decomposition, read_hulls, write_hulls};
use super::generator::{ENV_VAR as GENERATOR_ENV_VAR, FoundSetting, GeneratorError, generate};
use super::icp::{AlignOptions, align_in_view};
use super::library::{load_library, rank_by_similarity, same_object};
use super::metrics::{bbox_diagonal, chamfer, fit_quality, points_bbox, points_diagonal};
use super::parts::{MAX_JOINT_DISTANCE_M, PartProblem, split_links};
use super::poisson::{PoissonOptions, poisson_mesh};
use super::reach::{ReachReport, check_reach};
use super::render::render_report;
use super::transform::Similarity;
use crate::inputs::image::{load_depth, load_mask};
use crate::inputs::mesh::{TriMesh, load_mesh};
use crate::math::{clean_zero, wxyz};
use crate::plan::{LinkAsset, LinkGeometry, ObjectAssets, ObjectMesh, Plan, Pose, ViewConfig};

/// Bumped when the stage's outputs change for the same inputs (invalidates every cache).
pub const STAGE_VERSION: u32 = 6;
/// How many of the library meshes nearest by the view's shape ACDC-NN fits before it keeps the
/// best-fitting one.
const RETRIEVAL_CANDIDATES: usize = 3;
/// A retrieved mesh fitted larger than this multiple of the view cloud's bounding-box diagonal
/// is implausible: one view shows well over a third of an object.
const MAX_RETRIEVED_SIZE_RATIO: f64 = 3.0;
/// A fit that explains less of the cloud than this is refused.
pub const MIN_FITNESS: f64 = 0.8;
/// Metres: cloud points this close to the fitted surface count as explained.
pub const INLIER_DISTANCE: f64 = 0.01;

/// Where the stage reads and writes.
pub struct StageInput<'a> {
    pub task: &'a TaskFile,
    /// The task file's directory (plan paths are relative to it).
    pub task_dir: &'a Path,
    /// The plan's directory; assets go to `out_dir/real2sim/<cache key>/`.
    pub out_dir: &'a Path,
    /// Told of every mesh source as its fit finishes (from the fitting threads).
    pub progress: Option<&'a (dyn Fn(&SourceProgress) + Sync)>,
    /// The image-to-3D generator setting, found by the caller (the environment, the config
    /// file): used only by a task that asks for `generate: true`.
    pub generator: &'a Result<FoundSetting, GeneratorError>,
}

/// One mesh source's fit has finished.
#[derive(Debug, Clone)]
pub struct SourceProgress {
    /// The source, as the report names it (`generated`, `reference`, `poisson_from_view`, …).
    pub source: String,
    /// Fits finished so far, of `total`.
    pub done: usize,
    pub total: usize,
    pub seconds: f64,
    /// Taken from the cache.
    pub cached: bool,
    /// The fit failed (its diagnostic follows with the others).
    pub failed: bool,
}

/// The name of a mesh source.
fn source_name(mesh: &ObjectMesh) -> &'static str {
    match mesh {
        ObjectMesh::Generated { .. } => "generated",
        ObjectMesh::ImageTo3d => "image_to_3d",
        ObjectMesh::Reference { .. } => "reference",
        ObjectMesh::PoissonFromView => "poisson_from_view",
        ObjectMesh::NearestInLibrary { .. } => "nearest_in_library",
    }
}

/// What the stage found for one mesh source, as `zerobot real2sim --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshVariantReport {
    /// The variants that simulate this mesh (e.g. `zerobot`, `nocontact`, …).
    pub variants: Vec<String>,
    /// `generated`, `reference`, `poisson_from_view` or `nearest_in_library:<name>`.
    pub source: String,
    pub scale: f64,
    pub world_from_object: Pose,
    pub fitness: f64,
    pub rmse: f64,
    /// Best fitness minus the best clearly different fit's: near 0 means ambiguous.
    pub runner_up_gap: Option<f64>,
    /// The fitted mesh's size against the reference mesh's, minus 1.
    pub scale_error_rel: Option<f64>,
    /// Symmetric Chamfer distance to the reference mesh fitted to the same view, metres.
    pub chamfer_m: Option<f64>,
    pub hulls: usize,
    pub triangles: usize,
    pub input_mesh: Option<MeshReportJson>,
    pub mesh: String,
    pub report_png: String,
    pub cached: bool,
    pub seconds: f64,
}

/// The source mesh's cleaning report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshReportJson {
    /// Triangles of the source before decimation, when it had more than
    /// [`DECIMATE_ABOVE`] (vertex clustering down to [`DECIMATE_TARGET`]); absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decimated_from: Option<usize>,
    pub welded_vertices: usize,
    pub degenerate_triangles: usize,
    pub boundary_edges: usize,
    pub boundary_loops: usize,
    pub non_manifold_edges: usize,
    pub watertight: bool,
}

impl From<&MeshReport> for MeshReportJson {
    fn from(r: &MeshReport) -> Self {
        Self {
            decimated_from: None,
            welded_vertices: r.welded_vertices,
            degenerate_triangles: r.degenerate_triangles,
            boundary_edges: r.boundary_edges,
            boundary_loops: r.boundary_loops,
            non_manifold_edges: r.non_manifold_edges,
            watertight: r.watertight,
        }
    }
}

/// What is cached next to the assets: enough to fill the plan and the report again.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct CachedFit {
    stage_version: u32,
    source: String,
    assets: ObjectAssets,
    runner_up_gap: Option<f64>,
    hulls: usize,
    triangles: usize,
    input_mesh: Option<MeshReportJson>,
}

/// Runs the stage and fills `assets` of every variant's object. Problems are located in the
/// task file (e.g. an empty mask at `object.view.mask`, an unalignable mesh at its path).
pub fn run_stage(plan: &mut Plan, input: &StageInput) -> Result<Staged, Vec<Diagnostic>> {
    let Some(view) = plan.variants.first().and_then(|v| v.sim.view.clone()) else {
        return Ok(Staged::default());
    };
    let base = input.task_dir;
    let seen = view_cloud(&view, base, input.task)?;
    let view_key = view_key(plan, &view);
    let max_hulls = plan
        .variants
        .first()
        .map_or(16, |v| v.sim.object.max_convex_hulls);

    // One fit per distinct mesh source, shared by the variants that use it.
    let mut sources: Vec<(ObjectMesh, Vec<usize>)> = Vec::new();
    for (index, variant) in plan.variants.iter().enumerate() {
        match sources
            .iter_mut()
            .find(|(mesh, _)| *mesh == variant.sim.object.mesh)
        {
            Some((_, users)) => users.push(index),
            None => sources.push((variant.sim.object.mesh.clone(), vec![index])),
        }
    }
    let mut reports = Vec::new();
    let mut reference_in_world: Option<(TriMesh, PathBuf)> = None;
    let mut problems = Vec::new();
    let mut reach: Option<ReachReport> = None;
    // The reference first: the others are compared against it.
    sources.sort_by_key(|(mesh, _)| !matches!(mesh, ObjectMesh::Reference { .. }));
    let reference_path = plan.variants.iter().find_map(|v| match &v.sim.object.mesh {
        ObjectMesh::Reference { path } => Some(path.clone()),
        _ => None,
    });
    if reference_path.is_some()
        && !sources
            .iter()
            .any(|(m, _)| matches!(m, ObjectMesh::Reference { .. }))
    {
        // No oracle variant, but a reference to compare with: fit it too, without a variant.
        sources.insert(
            0,
            (
                ObjectMesh::Reference {
                    path: reference_path.clone().unwrap_or_default(),
                },
                Vec::new(),
            ),
        );
    }
    // The sources are fitted in parallel (one fit's convex decomposition is single-threaded, so
    // it overlaps another's ICP), then compared with the reference in order.
    let fits: Vec<(Result<Fitted, Diagnostic>, f64)> = {
        use rayon::prelude::*;
        let plan: &Plan = plan;
        let done = std::sync::atomic::AtomicUsize::new(0);
        let total = sources.len();
        sources
            .par_iter()
            .map(|(mesh, _)| {
                let started = Instant::now();
                let fitted = fit_source(mesh, &seen, &view, plan, input, &view_key, max_hulls);
                let seconds = started.elapsed().as_secs_f64();
                if let Some(report) = input.progress {
                    report(&SourceProgress {
                        source: source_name(mesh).to_owned(),
                        done: done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                        total,
                        seconds,
                        cached: fitted.as_ref().is_ok_and(|f| f.from_cache),
                        failed: fitted.is_err(),
                    });
                }
                (fitted, seconds)
            })
            .collect()
    };
    for ((mesh, users), (fitted, seconds)) in sources.iter().zip(fits) {
        let fitted = match fitted {
            Ok(fitted) => fitted,
            Err(problem) => {
                problems.push(problem);
                continue;
            }
        };
        let mesh_in_world = world_mesh(&fitted.metric, &fitted.cached.assets.world_from_object);
        if users.contains(&0) {
            reach = Some(check_reach(
                plan,
                input.task,
                &fitted.metric,
                &fitted.cached.assets.world_from_object,
            ));
        }
        if matches!(mesh, ObjectMesh::Reference { .. }) {
            reference_in_world = Some((mesh_in_world.clone(), fitted.dir.clone()));
        }
        let (scale_error_rel, chamfer_m) = match &reference_in_world {
            Some((reference, reference_dir)) => {
                compare_with_reference(&fitted.dir, &mesh_in_world, reference, reference_dir)
            }
            None => (None, None),
        };
        let asset_dir = fitted.dir.clone();
        let links = match link_parts(plan, input, &mesh_in_world, &fitted, &fitted.cached.source) {
            Ok(links) => links,
            Err(mut found) => {
                problems.append(&mut found);
                Vec::new()
            }
        };
        for &user in users {
            let mut assets = fitted.cached.assets.clone();
            assets.links = links.clone();
            plan.variants[user].sim.object.assets = Some(assets);
        }
        reports.push(MeshVariantReport {
            variants: users
                .iter()
                .map(|&i| plan.variants[i].name.clone())
                .collect(),
            source: fitted.cached.source.clone(),
            scale: fitted.cached.assets.scale,
            world_from_object: fitted.cached.assets.world_from_object,
            fitness: fitted.cached.assets.fitness,
            rmse: fitted.cached.assets.rmse,
            runner_up_gap: fitted.cached.runner_up_gap,
            scale_error_rel,
            chamfer_m,
            hulls: fitted.cached.hulls,
            triangles: fitted.cached.triangles,
            input_mesh: fitted.cached.input_mesh.clone(),
            mesh: fitted.cached.assets.mesh.clone(),
            report_png: relative(input.out_dir, &asset_dir.join("report.png")),
            cached: fitted.from_cache,
            seconds,
        });
    }
    let reach = reach.unwrap_or_default();
    problems.extend(reach.errors);
    if problems.is_empty() {
        Ok(Staged {
            reports,
            warnings: reach.warnings,
        })
    } else {
        Err(problems)
    }
}

/// An articulated object built from the fitted mesh (`geometry: fitted`): the mesh cut into its
/// links by the task's segmentation, each part written next to the fit in its link's frame.
/// Nothing for other tasks.
fn link_parts(
    plan: &Plan,
    input: &StageInput,
    mesh_in_world: &TriMesh,
    fitted: &Fitted,
    source: &str,
) -> Result<Vec<LinkAsset>, Vec<Diagnostic>> {
    let Some(articulation) = plan
        .variants
        .first()
        .and_then(|v| v.sim.articulation.as_ref())
        .filter(|a| a.geometry == LinkGeometry::Fitted)
    else {
        return Ok(Vec::new());
    };
    // Where each region was written (the plan keeps them in the task's order).
    let spans: Vec<Span> = input
        .task
        .articulation
        .as_ref()
        .and_then(|a| a.segmentation.as_ref())
        .map(|s| s.value.iter().map(|r| r.region.span).collect())
        .unwrap_or_default();
    let span_of = |index: usize| spans.get(index).copied().unwrap_or_default();
    let regions = &articulation.segmentation;
    let parts = split_links(
        mesh_in_world,
        &articulation.world_from_base,
        &articulation.root_link,
        regions,
    )
    .map_err(|found| {
        found
            .into_iter()
            .map(|problem| match problem {
                PartProblem::Empty { index } => Diagnostic::new(
                    "compiler::segmentation_empty",
                    span_of(index),
                    format!(
                        "the region of `{}` holds none of the {source} mesh's triangles",
                        regions[index].link
                    ),
                )
                .label("empty region")
                .help("the box is in the root link's frame (the frame `world_from_base` places), with the object as the view shows it: move or grow it over the link"),
                PartProblem::Overlap { index, other, triangles } => Diagnostic::new(
                    "compiler::segmentation_overlap",
                    span_of(index),
                    format!(
                        "the regions of `{}` and `{}` share {triangles} of the {source} mesh's triangles",
                        regions[index].link, regions[other].link
                    ),
                )
                .label("overlaps another region")
                .related(span_of(other), "this region")
                .help("each triangle belongs to one link: make the boxes disjoint"),
                PartProblem::MissesJoint { index, distance } => Diagnostic::new(
                    "compiler::segmentation_misses_joint",
                    span_of(index),
                    format!(
                        "the part of `{}` cut from the {source} mesh comes no nearer than {:.0} mm to its joint's axis",
                        regions[index].link,
                        distance * 1000.0
                    ),
                )
                .label("region away from the joint")
                .help(format!(
                    "a link turns about its joint: its region must reach the joint (within {:.0} mm); check the box against the URDF's joint origin",
                    MAX_JOINT_DISTANCE_M * 1000.0
                )),
            })
            .collect::<Vec<_>>()
    })?;
    let mut assets = Vec::with_capacity(parts.len());
    for part in parts {
        let path = fitted.dir.join(format!("link_{}.obj", part.link));
        let text = obj_text(
            &part.mesh,
            source,
            &format!("the frame of link `{}`", part.link),
        );
        write_atomic(&path, text.as_bytes()).map_err(|e| {
            vec![
                Diagnostic::new(
                    "compiler::build_write",
                    Span::default(),
                    format!("cannot write {}: {e}", path.display()),
                )
                .help("check the output directory"),
            ]
        })?;
        let hulls = {
            let max_hulls = plan.variants[0].sim.object.max_convex_hulls;
            let hulls_path = fitted.dir.join(format!("link_{}.hulls.txt", part.link));
            part_hulls(&part.mesh, &text, &hulls_path, max_hulls).map_err(|reason| {
                let index = regions
                    .iter()
                    .position(|r| r.link == part.link)
                    .unwrap_or(0);
                vec![Diagnostic::new(
                    "compiler::decomposition_failed",
                    span_of(index),
                    format!("the part of `{}` cut from the {source} mesh: {reason}", part.link),
                )
                .label("this link's part")
                .help("the region must hold a solid piece of the mesh (not a few stray triangles)")]
            })?;
            relative(input.out_dir, &hulls_path)
        };
        assets.push(LinkAsset {
            link: part.link,
            mesh: relative(input.out_dir, &path),
            hulls,
            triangles: part.mesh.triangles.len(),
        });
    }
    Ok(assets)
}

/// The convex decomposition of a link's part, cached next to it by the part's content.
fn part_hulls(mesh: &TriMesh, obj: &str, path: &Path, max_hulls: u32) -> Result<(), String> {
    let key = blake3::hash(format!("{obj}\n{max_hulls}").as_bytes())
        .to_hex()
        .to_string();
    let key_path = path.with_extension("key");
    if std::fs::read_to_string(&key_path).is_ok_and(|k| k == key) && read_hulls(path).is_ok() {
        return Ok(());
    }
    let hulls = convex_decomposition(mesh, max_hulls).map_err(|e| e.to_string())?;
    write_hulls(path, &hulls).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    write_atomic(&key_path, key.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", key_path.display()))
}

/// What the stage built: a report per fitted mesh source, and warnings about the task that do
/// not stop it (see [`check_reach`]).
#[derive(Debug, Default)]
pub struct Staged {
    pub reports: Vec<MeshVariantReport>,
    pub warnings: Vec<Diagnostic>,
}

/// The size error and Chamfer distance of a fit against the reference's, both in the world frame
/// (a mesh's own frame's box depends on how that frame is turned: a generated mesh comes yawed).
/// Cached next to the fit, per reference fit: a cached compile does not recompute them.
fn compare_with_reference(
    dir: &Path,
    mesh_in_world: &TriMesh,
    reference: &TriMesh,
    reference_dir: &Path,
) -> (Option<f64>, Option<f64>) {
    let name = reference_dir
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let path = dir.join(format!("versus-{name}.json"));
    if let Some([scale, chamfer_m]) = std::fs::read(&path)
        .ok()
        .and_then(|bytes| serde_json::from_slice::<[f64; 2]>(&bytes).ok())
    {
        return (Some(scale), Some(chamfer_m));
    }
    let scale = bbox_diagonal(mesh_in_world) / bbox_diagonal(reference) - 1.0;
    let chamfer_m = chamfer(mesh_in_world, reference);
    // A lost write only costs the next compile the computation.
    let _ = write_atomic(
        &path,
        serde_json::to_string(&[scale, chamfer_m])
            .unwrap_or_default()
            .as_bytes(),
    );
    (Some(scale), Some(chamfer_m))
}

struct Fitted {
    metric: TriMesh,
    cached: CachedFit,
    dir: PathBuf,
    from_cache: bool,
}

/// What the view gives the fit: the object's cloud, and the whole depth image for the
/// free-space ranking.
struct SeenView {
    cloud: PointCloud,
    depth: Option<ObservedDepth>,
}

fn view_cloud(
    view: &ViewConfig,
    base: &Path,
    task: &TaskFile,
) -> Result<SeenView, Vec<Diagnostic>> {
    let spans = task
        .object
        .view
        .as_ref()
        .map(|v| (v.depth.span, v.mask.span));
    let (depth_span, mask_span) = spans.unwrap_or_default();
    let depth = load_depth(&base.join(&view.depth)).map_err(|e| {
        vec![
            Diagnostic::new(
                "compiler::image_decode",
                depth_span,
                format!("`object.view.depth`: {e}"),
            )
            .label("this image"),
        ]
    })?;
    let mask = load_mask(&base.join(&view.mask)).map_err(|e| {
        vec![
            Diagnostic::new(
                "compiler::image_decode",
                mask_span,
                format!("`object.view.mask`: {e}"),
            )
            .label("this image"),
        ]
    })?;
    let observed = ObservedDepth::new(
        &depth,
        &view.intrinsics,
        view.depth_scale,
        &view.world_from_camera,
    );
    let cloud = back_project(&depth, &mask, &view.intrinsics, view.depth_scale, &view.world_from_camera).map_err(|error| {
        vec![
            Diagnostic::new("compiler::view_cloud", mask_span, format!("real2sim found no usable object cloud in the view: {error}"))
                .label("this mask over the depth image")
                .help("the mask must cover the object where the depth camera saw it; check that mask, depth and intrinsics come from the same view"),
        ]
    })?;
    Ok(SeenView {
        cloud,
        depth: observed,
    })
}

/// Hash of the view: the depth and mask files' hashes and the camera.
fn view_key(plan: &Plan, view: &ViewConfig) -> String {
    let mut hasher = blake3::Hasher::new();
    for input in &plan.inputs {
        if input.role == "object.view.depth" || input.role == "object.view.mask" {
            hasher.update(input.blake3.as_bytes());
        }
    }
    hasher.update(serde_json::to_string(view).unwrap_or_default().as_bytes());
    hasher.finalize().to_hex().to_string()
}

fn span_of_mesh(task: &TaskFile, mesh: &ObjectMesh) -> Span {
    match mesh {
        ObjectMesh::Reference { .. } => task
            .object
            .mesh
            .reference
            .as_ref()
            .map_or(generated_span(task), |r| r.span),
        ObjectMesh::Generated { .. } | ObjectMesh::ImageTo3d => generated_span(task),
        ObjectMesh::PoissonFromView | ObjectMesh::NearestInLibrary { .. } => task
            .baselines
            .as_ref()
            .and_then(|list| {
                let wanted = if matches!(mesh, ObjectMesh::PoissonFromView) {
                    "zb_noprior"
                } else {
                    "acdc_nn"
                };
                list.value
                    .iter()
                    .find(|b| b.value.as_str() == wanted)
                    .map(|b| b.span)
            })
            .unwrap_or(generated_span(task)),
    }
}

/// Cleans a source mesh, decimating it first when it has more than [`DECIMATE_ABOVE`]
/// triangles.
fn prepare_mesh(raw: &TriMesh) -> (TriMesh, MeshReportJson) {
    let (clean, report) = clean_mesh(raw);
    if clean.triangles.len() <= DECIMATE_ABOVE {
        return (clean, MeshReportJson::from(&report));
    }
    match decimate(&clean, DECIMATE_TARGET) {
        Some((small, decimation)) => {
            // The report stays the source's (its holes are the user's to know about).
            let (small, _) = clean_mesh(&small);
            let mut json = MeshReportJson::from(&report);
            json.decimated_from = Some(decimation.triangles_before);
            (small, json)
        }
        None => (clean, MeshReportJson::from(&report)),
    }
}

/// Where the generated mesh is named in the task (`generated:` or `generate:`).
fn generated_span(task: &TaskFile) -> Span {
    task.object
        .mesh
        .generated_span()
        .unwrap_or(task.object.name.span)
}

/// How one source's problems are told: each located where the task names that mesh.
struct SourceErrors {
    span: Span,
}

impl SourceErrors {
    fn fail(&self, code: &'static str, message: String, help: &str) -> Diagnostic {
        Diagnostic::new(code, self.span, message)
            .label("this mesh")
            .help(help.to_owned())
    }
}

/// A source mesh registered to the view: the mesh as its source gives it (cleaned), and the
/// similarity that places it on the view's cloud.
struct Registered {
    /// The source's name in the report (`generated`, `nearest_in_library:<name>`, …).
    source: String,
    mesh: TriMesh,
    input_report: Option<MeshReportJson>,
    runner_up_gap: Option<f64>,
    world_from_mesh: Similarity,
}

/// The registered mesh made metric and put in its object frame.
struct Placed {
    /// Metres, centred on its bounding box, axes of the fit.
    metric: TriMesh,
    world_from_object: Pose,
    mesh_in_world: TriMesh,
}

/// Fits one mesh source to the view, in named stages: the generator (for `generate: true`), the
/// cache key and lookup, registration (ICP, Poisson or retrieval), the object frame, the quality
/// gate, the convex decomposition, and the files.
#[allow(clippy::too_many_arguments)]
fn fit_source(
    mesh: &ObjectMesh,
    seen: &SeenView,
    view: &ViewConfig,
    plan: &Plan,
    input: &StageInput,
    view_key: &str,
    max_hulls: u32,
) -> Result<Fitted, Diagnostic> {
    let errors = SourceErrors {
        span: span_of_mesh(input.task, mesh),
    };
    let produced = produce(mesh, view, input, &errors)?;
    let key = cache_key(mesh, produced.as_deref(), plan, input, view_key, max_hulls);
    let dir = input.out_dir.join("real2sim").join(&key[..16]);
    if let Some(hit) = read_cache(&dir, &key) {
        return Ok(hit);
    }
    let registered = register(mesh, produced.as_deref(), seen, view, plan, input, &errors)?;
    let placed = to_object_frame(&registered.mesh, &registered.world_from_mesh);
    let (fitness, rmse) = quality_gate(mesh, &placed.mesh_in_world, &seen.cloud, &errors)?;
    let hulls = convex_decomposition(&placed.metric, max_hulls).map_err(|e| {
        errors.fail(
            "compiler::decomposition_failed",
            format!("convex decomposition failed: {e}"),
            "repair the mesh (it must enclose a volume)",
        )
    })?;
    // The directory first: the plan's asset paths are made relative to it as it exists.
    std::fs::create_dir_all(&dir).map_err(|e| {
        errors.fail(
            "compiler::build_write",
            format!("cannot create {}: {e}", dir.display()),
            "check the output directory",
        )
    })?;
    let cached = CachedFit {
        stage_version: STAGE_VERSION,
        source: registered.source,
        assets: ObjectAssets {
            mesh: relative(input.out_dir, &dir.join("mesh.obj")),
            hulls: relative(input.out_dir, &dir.join("hulls.txt")),
            world_from_object: placed.world_from_object,
            scale: registered.world_from_mesh.scale,
            fitness,
            rmse,
            cache_key: key,
            links: Vec::new(),
        },
        runner_up_gap: registered.runner_up_gap,
        hulls: hulls.len(),
        triangles: placed.metric.triangles.len(),
        input_mesh: registered.input_report,
    };
    write_fit(&dir, &cached, &placed, &hulls, &seen.cloud, view, &errors)?;
    Ok(Fitted {
        metric: placed.metric,
        cached,
        dir,
        from_cache: false,
    })
}

/// Stage 1: the image-to-3D generator's mesh for `generate: true` (made, or taken from the
/// generator's own cache); nothing for the other sources.
fn produce(
    mesh: &ObjectMesh,
    view: &ViewConfig,
    input: &StageInput,
    errors: &SourceErrors,
) -> Result<Option<PathBuf>, Diagnostic> {
    if !matches!(mesh, ObjectMesh::ImageTo3d) {
        return Ok(None);
    }
    let found = input.generator.as_ref().map_err(|e| match e {
        GeneratorError::NotSet { .. } => Diagnostic::new(
            "compiler::generator_not_set",
            errors.span,
            format!("the task asks for a generated mesh (`generate: true`), but {e}"),
        )
        .label("generate the mesh")
        .help(format!(
            "set {GENERATOR_ENV_VAR}=PROGRAM (run as `PROGRAM RGB MASK OUTPUT.obj`) or add `image_to_3d` to the config file (docs/real2sim.md); or give `generated: PATH`"
        )),
        other => errors.fail(
            "compiler::generator_failed",
            other.to_string(),
            "fix the generator setting (docs/real2sim.md)",
        ),
    })?;
    let made = generate(
        found,
        &input.task_dir.join(&view.rgb),
        &input.task_dir.join(&view.mask),
        input.out_dir,
    )
    .map_err(|e| {
        errors.fail(
            "compiler::generator_failed",
            e.to_string(),
            "run the generator by hand on the view's RGB and mask to see what goes wrong",
        )
    })?;
    Ok(Some(made.mesh))
}

/// Stage 2: the cache key of a fit, the hash of everything it comes from: the stage's version
/// and hull budget, the source, the source's content (file, generator output or library) and
/// the view.
fn cache_key(
    mesh: &ObjectMesh,
    produced: Option<&Path>,
    plan: &Plan,
    input: &StageInput,
    view_key: &str,
    max_hulls: u32,
) -> String {
    let source_hash = match mesh {
        ObjectMesh::Generated { path } | ObjectMesh::Reference { path } => plan
            .inputs
            .iter()
            .find(|i| &i.path == path)
            .map(|i| i.blake3.clone())
            .unwrap_or_default(),
        ObjectMesh::ImageTo3d => produced
            .and_then(|p| std::fs::read(p).ok())
            .map(|bytes| blake3::hash(&bytes).to_hex().to_string())
            .unwrap_or_default(),
        ObjectMesh::PoissonFromView => "poisson".to_owned(),
        ObjectMesh::NearestInLibrary { library } => format!(
            "library:{library}:{}",
            library_hash(&input.task_dir.join(library))
        ),
    };
    let mut hasher = blake3::Hasher::new();
    hasher.update(format!("zerobot real2sim v{STAGE_VERSION} hulls {max_hulls}\n").as_bytes());
    hasher.update(serde_json::to_string(mesh).unwrap_or_default().as_bytes());
    hasher.update(source_hash.as_bytes());
    hasher.update(view_key.as_bytes());
    hasher.finalize().to_hex().to_string()
}

/// Stage 3: the source registered to the view's cloud.
fn register(
    mesh: &ObjectMesh,
    produced: Option<&Path>,
    seen: &SeenView,
    view: &ViewConfig,
    plan: &Plan,
    input: &StageInput,
    errors: &SourceErrors,
) -> Result<Registered, Diagnostic> {
    let camera = view.world_from_camera.position;
    let options = AlignOptions {
        inlier_distance: INLIER_DISTANCE,
        ..AlignOptions::default()
    };
    match mesh {
        ObjectMesh::Generated { path } | ObjectMesh::Reference { path } => {
            let source = if matches!(mesh, ObjectMesh::Reference { .. }) {
                "reference"
            } else {
                "generated"
            };
            let disk = input.task_dir.join(path);
            register_file(source, &disk, path, seen, camera, &options, errors)
        }
        ObjectMesh::ImageTo3d => {
            let made = produced.map(Path::to_path_buf).unwrap_or_default();
            let name = made.display().to_string();
            register_file("generated", &made, &name, seen, camera, &options, errors)
        }
        ObjectMesh::PoissonFromView => reconstruct_from_view(&seen.cloud, errors),
        ObjectMesh::NearestInLibrary { library } => {
            retrieve_from_library(library, seen, camera, &options, plan, input, errors)
        }
    }
}

/// A mesh file (given, or the generator's) read, cleaned and aligned to the view by ICP.
fn register_file(
    source: &str,
    disk: &Path,
    path: &str,
    seen: &SeenView,
    camera: [f64; 3],
    options: &AlignOptions,
    errors: &SourceErrors,
) -> Result<Registered, Diagnostic> {
    let raw = load_mesh(disk).map_err(|e| {
        errors.fail(
            "compiler::mesh_decode",
            format!("`{path}`: {e}"),
            "re-export the mesh",
        )
    })?;
    let (clean, report) = prepare_mesh(&raw);
    let fit =
        align_in_view(&clean, &seen.cloud, camera, seen.depth.as_ref(), options).map_err(|e| {
            errors.fail(
                "compiler::alignment_failed",
                format!("the mesh `{path}` could not be aligned to the view: {e}"),
                "check that the mesh is of the object the mask selects",
            )
        })?;
    Ok(Registered {
        source: source.to_owned(),
        mesh: clean,
        input_report: Some(report),
        runner_up_gap: Some(fit.runner_up_gap),
        world_from_mesh: fit.world_from_mesh,
    })
}

/// ZeroBot without the prior (zb_noprior): a Poisson surface closed over the view's own cloud,
/// already in the world frame.
fn reconstruct_from_view(
    cloud: &PointCloud,
    errors: &SourceErrors,
) -> Result<Registered, Diagnostic> {
    let surface = poisson_mesh(cloud, &PoissonOptions::default()).map_err(|e| {
        errors.fail(
            "compiler::poisson_failed",
            format!("zb_noprior: Poisson reconstruction of the view's cloud failed: {e}"),
            "the view's cloud is too small or too flat to close into a surface",
        )
    })?;
    Ok(Registered {
        source: "poisson_from_view".to_owned(),
        mesh: surface,
        input_report: None,
        runner_up_gap: None,
        world_from_mesh: Similarity::identity(),
    })
}

/// ACDC-NN: retrieval then registration. The library's meshes nearest the view by shape (the
/// task's own object never among them) are each fitted, and the one that explains the view best
/// is kept (a lone nearest mesh that cannot fit the view, e.g. a tray for a bowl, would fail the
/// fitness gate).
fn retrieve_from_library(
    library: &str,
    seen: &SeenView,
    camera: [f64; 3],
    options: &AlignOptions,
    plan: &Plan,
    input: &StageInput,
    errors: &SourceErrors,
) -> Result<Registered, Diagnostic> {
    let cloud = &seen.cloud;
    let meshes = load_library(&input.task_dir.join(library)).map_err(|e| {
        errors.fail("compiler::library_unreadable", format!("acdc_nn: the mesh library `{library}`: {e}"), "build the library (`python3 scripts/library_from_packages.py`) or point the task at one")
    })?;
    let own: Vec<TriMesh> = plan
        .inputs
        .iter()
        .filter(|i| i.role == "object.mesh.reference" || i.role == "object.mesh.generated")
        .filter_map(|i| load_mesh(&input.task_dir.join(&i.path)).ok())
        .collect();
    let meshes: Vec<_> = meshes
        .into_iter()
        .filter(|m| !own.iter().any(|o| same_object(o, &m.mesh)))
        .collect();
    let ranking = rank_by_similarity(cloud, camera, &meshes);
    if ranking.is_empty() {
        return Err(errors.fail(
            "compiler::library_unreadable",
            format!(
                "acdc_nn: the mesh library `{library}` holds no mesh but the task's own object"
            ),
            "add meshes of other objects to the library",
        ));
    }
    let cloud_diagonal = points_diagonal(&cloud.points);
    let mut fits = Vec::new();
    let mut last_error = None;
    for (index, _) in ranking.iter().take(RETRIEVAL_CANDIDATES) {
        let Some(candidate) = meshes.get(*index) else {
            continue;
        };
        let (clean, report) = prepare_mesh(&candidate.mesh);
        match align_in_view(&clean, cloud, camera, seen.depth.as_ref(), options) {
            Ok(fit) => {
                // A fit far larger than anything the view shows (a small disc blown up under
                // the table to take the bowl's cloud) ranks last.
                let fitted = fit.world_from_mesh.scale * points_diagonal(&clean.vertices);
                let plausible = fitted <= MAX_RETRIEVED_SIZE_RATIO * cloud_diagonal;
                let key =
                    fit.fitness - fit.free_space_violation - if plausible { 0.0 } else { 1.0 };
                fits.push((key, candidate, clean, report, fit));
            }
            Err(e) => last_error = Some((candidate.name.clone(), e)),
        }
    }
    // The highest key, then the lowest rmse; the nearer candidate on a tie.
    let best_fit = fits.into_iter().reduce(|a, b| {
        if b.0 > a.0 || (b.0 == a.0 && b.4.rmse < a.4.rmse) {
            b
        } else {
            a
        }
    });
    let Some((_, best, clean, report, fit)) = best_fit else {
        let why = last_error
            .map(|(name, e)| format!(" (`{name}`: {e})"))
            .unwrap_or_default();
        return Err(errors.fail(
            "compiler::alignment_failed",
            format!("acdc_nn: no retrieved library mesh could be aligned{why}"),
            "check the library",
        ));
    };
    Ok(Registered {
        source: format!("nearest_in_library:{}", best.name),
        mesh: clean,
        input_report: Some(report),
        runner_up_gap: Some(fit.runner_up_gap),
        world_from_mesh: fit.world_from_mesh,
    })
}

/// Stage 4: the metric mesh in the object frame (scaled, centred on its bounding box, axes of
/// the fit) and the object's initial pose.
fn to_object_frame(mesh: &TriMesh, world_from_mesh: &Similarity) -> Placed {
    let scaled: Vec<[f64; 3]> = mesh
        .vertices
        .iter()
        .map(|v| v.map(|c| c * world_from_mesh.scale))
        .collect();
    let (min, max) = points_bbox(&scaled);
    let centre = [0, 1, 2].map(|i| 0.5 * (min[i] + max[i]));
    let metric = TriMesh {
        vertices: scaled
            .iter()
            .map(|v| [v[0] - centre[0], v[1] - centre[1], v[2] - centre[2]])
            .collect(),
        triangles: mesh.triangles.clone(),
    };
    // world = R·(s·v) + t = R·(v_object + c) + t, so world_from_object = (R, t + R·c).
    let rigid = Similarity {
        scale: 1.0,
        ..*world_from_mesh
    };
    let world_from_object_sim = rigid.compose(&Similarity {
        scale: 1.0,
        rotation: nalgebra::UnitQuaternion::identity(),
        translation: nalgebra::Vector3::from(centre),
    });
    let world_from_object = Pose {
        position: [
            world_from_object_sim.translation.x,
            world_from_object_sim.translation.y,
            world_from_object_sim.translation.z,
        ]
        .map(clean_zero),
        quat_wxyz: wxyz(&world_from_object_sim.rotation),
    };
    let mesh_in_world = world_mesh(&metric, &world_from_object);
    Placed {
        metric,
        world_from_object,
        mesh_in_world,
    }
}

/// Stage 5: how much of the view's cloud the placed mesh explains, `(fitness, rmse)`; too little
/// fails the fit. The Poisson surface is built from the cloud itself, and a retrieved mesh is
/// the nearest the library holds (a library with no bowl gives a bowl a poor fit): how well
/// either explains the cloud is its quality as a baseline, reported, not a failed alignment.
fn quality_gate(
    mesh: &ObjectMesh,
    mesh_in_world: &TriMesh,
    cloud: &PointCloud,
    errors: &SourceErrors,
) -> Result<(f64, f64), Diagnostic> {
    let (fitness, rmse) = fit_quality(mesh_in_world, cloud, INLIER_DISTANCE);
    let baseline = matches!(
        mesh,
        ObjectMesh::PoissonFromView | ObjectMesh::NearestInLibrary { .. }
    );
    if fitness < MIN_FITNESS && !baseline {
        return Err(errors.fail(
            "compiler::alignment_failed",
            format!(
                "the fitted mesh explains only {:.0}% of the view's points (at least {:.0}% needed)",
                fitness * 100.0,
                MIN_FITNESS * 100.0
            ),
            "the mesh does not match the object in the view: check the mesh, the mask and the camera pose",
        ));
    }
    Ok((fitness, rmse))
}

/// Stage 7: the fit's files into its (existing) directory, each written atomically, `fit.json` last (its presence with the
/// right key is what makes the directory a cache hit): the metric mesh, its hulls and the
/// report picture of the fit over the view.
fn write_fit(
    dir: &Path,
    cached: &CachedFit,
    placed: &Placed,
    hulls: &[ConvexHull],
    cloud: &PointCloud,
    view: &ViewConfig,
    errors: &SourceErrors,
) -> Result<(), Diagnostic> {
    let write_error = |e: std::io::Error| {
        errors.fail(
            "compiler::build_write",
            format!("cannot write into {}: {e}", dir.display()),
            "check the output directory",
        )
    };
    write_atomic(
        &dir.join("mesh.obj"),
        obj_text(
            &placed.metric,
            &cached.source,
            "object frame at the bounding-box centre",
        )
        .as_bytes(),
    )
    .map_err(write_error)?;
    write_hulls(&dir.join("hulls.txt"), hulls).map_err(write_error)?;
    let picture = render_report(
        &placed.mesh_in_world,
        cloud,
        &view.intrinsics,
        &view.world_from_camera,
    );
    let mut png = Vec::new();
    picture
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| write_error(std::io::Error::other(e.to_string())))?;
    write_atomic(&dir.join("report.png"), &png).map_err(write_error)?;
    let json = serde_json::to_string_pretty(cached).unwrap_or_default();
    write_atomic(&dir.join("fit.json"), json.as_bytes()).map_err(write_error)
}

fn read_cache(dir: &Path, key: &str) -> Option<Fitted> {
    let text = std::fs::read_to_string(dir.join("fit.json")).ok()?;
    let cached: CachedFit = serde_json::from_str(&text).ok()?;
    if cached.stage_version != STAGE_VERSION || cached.assets.cache_key != key {
        return None;
    }
    // A damaged or foreign hull file is rebuilt, not handed to the simulator.
    super::decompose::read_hulls(&dir.join("hulls.txt")).ok()?;
    let metric = load_mesh(&dir.join("mesh.obj")).ok()?;
    Some(Fitted {
        metric,
        cached,
        dir: dir.to_path_buf(),
        from_cache: true,
    })
}

fn library_hash(dir: &Path) -> String {
    let mut hasher = blake3::Hasher::new();
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    names.sort();
    for path in names {
        if let Ok(bytes) = std::fs::read(&path) {
            hasher.update(
                path.file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default()
                    .as_bytes(),
            );
            hasher.update(blake3::hash(&bytes).as_bytes());
        }
    }
    hasher.finalize().to_hex().to_string()
}

/// The mesh placed in the world by a rigid pose.
pub fn world_mesh(mesh: &TriMesh, world_from_object: &Pose) -> TriMesh {
    let pose = Similarity {
        scale: 1.0,
        rotation: crate::math::quaternion_from_wxyz(world_from_object.quat_wxyz),
        translation: nalgebra::Vector3::from(world_from_object.position),
    };
    TriMesh {
        vertices: mesh.vertices.iter().map(|v| pose.apply(*v)).collect(),
        triangles: mesh.triangles.clone(),
    }
}

fn obj_text(mesh: &TriMesh, source: &str, frame: &str) -> String {
    let mut text = format!("# zerobot real2sim metric mesh ({source}), metres, {frame}\n");
    for v in &mesh.vertices {
        text.push_str(&format!("v {:.6} {:.6} {:.6}\n", v[0], v[1], v[2]));
    }
    for t in &mesh.triangles {
        text.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    text
}

use zerobot_plan::files::write_atomic;

fn relative(from_dir: &Path, path: &Path) -> String {
    match (
        from_dir.canonicalize(),
        path.parent().and_then(|p| p.canonicalize().ok()),
    ) {
        (Ok(from), Some(parent)) => {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let dir = crate::files::relative_path(&from, &parent);
            if dir == "." {
                name
            } else {
                format!("{dir}/{name}")
            }
        }
        _ => path.display().to_string(),
    }
}
