//! The schema's descriptions (an editor's hover text) quote the defaults the compiler lowers with:
//! every "Default N" in a description is checked against `zerobot_compiler::defaults`, and a
//! numeric default the table below does not know fails the test (so a new one gets checked too).

use serde_json::Value;
use zerobot_compiler::defaults as d;

/// `definition.property` → the default the compiler uses, as the description writes it.
fn expected() -> Vec<(&'static str, String)> {
    let n = |v: f64| format!("{v}");
    let list = |v: &[u32]| {
        format!(
            "[{}]",
            v.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
        )
    };
    vec![
        ("BackgroundSpec.friction", n(d::FRICTION)),
        ("ContactSamplerSpec.candidates", n(f64::from(d::CANDIDATES))),
        ("ContactSamplerSpec.contact_margin", n(d::CONTACT_MARGIN)),
        ("ContactSamplerSpec.selection_ema", n(d::SELECTION_EMA)),
        ("ContactSamplerSpec.value_anchor", n(d::VALUE_ANCHOR)),
        ("ContactSamplerSpec.temperature", n(d::TEMPERATURE)),
        ("ContactSamplerSpec.uniform_k", n(d::UNIFORM_K)),
        (
            "ContactSamplerSpec.warmup_episodes",
            n(f64::from(d::WARMUP_EPISODES)),
        ),
        ("ContactSamplerSpec.warmup_k", n(d::WARMUP_K)),
        ("LookAtSpec.up", "[0, 0, 1]".into()),
        ("MeshShape.scale", n(1.0)),
        ("PhysicsSpec.friction", n(d::FRICTION)),
        ("PhysicsSpec.mass", n(d::OBJECT_MASS)),
        ("PhysicsSpec.restitution", n(d::RESTITUTION)),
        ("PoseSpec.position", "[0, 0, 0]".into()),
        ("PpoSpec.clip", n(d::CLIP)),
        ("PpoSpec.entropy_coef", n(d::ENTROPY_COEF)),
        ("PpoSpec.epochs", n(f64::from(d::EPOCHS))),
        ("PpoSpec.gae_lambda", n(d::GAE_LAMBDA)),
        ("PpoSpec.gamma", n(d::GAMMA)),
        ("PpoSpec.hidden", list(&d::HIDDEN)),
        ("PpoSpec.learning_rate", n(d::LEARNING_RATE)),
        ("PpoSpec.max_grad_norm", n(d::MAX_GRAD_NORM)),
        ("PpoSpec.minibatches", n(f64::from(d::MINIBATCHES))),
        ("PpoSpec.rollout_steps", n(f64::from(d::ROLLOUT_STEPS))),
        ("PpoSpec.value_coef", n(d::VALUE_COEF)),
        ("RobotSpec.grip_force", n(d::GRIP_FORCE)),
        ("SimSpec.control_dt", n(d::CONTROL_DT)),
        ("SimSpec.drop_height", n(d::DROP_HEIGHT)),
        ("SimSpec.physics_dt", n(d::PHYSICS_DT)),
        (
            "SimSpec.solver_iterations",
            n(f64::from(d::SOLVER_ITERATIONS)),
        ),
        ("StageSpec.policy_steps", n(f64::from(d::POLICY_STEPS))),
        (
            "TrainingSpec.checkpoint_every",
            n(f64::from(d::CHECKPOINT_EVERY)),
        ),
        ("TrainingSpec.envs", n(f64::from(d::ENVS))),
        ("TrainingSpec.flow_action_scale", n(d::FLOW_ACTION_SCALE)),
        ("TrainingSpec.flow_points", n(f64::from(d::FLOW_POINTS))),
        (
            "TrainingSpec.max_step_rotation_deg",
            n(d::MAX_STEP_ROTATION_DEG),
        ),
        (
            "TrainingSpec.max_step_translation",
            n(d::MAX_STEP_TRANSLATION),
        ),
        ("TrainingSpec.seeds", format!("[{}]", d::SEED)),
        ("TrainingSpec.success_threshold", n(d::SUCCESS_THRESHOLD)),
        ("TrainingSpec.time_limit_s", n(d::TIME_LIMIT_S)),
        ("ViewSpec.depth_scale", n(d::DEPTH_SCALE)),
    ]
}

/// The value after "Default " in `description` when it is a number or a list of numbers.
fn quoted_default(description: &str) -> Option<String> {
    let at = description.find("Default ")? + "Default ".len();
    let rest = description[at..].trim_start_matches('`');
    let value: String = rest
        .chars()
        .take_while(|c| c.is_ascii_digit() || "-.e[], ".contains(*c))
        .collect();
    let value = value
        .trim()
        .trim_end_matches('.')
        .trim_end_matches(',')
        .trim();
    let numeric = !value.is_empty()
        && value
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_digit() || c == '[' || c == '-');
    numeric.then(|| value.to_owned())
}

#[test]
fn every_default_in_the_schema_is_the_compilers() {
    let schema: Value = serde_json::from_str(&zerobot_spec::schema::task_schema_text()).unwrap();
    let expected = expected();
    let mut checked = 0;
    let mut problems = Vec::new();
    let definitions = schema["definitions"].as_object().expect("definitions");
    for (definition, body) in definitions {
        let Some(properties) = body["properties"].as_object() else {
            continue;
        };
        for (property, spec) in properties {
            let Some(quoted) = spec["description"].as_str().and_then(quoted_default) else {
                continue;
            };
            let key = format!("{definition}.{property}");
            match expected.iter().find(|(k, _)| *k == key) {
                Some((_, value)) if *value == quoted => checked += 1,
                Some((_, value)) => problems.push(format!(
                    "{key}: the description says Default {quoted}, the compiler uses {value}"
                )),
                None => problems.push(format!(
                    "{key}: the description says Default {quoted}; add it to this test's table"
                )),
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert_eq!(
        checked,
        expected.len(),
        "every entry of the table is quoted"
    );
}

#[test]
fn the_quoted_default_is_read_as_written() {
    assert_eq!(
        quoted_default("Adam learning rate. Default 0.001."),
        Some("0.001".into())
    );
    assert_eq!(
        quoted_default("Hidden sizes. Default `[64, 64]`."),
        Some("[64, 64]".into())
    );
    assert_eq!(quoted_default("Seeds. Default `[0]`."), Some("[0]".into()));
    assert_eq!(quoted_default("Default: the sum of the stages'"), None);
    assert_eq!(quoted_default("Default true."), None);
    assert_eq!(
        quoted_default("Wall-clock budget. Default 400."),
        Some("400".into())
    );
}
