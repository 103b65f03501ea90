//! No input may panic, hang or exhaust memory in the loader.

use proptest::prelude::*;
use zerobot_spec::load::decode_task_text;
use zerobot_spec::load_task;

fn load_bytes(bytes: &[u8]) -> Vec<&'static str> {
    match decode_task_text(bytes) {
        Err(d) => vec![d.code],
        Ok(text) => match load_task(text) {
            Ok(_) => vec![],
            Err(ds) => ds.iter().map(|d| d.code).collect(),
        },
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, .. ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let codes = load_bytes(&bytes);
        // Random bytes are never a valid task.
        prop_assert!(!codes.is_empty());
    }

    #[test]
    fn arbitrary_yaml_like_text_never_panics(text in "[a-z_:\\[\\]{}&*!|>'\", \n-]{0,300}") {
        let _ = load_bytes(text.as_bytes());
    }
}

#[test]
fn empty_file_is_reported() {
    assert_eq!(load_bytes(b""), ["spec::empty_file"]);
    assert_eq!(load_bytes(b"# only a comment\n"), ["spec::empty_file"]);
}

#[test]
fn binary_garbage_is_not_text() {
    assert_eq!(load_bytes(&[0xff, 0xfe, 0x00, 0x12]), ["spec::not_text"]);
    assert_eq!(load_bytes(b"version: 1\0\0"), ["spec::not_text"]);
}

#[test]
fn ten_megabytes_of_text_is_refused_before_parsing() {
    let text = "a".repeat(10 * 1024 * 1024);
    assert_eq!(load_bytes(text.as_bytes()), ["spec::file_too_large"]);
}

#[test]
fn a_hundred_thousand_nested_brackets_hit_the_depth_limit() {
    let text = "[".repeat(100_000);
    assert_eq!(load_bytes(text.as_bytes()), ["spec::resource_limit"]);
    let text = "{a: ".repeat(100_000);
    assert_eq!(load_bytes(text.as_bytes()), ["spec::resource_limit"]);
}

#[test]
fn an_alias_bomb_hits_the_node_budget() {
    let mut text = String::from(
        "a: &a [\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\"]\n",
    );
    for level in 1..10u8 {
        let name = (b'a' + level) as char;
        let previous = (b'a' + level - 1) as char;
        let refs = vec![format!("*{previous}"); 9].join(",");
        text.push_str(&format!("{name}: &{name} [{refs}]\n"));
    }
    assert_eq!(load_bytes(text.as_bytes()), ["spec::resource_limit"]);
}

#[test]
fn a_recursive_alias_is_an_error_not_a_loop() {
    assert_eq!(load_bytes(b"a: &x [*x]\n"), ["spec::yaml_syntax"]);
}
