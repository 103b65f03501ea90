//! Error snapshots: each bad input next to the exact diagnostic zerobot prints for it.
//!
//! Every case starts from a valid task (the slide_bowl task over a copy of its assets in a
//! temporary library) and breaks one thing, or writes a whole file of its own. The snapshot's
//! description is the input; its body is the rendered report (no colour).

use std::path::{Path, PathBuf};

use zerobot_compiler::{CompileError, CompileOptions, compile_file};

const VALID: &str = r#"# yaml-language-server: $schema=../schema/task.schema.json
version: 1
name: slide_bowl
object:
  name: bowl
  view:
    rgb: assets/view/rgb.png
    depth: assets/view/depth.png
    mask: assets/view/mask.png
    camera:
      intrinsics: {fx: 280, fy: 280, cx: 159.5, cy: 119.5, width: 320, height: 240}
      look_at: {eye: [0.20, 0.0, 0.38], target: [0.55, 0.0, 0.03]}
  mesh:
    generated: assets/bowl/generated.obj
    reference: assets/bowl/reference.obj
scene:
  background:
    - name: table
      box: {size: [1.2, 1.0, 0.04]}
      pose: {position: [0.5, 0.0, -0.02]}
goal:
  relative_pose: {position: [-0.15, 0.0, 0.0]}
  success:
    position_tolerance: 0.03
stages:
  - name: push
    contacts: [push]
    policy_steps: 20
baselines: [zb_noprior, oracle_mesh]
"#;

/// A temporary task library: the slide_bowl view and meshes, the microwave URDF, and a few
/// broken files.
struct Library {
    dir: tempfile::TempDir,
}

impl Library {
    fn new() -> Self {
        let dir = tempfile::TempDir::new().expect("temp dir");
        let root = dir.path().join("lib");
        let tasks = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/assets");
        let copy = |from: &str, to: &str| {
            let target = root.join(to);
            std::fs::create_dir_all(target.parent().unwrap()).unwrap();
            std::fs::copy(tasks.join(from), target).unwrap();
        };
        for file in ["rgb.png", "depth.png", "mask.png"] {
            copy(
                &format!("slide_bowl/view/{file}"),
                &format!("assets/view/{file}"),
            );
        }
        for file in ["generated.obj", "reference.obj"] {
            copy(
                &format!("objects/bowl/{file}"),
                &format!("assets/bowl/{file}"),
            );
        }
        for file in ["microwave.urdf", "body.obj", "door.obj"] {
            copy(
                &format!("objects/microwave/{file}"),
                &format!("assets/microwave/{file}"),
            );
        }
        copy("robots/franka_hand.urdf", "assets/franka_hand.urdf");
        let write = |to: &str, bytes: &[u8]| std::fs::write(root.join(to), bytes).unwrap();
        write(
            "assets/garbage.ply",
            b"ply\nformat binary_little_endian 1.0\nelement vertex 99\nend_header\n\x01\x02",
        );
        write("assets/points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n");
        write("assets/nan.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
        write("assets/mesh.fbx", b"not supported");
        write(
            "assets/broken.urdf",
            b"<robot name=\"x\"><link name=\"a\"></robot>",
        );
        write("assets/not_a_png.png", b"this is text, not a PNG");
        let empty_mask = image::GrayImage::new(320, 240);
        empty_mask.save(root.join("assets/empty_mask.png")).unwrap();
        let small = image::GrayImage::new(160, 120);
        small.save(root.join("assets/small_mask.png")).unwrap();
        std::fs::write(
            dir.path().join("outside.obj"),
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        )
        .unwrap();
        Self { dir }
    }

    fn root(&self) -> PathBuf {
        self.dir.path().join("lib")
    }

    /// Compiles `text` as `lib/task.yaml` and renders what zerobot reports.
    fn report(&self, text: &str) -> String {
        let path = self.root().join("task.yaml");
        std::fs::write(&path, text).unwrap();
        let options = CompileOptions {
            root: Some(self.root()),
            ..CompileOptions::default()
        };
        let rendered = match compile_file(&path, &options) {
            Ok(_) => "compiled without problems".to_owned(),
            Err(CompileError::Invalid { text, diagnostics }) => {
                zerobot::report::render_text("task.yaml", &text, &diagnostics, false)
            }
            Err(other) => format!("error: {other}"),
        };
        let root = self.root().canonicalize().unwrap();
        rendered.replace(&root.display().to_string(), "[LIB]")
    }
}

fn edit(from: &str, to: &str) -> String {
    assert!(VALID.contains(from), "the base task has no `{from}`");
    VALID.replacen(from, to, 1)
}

macro_rules! case {
    ($name:ident, $input:expr) => {
        #[test]
        fn $name() {
            let library = Library::new();
            let input: String = $input;
            let report = library.report(&input);
            insta::with_settings!({ description => input.clone(), omit_expression => true }, {
                insta::assert_snapshot!(report);
            });
        }
    };
}

#[test]
fn the_base_task_is_valid() {
    assert_eq!(Library::new().report(VALID), "compiled without problems");
}

// The file as a whole.
case!(yaml_syntax_unclosed_bracket, edit("[push]", "[push"));
// A tab in the indentation is located at the tab, wherever the parser gave up.
case!(tab_before_a_key, edit("  name: bowl", "\tname: bowl"));
case!(
    tab_before_a_top_level_key,
    edit("version: 1", "\tversion: 1")
);
case!(
    tab_after_spaces,
    edit(
        "    mask: assets/view/mask.png",
        "  \t  mask: assets/view/mask.png"
    )
);
case!(
    tab_after_a_plain_scalar_line,
    edit("    reference: assets", "\treference: assets")
);
case!(empty_file, String::new());
case!(binary_garbage, "version: 1\0\u{1}\u{2}binary".to_owned());
case!(multiple_documents, format!("{VALID}---\nversion: 1\n"));
case!(
    resource_limit_deep_nesting,
    format!("version: {}", "[".repeat(300))
);
case!(not_a_mapping, "- version: 1\n- name: x\n".to_owned());
// Structure, from the schema: all problems of a file at once.
case!(unknown_key_with_suggestion, edit("  success:", "  sucess:"));
case!(
    missing_required_key,
    edit(
        "goal:\n  relative_pose: {position: [-0.15, 0.0, 0.0]}\n  success:\n    position_tolerance: 0.03\n",
        ""
    )
);
case!(wrong_type_string_for_number, edit("fx: 280", "fx: \"280\""));
case!(
    wrong_type_fraction_for_count,
    edit("policy_steps: 20", "policy_steps: 2.5")
);
case!(
    duplicate_key,
    edit(
        "    position_tolerance: 0.03\n",
        "    position_tolerance: 0.03\n    position_tolerance: 0.05\n"
    )
);
case!(unknown_contact_type, edit("[push]", "[psuh]"));
case!(
    unknown_baseline,
    edit("[zb_noprior, oracle_mesh]", "[zb_noprior, oracle]")
);
case!(
    negative_mass,
    edit("  mesh:\n", "  physics: {mass: -0.2}\n  mesh:\n")
);
case!(
    zero_tolerance,
    edit("position_tolerance: 0.03", "position_tolerance: 0")
);
case!(
    position_with_two_numbers,
    edit("[-0.15, 0.0, 0.0]", "[-0.15, 0.0]")
);
case!(nan_number, edit("cx: 159.5", "cx: .nan"));
case!(
    many_problems_at_once,
    edit("  success:", "  sucess:")
        .replace("fx: 280", "fx: -1")
        .replace("[push]", "[pull]")
);
// Meaning, from the compiler.
case!(unsupported_version, edit("version: 1", "version: 2"));
case!(invalid_name, edit("name: slide_bowl", "name: Slide-Bowl"));
case!(
    zero_quaternion,
    edit(
        "{position: [-0.15, 0.0, 0.0]}",
        "{position: [-0.15, 0.0, 0.0], quat_wxyz: [0, 0, 0, 0]}"
    )
);
case!(
    non_unit_quaternion,
    edit(
        "{position: [-0.15, 0.0, 0.0]}",
        "{position: [-0.15, 0.0, 0.0], quat_wxyz: [1, 0, 0, 1]}"
    )
);
case!(
    two_rotations,
    edit(
        "{position: [-0.15, 0.0, 0.0]}",
        "{position: [-0.15, 0.0, 0.0], quat_wxyz: [1, 0, 0, 0], rpy_deg: [0, 0, 90]}"
    )
);
case!(
    camera_without_pose,
    edit(
        "      look_at: {eye: [0.20, 0.0, 0.38], target: [0.55, 0.0, 0.03]}\n",
        ""
    )
);
case!(
    degenerate_look_at,
    edit("target: [0.55, 0.0, 0.03]", "target: [0.20, 0.0, 0.38]")
);
case!(
    missing_mesh_file,
    edit("assets/bowl/generated.obj", "assets/bowl/generatd.obj")
);
case!(
    undecodable_mesh,
    edit("assets/bowl/generated.obj", "assets/garbage.ply")
);
case!(
    mesh_without_triangles,
    edit("assets/bowl/generated.obj", "assets/points.obj")
);
case!(
    mesh_with_nan_vertex,
    edit("assets/bowl/generated.obj", "assets/nan.obj")
);
case!(
    unsupported_mesh_format,
    edit("assets/bowl/generated.obj", "assets/mesh.fbx")
);
case!(
    path_outside_root,
    edit("assets/bowl/generated.obj", "../outside.obj")
);
case!(
    absolute_path,
    edit("assets/bowl/generated.obj", "/etc/hostname")
);
case!(
    image_size_disagrees_with_intrinsics,
    edit("width: 320", "width: 640")
);
case!(
    depth_not_16_bit,
    edit("depth: assets/view/depth.png", "depth: assets/view/rgb.png")
);
case!(
    undecodable_image,
    edit("rgb: assets/view/rgb.png", "rgb: assets/not_a_png.png")
);
case!(
    mask_selects_nothing,
    edit("mask: assets/view/mask.png", "mask: assets/empty_mask.png")
);
case!(
    mask_of_another_size,
    edit("mask: assets/view/mask.png", "mask: assets/small_mask.png")
);
case!(empty_stage, edit("contacts: [push]", "contacts: []"));
case!(
    no_stages,
    edit(
        "stages:\n  - name: push\n    contacts: [push]\n    policy_steps: 20\n",
        "stages: []\n"
    )
);
case!(
    duplicate_stage_names,
    edit(
        "    policy_steps: 20\n",
        "    policy_steps: 20\n  - name: push\n    contacts: [grasp]\n"
    )
);
case!(
    duplicate_contact_type,
    edit("contacts: [push]", "contacts: [push, push]")
);
case!(
    baseline_needs_reference_mesh,
    edit("    reference: assets/bowl/reference.obj\n", "")
);
case!(
    baseline_listed_twice,
    edit(
        "[zb_noprior, oracle_mesh]",
        "[zb_noprior, oracle_mesh, zb_noprior]"
    )
);
case!(
    no_success_criterion,
    edit("  success:\n    position_tolerance: 0.03", "  success: {}")
);
case!(
    joint_goal_without_articulation,
    edit("position_tolerance: 0.03", "joint_at_least_deg: 60")
);
case!(
    articulation_joint_missing,
    edit(
        "goal:",
        "articulation:\n  urdf: assets/microwave/microwave.urdf\n  joint: door_hinj\n  tracked_link: door\n  world_from_base: {position: [0.65, 0.0, 0.14]}\ngoal:"
    )
);
case!(
    articulation_link_missing,
    edit(
        "goal:",
        "articulation:\n  urdf: assets/microwave/microwave.urdf\n  joint: door_hinge\n  tracked_link: handle\n  world_from_base: {position: [0.65, 0.0, 0.14]}\ngoal:"
    )
);
case!(
    background_with_two_shapes,
    edit(
        "      box: {size: [1.2, 1.0, 0.04]}\n",
        "      box: {size: [1.2, 1.0, 0.04]}\n      cylinder: {radius: 0.1, height: 0.2}\n"
    )
);
case!(
    box_with_zero_size,
    edit("size: [1.2, 1.0, 0.04]", "size: [1.2, 0.0, 0.04]")
);
case!(
    control_rate_not_a_multiple,
    edit(
        "stages:",
        "sim: {physics_dt: 0.005, control_dt: 0.033}\nstages:"
    )
);
case!(
    inverted_yaw_range,
    edit("stages:", "randomize: {yaw_deg: [90, -90]}\nstages:")
);
case!(
    empty_seed_list,
    edit("stages:", "training: {seeds: []}\nstages:")
);
case!(
    undecodable_urdf,
    edit(
        "goal:",
        "articulation:\n  urdf: assets/broken.urdf\n  joint: door_hinge\n  tracked_link: door\n  world_from_base: {position: [0.65, 0.0, 0.14]}\ngoal:"
    )
);
case!(
    articulation_joint_is_fixed,
    edit(
        "goal:",
        "articulation:\n  urdf: assets/franka_hand.urdf\n  joint: tcp_joint\n  tracked_link: tcp\n  world_from_base: {position: [0.65, 0.0, 0.14]}\ngoal:"
    )
);
case!(joint_goal_in_the_wrong_unit, edit("goal:", "articulation:\n  urdf: assets/microwave/microwave.urdf\n  joint: door_hinge\n  tracked_link: door\n  world_from_base: {position: [0.65, 0.0, 0.14]}\n  geometry: urdf\ngoal:").replace("position_tolerance: 0.03", "joint_at_least_m: 0.2"));
// The given segmentation of the fitted mesh into links.
const ARTICULATION: &str = "articulation:\n  urdf: assets/microwave/microwave.urdf\n  joint: door_hinge\n  tracked_link: door\n  world_from_base: {position: [0.65, 0.0, 0.14]}\n";
case!(
    segmentation_missing_for_fitted_links,
    edit("goal:", &format!("{ARTICULATION}goal:"))
);
case!(
    segmentation_with_urdf_geometry,
    edit(
        "goal:",
        &format!(
            "{ARTICULATION}  geometry: urdf\n  segmentation:\n    - link: door\n      box: {{center: [-0.27, -0.04, 0], size: [0.08, 0.25, 0.27]}}\ngoal:"
        )
    )
);
case!(
    segmentation_of_the_root_an_unknown_link_and_a_flat_box,
    edit(
        "goal:",
        &format!(
            "{ARTICULATION}  segmentation:\n    - link: body\n      box: {{center: [0, 0, 0], size: [0.1, 0.1, 0.1]}}\n    - link: dor\n      box: {{center: [0, 0, 0], size: [0.1, 0.1, 0.1]}}\n    - link: door\n      box: {{center: [-0.27, -0.04, 0], size: [0.08, 0, 0.27]}}\ngoal:"
        )
    )
);
case!(
    gripper_urdf_missing,
    edit("goal:", "robot: {urdf: assets/gripper.urdf}\ngoal:")
);
case!(no_view_for_the_generated_mesh, edit("  view:\n    rgb: assets/view/rgb.png\n    depth: assets/view/depth.png\n    mask: assets/view/mask.png\n    camera:\n      intrinsics: {fx: 280, fy: 280, cx: 159.5, cy: 119.5, width: 320, height: 240}\n      look_at: {eye: [0.20, 0.0, 0.38], target: [0.55, 0.0, 0.03]}\n", "").replace("[zb_noprior, oracle_mesh]", "[oracle_mesh]"));
case!(
    no_generated_mesh_and_no_generate,
    edit("    generated: assets/bowl/generated.obj\n", "")
);
case!(
    generated_mesh_and_generate_both,
    edit(
        "    generated: assets/bowl/generated.obj\n",
        "    generated: assets/bowl/generated.obj\n    generate: true\n"
    )
);
case!(
    generate_true_compiles_without_a_mesh_file,
    edit(
        "    generated: assets/bowl/generated.obj\n",
        "    generate: true\n"
    )
);
