//! The real2sim stage through the binary: metric meshes, hulls and poses in the plan, the fit's
//! accuracy against the reference mesh, the cache, and bad views.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn zerobot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_zerobot"))
        .env(
            "ZEROBOT_BUILD_DIR",
            std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("build"),
        )
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("zerobot runs")
}

/// slide_bowl with the method and the oracle only (the Poisson baseline takes seconds: it has a
/// test of its own in the compiler crate).
fn bowl_task(dir: &Path, mask: &str) -> PathBuf {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/slide_bowl.yaml"),
    )
    .unwrap();
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/assets");
    let text = text
        .replace("assets/", &format!("{}/", assets.display()))
        .replace(&format!("{}/slide_bowl/view/mask.png", assets.display()), mask)
        .replace(
            "baselines: [zb_noprior, acdc_nn, oracle_mesh, nocontact, nocontact_rew, trajopt_rew, crl_octree, zerobot_dir]",
            "baselines: [oracle_mesh, nocontact]",
        );
    let path = dir.join("bowl.yaml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The `real2sim --json` line of the generated mesh's fit, after checking the run succeeded.
fn generated_fit(output: &Output) -> serde_json::Value {
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    json_lines(output)
        .into_iter()
        .find(|f| f["source"] == "generated")
        .expect("the generated mesh is fitted")
}

/// Rewrites the `generated:` line of the task at `task` to `line`.
fn replace_generated(task: &Path, line: &str) {
    let text = std::fs::read_to_string(task).unwrap();
    let generated_line = text
        .lines()
        .find(|l| l.trim_start().starts_with("generated:"))
        .unwrap()
        .to_owned();
    std::fs::write(task, text.replace(&generated_line, line)).unwrap();
}

fn json_lines(output: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

#[test]
fn real2sim_fits_the_generated_mesh_to_the_view_and_caches_it() {
    let dir = tempfile::TempDir::new().unwrap();
    let mask = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/assets/slide_bowl/view/mask.png");
    let task = bowl_task(dir.path(), mask.to_str().unwrap());
    let out = dir.path().join("build");
    let args = [
        "real2sim",
        task.to_str().unwrap(),
        "--allow-outside-root",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ];
    let first = zerobot(&args);
    assert_eq!(
        first.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let fits = json_lines(&first);
    let generated = fits
        .iter()
        .find(|f| f["source"] == "generated")
        .expect("the generated mesh is fitted");
    let reference = fits
        .iter()
        .find(|f| f["source"] == "reference")
        .expect("the reference mesh is fitted");
    assert_eq!(
        generated["variants"],
        serde_json::json!(["zerobot", "nocontact"])
    );
    // The reference is metric already: its recovered scale is 1.
    let reference_scale = reference["scale"].as_f64().unwrap();
    assert!(
        (reference_scale - 1.0).abs() < 0.03,
        "reference scale {reference_scale}"
    );
    // The generated mesh comes out the reference's size and shape.
    let size_error = generated["scale_error_rel"].as_f64().unwrap();
    assert!(size_error.abs() < 0.03, "size error {size_error}");
    let chamfer = generated["chamfer_m"].as_f64().unwrap();
    assert!(chamfer < 0.005, "chamfer {chamfer} m");
    assert!(generated["fitness"].as_f64().unwrap() > 0.95);
    // The bowl sits on the table at (0.55, 0, 0.03).
    let position = &generated["world_from_object"]["position"];
    let xyz: Vec<f64> = (0..3).map(|i| position[i].as_f64().unwrap()).collect();
    assert!(
        (xyz[0] - 0.55).abs() < 0.01 && xyz[1].abs() < 0.01 && (xyz[2] - 0.03).abs() < 0.01,
        "{xyz:?}"
    );
    assert!(fits.iter().all(|f| f["cached"] == false));

    // The plan names the assets, which exist, relative to the plan's directory.
    let plan_text = std::fs::read(out.join("plan.json")).unwrap();
    let plan: zerobot_compiler::Plan = serde_json::from_slice(&plan_text).unwrap();
    for variant in &plan.variants {
        let assets = variant
            .sim
            .object
            .assets
            .as_ref()
            .expect("every variant has assets");
        for path in [&assets.mesh, &assets.hulls] {
            assert!(Path::new(path).is_relative(), "{path} is not relative");
            assert!(out.join(path).is_file(), "{path}");
        }
        let hulls =
            zerobot_compiler::real2sim::decompose::read_hulls(&out.join(&assets.hulls)).unwrap();
        assert!(!hulls.is_empty() && hulls.len() <= 16);
    }

    // A second run hits the cache and writes the same plan.
    let second = zerobot(&args);
    assert_eq!(second.status.code(), Some(0));
    assert!(json_lines(&second).iter().all(|f| f["cached"] == true));
    assert_eq!(std::fs::read(out.join("plan.json")).unwrap(), plan_text);
}

#[test]
fn a_mask_over_no_object_is_a_located_error() {
    let dir = tempfile::TempDir::new().unwrap();
    // A mask that selects a few pixels of the table corner only.
    let mut mask = image::GrayImage::new(320, 240);
    for y in 230..240 {
        for x in 0..4 {
            mask.put_pixel(x, y, image::Luma([255]));
        }
    }
    let mask_path = dir.path().join("corner_mask.png");
    mask.save(&mask_path).unwrap();
    let task = bowl_task(dir.path(), mask_path.to_str().unwrap());
    let out = dir.path().join("build");
    let output = zerobot(&[
        "compile",
        task.to_str().unwrap(),
        "--allow-outside-root",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("compiler::view_cloud") || stderr.contains("compiler::alignment_failed"),
        "{stderr}"
    );
    assert!(
        stderr.contains("bowl.yaml:"),
        "located in the task file: {stderr}"
    );
    assert!(!out.join("plan.json").exists());
}

/// `zerobot real2sim` on `task` with the environment `env` (the generator variables are cleared
/// first, and the config file is pointed at `config`).
fn real2sim_with(task: &Path, out: &Path, config: &Path, env: &[(&str, &str)]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_zerobot"));
    command.env(
        "ZEROBOT_BUILD_DIR",
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("build"),
    );
    command
        .args([
            "real2sim",
            task.to_str().unwrap(),
            "--allow-outside-root",
            "-o",
        ])
        .arg(out)
        .arg("--json")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("ZEROBOT_IMAGE_TO_3D")
        .env("ZEROBOT_CONFIG", config);
    for (key, value) in env {
        command.env(key, value);
    }
    command.output().expect("zerobot runs")
}

#[cfg(unix)]
#[test]
fn the_image_to_3d_generator_makes_the_mesh_once_and_fails_clearly() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::TempDir::new().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mask = root.join("tasks/assets/slide_bowl/view/mask.png");
    let task = bowl_task(dir.path(), mask.to_str().unwrap());
    replace_generated(&task, "    generate: true");
    // A stand-in generator: checks its arguments, counts its runs, writes the bowl's mesh.
    let calls = dir.path().join("calls");
    let script = dir.path().join("generate.sh");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\nset -e\n[ \"$1\" = --quality ] && shift 2\ncase \"$1:$2:$3\" in */rgb.png:*/mask.png:/*.obj) ;; *) echo \"bad arguments $*\" >&2; exit 3;; esac\necho run >> {}\ncp {} \"$3\"\n",
            calls.display(),
            root.join("tasks/assets/objects/bowl/generated.obj").display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    let no_config = dir.path().join("no-config.json");
    let out = dir.path().join("build");
    let program = script.to_str().unwrap();

    // Set by the environment: the mesh is made, fitted like a generated one, and cached.
    let first = real2sim_with(&task, &out, &no_config, &[("ZEROBOT_IMAGE_TO_3D", program)]);
    let generated = generated_fit(&first);
    let size_error = generated["scale_error_rel"].as_f64().unwrap();
    assert!(size_error.abs() < 0.03, "size error {size_error}");
    let second = real2sim_with(&task, &out, &no_config, &[("ZEROBOT_IMAGE_TO_3D", program)]);
    assert_eq!(second.status.code(), Some(0));
    assert_eq!(
        std::fs::read_to_string(&calls).unwrap(),
        "run\n",
        "ran once"
    );

    // Set by the config file, with arguments before the paths; a fresh build directory runs it.
    let config = dir.path().join("config.json");
    std::fs::write(
        &config,
        serde_json::json!({"image_to_3d": {"program": program, "args": ["--quality", "high"]}})
            .to_string(),
    )
    .unwrap();
    let from_config = real2sim_with(&task, &dir.path().join("build2"), &config, &[]);
    assert_eq!(
        from_config.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&from_config.stderr)
    );
    assert_eq!(std::fs::read_to_string(&calls).unwrap(), "run\nrun\n");

    // Not set: a located error that says how to set it.
    let unset = real2sim_with(&task, &dir.path().join("build3"), &no_config, &[]);
    assert_eq!(unset.status.code(), Some(1));
    // (--json: the diagnostics are one JSON object on stdout.)
    let report = String::from_utf8_lossy(&unset.stdout);
    assert!(
        report.contains(r#""code":"compiler::generator_not_set""#),
        "{report}"
    );
    assert!(report.contains("ZEROBOT_IMAGE_TO_3D=PROGRAM"), "{report}");
    assert!(
        report.contains(r#""line":20"#),
        "located at `generate`: {report}"
    );

    // A generator that fails: its exit status and the end of its standard error.
    let broken = dir.path().join("broken.sh");
    std::fs::write(
        &broken,
        "#!/bin/sh\necho 'loading model' >&2\necho 'CUDA out of memory' >&2\nexit 2\n",
    )
    .unwrap();
    std::fs::set_permissions(&broken, std::fs::Permissions::from_mode(0o755)).unwrap();
    let failed = real2sim_with(
        &task,
        &dir.path().join("build4"),
        &no_config,
        &[("ZEROBOT_IMAGE_TO_3D", broken.to_str().unwrap())],
    );
    assert_eq!(failed.status.code(), Some(1));
    let report = String::from_utf8_lossy(&failed.stdout);
    assert!(
        report.contains(r#""code":"compiler::generator_failed""#),
        "{report}"
    );
    assert!(report.contains("CUDA out of memory"), "{report}");
    assert!(report.contains("exit status: 2"), "{report}");

    // A generator that hangs is stopped at its timeout (the wrapper `exec`s, as docs/real2sim.md
    // asks, so the process zerobot started is the one that hangs).
    let hangs = dir.path().join("hangs.sh");
    std::fs::write(&hangs, "#!/bin/sh\nexec sleep 60\n").unwrap();
    std::fs::set_permissions(&hangs, std::fs::Permissions::from_mode(0o755)).unwrap();
    let slow_config = dir.path().join("slow.json");
    std::fs::write(
        &slow_config,
        serde_json::json!({"image_to_3d": {"program": hangs.to_str().unwrap(), "timeout_s": 1}})
            .to_string(),
    )
    .unwrap();
    let started = std::time::Instant::now();
    let timed_out = real2sim_with(&task, &dir.path().join("build5"), &slow_config, &[]);
    assert_eq!(timed_out.status.code(), Some(1));
    let report = String::from_utf8_lossy(&timed_out.stdout);
    assert!(report.contains("ran longer than 1 s"), "{report}");
    assert!(started.elapsed().as_secs() < 20, "{:?}", started.elapsed());
}

/// Each triangle split into four at its edge midpoints (shared midpoints, so the surface stays
/// closed where it was).
fn subdivide(
    mesh: &zerobot_compiler::inputs::mesh::TriMesh,
) -> zerobot_compiler::inputs::mesh::TriMesh {
    let mut out = zerobot_compiler::inputs::mesh::TriMesh {
        vertices: mesh.vertices.clone(),
        triangles: Vec::with_capacity(mesh.triangles.len() * 4),
    };
    let mut midpoints = std::collections::HashMap::new();
    let mut midpoint = |a: u32, b: u32, out: &mut zerobot_compiler::inputs::mesh::TriMesh| {
        *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (p, q) = (out.vertices[a as usize], out.vertices[b as usize]);
            out.vertices
                .push(std::array::from_fn(|k| 0.5 * (p[k] + q[k])));
            out.vertices.len() as u32 - 1
        })
    };
    for &[a, b, c] in &mesh.triangles {
        let (ab, bc, ca) = (
            midpoint(a, b, &mut out),
            midpoint(b, c, &mut out),
            midpoint(c, a, &mut out),
        );
        out.triangles
            .extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    out
}

#[test]
fn an_oversized_generated_mesh_is_decimated_and_still_fits() {
    use std::io::Write;
    let dir = tempfile::TempDir::new().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut mesh = zerobot_compiler::inputs::mesh::load_mesh(
        &root.join("tasks/assets/objects/bowl/generated.obj"),
    )
    .unwrap();
    while mesh.triangles.len() <= 200_000 {
        mesh = subdivide(&mesh);
    }
    let dense = dir.path().join("dense.obj");
    let mut file = std::io::BufWriter::new(std::fs::File::create(&dense).unwrap());
    for v in &mesh.vertices {
        writeln!(file, "v {} {} {}", v[0], v[1], v[2]).unwrap();
    }
    for t in &mesh.triangles {
        writeln!(file, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
    }
    drop(file);
    let mask = root.join("tasks/assets/slide_bowl/view/mask.png");
    let task = bowl_task(dir.path(), mask.to_str().unwrap());
    replace_generated(&task, &format!("    generated: {}", dense.display()));
    let out = dir.path().join("build");
    let output = zerobot(&[
        "real2sim",
        task.to_str().unwrap(),
        "--allow-outside-root",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    let generated = generated_fit(&output);
    assert_eq!(
        generated["input_mesh"]["decimated_from"].as_u64(),
        Some(mesh.triangles.len() as u64),
        "{generated}"
    );
    assert!(
        generated["triangles"].as_u64().unwrap() <= 100_000,
        "{generated}"
    );
    let size_error = generated["scale_error_rel"].as_f64().unwrap();
    assert!(size_error.abs() < 0.03, "size error {size_error}");
    assert!(
        generated["chamfer_m"].as_f64().unwrap() < 0.005,
        "{generated}"
    );
}
