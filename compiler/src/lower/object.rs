//! `object:` — the view (camera, images) and the meshes.

use zerobot_spec::object::{CameraSpec, ObjectSpec, ViewSpec};
use zerobot_spec::{Diagnostic, Sp};

use super::pose::pose;
use super::{Lowerer, check_name};
use crate::defaults;
use crate::inputs::image::{ImageError, load_depth, load_mask, load_rgb};
use crate::inputs::mesh::{MeshError, load_mesh};
use crate::math::{clean_zero, look_at, wxyz};
use crate::plan::{Intrinsics, ObjectMesh, Pose, ViewConfig};

/// The object's checked parts.
pub(crate) struct LoweredObject {
    pub name: String,
    pub view: Option<ViewConfig>,
    pub generated: Option<ObjectMesh>,
    pub reference: Option<String>,
    pub mass: f64,
    pub friction: f64,
    pub restitution: f64,
}

pub(crate) fn lower_object(lowerer: &mut Lowerer, object: &ObjectSpec) -> LoweredObject {
    check_name(lowerer, "the object name", &object.name);
    let view = object
        .view
        .as_ref()
        .and_then(|view| lower_view(lowerer, view));
    let mesh_span = object.mesh.generated_span().unwrap_or(object.name.span);
    if object.view.is_none() {
        lowerer.report(
            Diagnostic::new(
                "compiler::view_required",
                mesh_span,
                "the generated mesh's scale and frame are unknown, and the task has no `object.view` to recover them from",
            )
            .label("scale and pose unknown")
            .help("add `object.view` (RGB, 16-bit depth, mask, camera): real2sim aligns the mesh to the view's depth cloud"),
        );
    }
    let generate = object.mesh.generate.as_ref().filter(|g| g.value);
    let generated = match (&object.mesh.generated, generate) {
        (Some(path), None) => mesh_file(lowerer, "object.mesh.generated", path)
            .map(|path| ObjectMesh::Generated { path }),
        (None, Some(_)) => Some(ObjectMesh::ImageTo3d),
        (Some(path), Some(generate)) => {
            lowerer.report(
                Diagnostic::new(
                    "compiler::mesh_source_conflict",
                    generate.span,
                    format!(
                        "`object.mesh` gives both a generated mesh (`{}`) and `generate: true`",
                        path.value
                    ),
                )
                .label("generate the mesh")
                .related(path.span, "or use this one")
                .help("keep one: `generated: PATH` for a mesh made beforehand, or `generate: true` to run the image-to-3D generator"),
            );
            None
        }
        (None, None) => {
            lowerer.report(
                Diagnostic::new(
                    "compiler::mesh_source_missing",
                    object.name.span,
                    "the object has no generated mesh: `object.mesh` needs `generated: PATH` or `generate: true`",
                )
                .label("this object")
                .help("give the mesh an image-to-3D model made from the view (`generated: PATH`), or `generate: true` to run your generator (docs/real2sim.md)"),
            );
            None
        }
    };
    let reference = object
        .mesh
        .reference
        .as_ref()
        .and_then(|path| mesh_file(lowerer, "object.mesh.reference", path));
    let physics = object.physics.as_ref();
    LoweredObject {
        name: object.name.value.clone(),
        view,
        generated,
        reference,
        mass: physics.map_or(defaults::OBJECT_MASS, |p| {
            Lowerer::or(&p.mass, defaults::OBJECT_MASS)
        }),
        friction: physics.map_or(defaults::FRICTION, |p| {
            Lowerer::or(&p.friction, defaults::FRICTION)
        }),
        restitution: physics.map_or(defaults::RESTITUTION, |p| {
            Lowerer::or(&p.restitution, defaults::RESTITUTION)
        }),
    }
}

/// Resolves, decodes and checks a mesh file; returns its path as written.
pub(crate) fn mesh_file(lowerer: &mut Lowerer, role: &str, path: &Sp<String>) -> Option<String> {
    let file = lowerer.file(role, path)?;
    match load_mesh(&file.disk) {
        Ok(_) => Some(file.written),
        Err(error) => {
            let (code, help) = mesh_error_code(&error);
            lowerer.report(
                Diagnostic::new(
                    code,
                    path.span,
                    format!("`{role}` (`{}`): {error}", file.written),
                )
                .label("this mesh")
                .help(help),
            );
            None
        }
    }
}

fn mesh_error_code(error: &MeshError) -> (&'static str, &'static str) {
    match error {
        MeshError::Io { .. } => (
            "compiler::file_unreadable",
            "check that the file exists and can be read",
        ),
        MeshError::TooLarge { .. } | MeshError::TooManyTriangles { .. } => (
            "compiler::mesh_too_large",
            "decimate the mesh (e.g. to under 100k triangles) before using it in simulation",
        ),
        MeshError::UnsupportedExtension { .. } => (
            "compiler::mesh_format",
            "meshes must be OBJ, STL, PLY or GLB (by file extension)",
        ),
        MeshError::GltfExternalBuffer { .. } => (
            "compiler::mesh_format",
            "export the glTF as a single binary .glb file",
        ),
        MeshError::Decode { .. } => (
            "compiler::mesh_decode",
            "re-export the mesh; the file is damaged or not the format its extension says",
        ),
        MeshError::NoTriangles => (
            "compiler::mesh_no_triangles",
            "export the mesh with its faces (a point cloud is not a mesh)",
        ),
        MeshError::NonFiniteVertex { .. } => (
            "compiler::mesh_non_finite",
            "the exporter wrote NaN or infinite coordinates; re-export or repair the mesh",
        ),
        MeshError::IndexOutOfRange { .. } => (
            "compiler::mesh_bad_index",
            "the faces refer to vertices that do not exist; re-export the mesh",
        ),
    }
}

fn lower_view(lowerer: &mut Lowerer, view: &ViewSpec) -> Option<ViewConfig> {
    let intrinsics_spec = &view.camera.intrinsics;
    let intrinsics = Intrinsics {
        fx: intrinsics_spec.fx.value,
        fy: intrinsics_spec.fy.value,
        cx: intrinsics_spec.cx.value,
        cy: intrinsics_spec.cy.value,
        width: intrinsics_spec.width.value,
        height: intrinsics_spec.height.value,
    };
    let world_from_camera = camera_pose(lowerer, &view.camera);
    let expected = (intrinsics.width, intrinsics.height);

    let rgb = lowerer.file("object.view.rgb", &view.rgb);
    if let Some(file) = &rgb {
        match load_rgb(&file.disk) {
            Ok(info) => check_size(
                lowerer,
                "object.view.rgb",
                &view.rgb,
                (info.width, info.height),
                intrinsics_spec,
            ),
            Err(error) => report_image(lowerer, "object.view.rgb", &view.rgb, &error),
        }
    }
    let depth_file = lowerer.file("object.view.depth", &view.depth);
    let depth = depth_file
        .as_ref()
        .and_then(|file| match load_depth(&file.disk) {
            Ok(depth) => {
                check_size(
                    lowerer,
                    "object.view.depth",
                    &view.depth,
                    (depth.width, depth.height),
                    intrinsics_spec,
                );
                Some(depth)
            }
            Err(error) => {
                report_image(lowerer, "object.view.depth", &view.depth, &error);
                None
            }
        });
    let mask_file = lowerer.file("object.view.mask", &view.mask);
    let mask = mask_file
        .as_ref()
        .and_then(|file| match load_mask(&file.disk) {
            Ok(mask) => {
                check_size(
                    lowerer,
                    "object.view.mask",
                    &view.mask,
                    (mask.width, mask.height),
                    intrinsics_spec,
                );
                Some(mask)
            }
            Err(error) => {
                report_image(lowerer, "object.view.mask", &view.mask, &error);
                None
            }
        });
    if let (Some(depth), Some(mask)) = (&depth, &mask) {
        let same_size = (depth.width, depth.height) == (mask.width, mask.height);
        let selected = mask.selected_count();
        let valid = depth
            .data
            .iter()
            .zip(&mask.data)
            .filter(|(d, m)| **m && **d > 0)
            .count();
        if same_size && (depth.width, depth.height) == expected && valid == 0 {
            let (message, help) = if selected == 0 {
                (
                    "`object.view.mask` selects no pixel: the mask is empty".to_owned(),
                    "the mask must mark the object's pixels (nonzero); check that the right file is named",
                )
            } else {
                (
                    format!(
                        "`object.view.mask` selects {selected} pixels, but none has a valid depth (all are 0)"
                    ),
                    "the object must be seen by the depth camera: check that mask and depth come from the same view",
                )
            };
            lowerer.report(
                Diagnostic::new("compiler::mask_no_depth", view.mask.span, message)
                    .label("no valid depth under this mask")
                    .help(help),
            );
        }
    }
    Some(ViewConfig {
        rgb: rgb?.written,
        depth: depth_file?.written,
        mask: mask_file?.written,
        depth_scale: Lowerer::or(&view.depth_scale, defaults::DEPTH_SCALE),
        intrinsics,
        world_from_camera: world_from_camera?,
    })
}

fn camera_pose(lowerer: &mut Lowerer, camera: &Sp<CameraSpec>) -> Option<Pose> {
    match (&camera.world_from_camera, &camera.look_at) {
        (Some(world_from_camera), None) => pose(
            lowerer,
            "`object.view.camera.world_from_camera`",
            world_from_camera,
        ),
        (None, Some(look)) => {
            let up = look.up.as_ref().map_or([0.0, 0.0, 1.0], |u| u.value);
            match look_at(look.eye.value, look.target.value, up) {
                Some(rotation) => Some(Pose {
                    position: look.eye.value.map(clean_zero),
                    quat_wxyz: wxyz(&rotation),
                }),
                None => {
                    lowerer.report(
                        Diagnostic::new(
                            "compiler::look_at_degenerate",
                            look.target.span,
                            "`object.view.camera.look_at` has no view direction: the target is on the eye, or the camera looks along `up`",
                        )
                        .label("degenerate view direction")
                        .help("put the target away from the eye, and give an `up` that is not parallel to the view direction"),
                    );
                    None
                }
            }
        }
        (Some(_), Some(look)) => {
            lowerer.report(
                Diagnostic::new(
                    "compiler::camera_pose_conflict",
                    look.eye.span,
                    "`object.view.camera` gives both `world_from_camera` and `look_at`",
                )
                .label("second camera pose")
                .help("keep one of the two"),
            );
            None
        }
        (None, None) => {
            lowerer.report(
                Diagnostic::new(
                    "compiler::camera_pose_missing",
                    camera.span,
                    "`object.view.camera` has no pose",
                )
                .label("camera without a pose")
                .help("add `world_from_camera: {position: [x, y, z], quat_wxyz: [w, x, y, z]}` or `look_at: {eye: [...], target: [...]}`"),
            );
            None
        }
    }
}

fn check_size(
    lowerer: &mut Lowerer,
    role: &str,
    path: &Sp<String>,
    (width, height): (u32, u32),
    intrinsics: &zerobot_spec::object::IntrinsicsSpec,
) {
    let (expected_width, expected_height) = (intrinsics.width.value, intrinsics.height.value);
    if (width, height) != (expected_width, expected_height) {
        lowerer.report(
            Diagnostic::new(
                "compiler::image_size_mismatch",
                path.span,
                format!(
                    "`{role}` is {width}×{height} pixels, but the camera intrinsics say {expected_width}×{expected_height}"
                ),
            )
            .label(format!("{width}×{height} image"))
            .related(intrinsics.width.span, format!("intrinsics width {expected_width}"))
            .help("the RGB, depth and mask images must all have the camera's width and height; fix the intrinsics or the images"),
        );
    }
}

fn report_image(lowerer: &mut Lowerer, role: &str, path: &Sp<String>, error: &ImageError) {
    let (code, help) = match error {
        ImageError::Io { .. } => (
            "compiler::file_unreadable",
            "check that the file exists and can be read",
        ),
        ImageError::TooLarge { .. } | ImageError::DimensionsTooLarge { .. } => (
            "compiler::image_too_large",
            "views are camera images; 320×240 to 1280×720 is typical",
        ),
        ImageError::Decode { .. } => (
            "compiler::image_decode",
            "images must be PNG files; re-export this one",
        ),
        ImageError::DepthNot16Bit { .. } => (
            "compiler::depth_not_16bit",
            "save depth as a single-channel 16-bit PNG (millimetres, or set `depth_scale`)",
        ),
    };
    lowerer.report(
        Diagnostic::new(code, path.span, format!("`{role}`: {error}"))
            .label("this image")
            .help(help),
    );
}
