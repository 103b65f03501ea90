//! The committed schema (editors validate task files with it) must match the types.

#[test]
fn committed_schema_is_current() {
    let committed = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../schema/task.schema.json"
    ))
    .expect("schema/task.schema.json exists");
    let generated = zerobot_spec::schema::task_schema_text();
    assert!(
        committed == generated,
        "schema/task.schema.json is stale: run `cargo run -q -- schema > schema/task.schema.json` and commit it"
    );
}

#[test]
fn schema_is_draft07_and_closed() {
    let schema = zerobot_spec::schema::task_schema();
    assert_eq!(schema["$schema"], "http://json-schema.org/draft-07/schema#");
    assert_eq!(schema["additionalProperties"], false);
    let required: Vec<&str> = schema["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(required, ["version", "name", "object", "goal", "stages"]);
}

#[test]
fn every_task_file_starts_with_the_schema_modeline() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../tasks");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "yaml") {
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(
                text.starts_with("# yaml-language-server: $schema=../schema/task.schema.json\n"),
                "{} lacks the modeline",
                path.display()
            );
            count += 1;
        }
    }
    assert_eq!(count, 7, "the task library holds the paper's seven tasks");
}
