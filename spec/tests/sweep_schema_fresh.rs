//! The committed sweep schema (editors validate sweep files with it) must match the types.

#[test]
fn committed_sweep_schema_is_current() {
    let committed = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../schema/sweep.schema.json"
    ))
    .expect("schema/sweep.schema.json exists");
    let generated = zerobot_spec::sweep::sweep_schema_text();
    assert!(
        committed == generated,
        "schema/sweep.schema.json is stale: run `cargo run -q -- schema --sweep > schema/sweep.schema.json` and commit it"
    );
}

#[test]
fn sweep_schema_is_draft07_and_closed() {
    let schema = zerobot_spec::sweep::sweep_schema();
    assert_eq!(schema["$schema"], "http://json-schema.org/draft-07/schema#");
    assert_eq!(schema["additionalProperties"], false);
    let required: Vec<&str> = schema["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(required, ["version", "sweep", "tasks", "variants", "seeds"]);
    for (name, definition) in schema["definitions"].as_object().unwrap() {
        if definition.get("properties").is_some() {
            assert_eq!(definition["additionalProperties"], false, "{name} is open");
        }
    }
}
