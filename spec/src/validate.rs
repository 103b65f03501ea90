//! Checking a YAML tree against the task schema, collecting every problem with its span.
//!
//! This interprets the subset of JSON Schema draft-07 that schemars emits for the task types:
//! `$ref`, `allOf`, `anyOf`, `oneOf`, `const`, `type`, `properties`, `required`,
//! `additionalProperties: false`, `items`, `minItems`, `maxItems`, `minimum`, `maximum`,
//! `exclusiveMinimum`, `exclusiveMaximum` and the integer `format`s.

use serde_json::Value;

use crate::diagnostic::{Diagnostic, did_you_mean};
use crate::node::{Node, NodeKind};
use crate::span::Span;

/// Checks `node` against the root `schema`; returns every problem found.
pub fn validate(node: &Node, schema: &Value) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let validator = Validator { root: schema };
    validator.check(node, schema, &Place::root(), &mut out);
    out
}

/// Where a node sits: its dotted path and the span of the key that holds it.
struct Place {
    path: String,
    key_span: Option<Span>,
}

impl Place {
    fn root() -> Self {
        Self {
            path: String::new(),
            key_span: None,
        }
    }

    fn field(&self, key: &str, key_span: Span) -> Self {
        let path = if self.path.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.path)
        };
        Self {
            path,
            key_span: Some(key_span),
        }
    }

    fn item(&self, index: usize) -> Self {
        Self {
            path: format!("{}[{index}]", self.path),
            key_span: None,
        }
    }

    /// The path as written in messages: `` `object.mesh` `` or "the file" at the root.
    fn name(&self) -> String {
        if self.path.is_empty() {
            "the task file".to_owned()
        } else {
            format!("`{}`", self.path)
        }
    }
}

struct Validator<'a> {
    root: &'a Value,
}

impl<'a> Validator<'a> {
    fn resolve(&self, schema: &'a Value) -> &'a Value {
        let mut schema = schema;
        // Bounded: a reference cycle in a generated schema must not hang the loader.
        for _ in 0..32 {
            let Some(reference) = schema.get("$ref").and_then(Value::as_str) else {
                break;
            };
            let Some(name) = reference.strip_prefix("#/definitions/") else {
                break;
            };
            match self.root.get("definitions").and_then(|d| d.get(name)) {
                Some(target) => schema = target,
                None => break,
            }
        }
        schema
    }

    fn check(&self, node: &Node, schema: &'a Value, place: &Place, out: &mut Vec<Diagnostic>) {
        let schema = self.resolve(schema);
        if let Some(all) = schema.get("allOf").and_then(Value::as_array) {
            for part in all {
                self.check(node, part, place, out);
            }
        }
        let alternatives = schema
            .get("anyOf")
            .or_else(|| schema.get("oneOf"))
            .and_then(Value::as_array);
        if let Some(alternatives) = alternatives {
            self.check_alternatives(node, alternatives, place, out);
        }
        if let Some(constant) = schema.get("const") {
            self.check_const(node, constant, place, out);
            return;
        }
        if let Some(types) = schema.get("type")
            && !self.check_type(node, types, schema, place, out)
        {
            return;
        }
        // Only a schema that describes the node's own shape checks it: a wrapper such as
        // `{allOf: [$ref], description}` has already checked it through its parts.
        let has = |keys: &[&str]| keys.iter().any(|k| schema.get(*k).is_some());
        match &node.kind {
            NodeKind::Map(entries) if has(&["properties", "required", "additionalProperties"]) => {
                self.check_object(node, entries, schema, place, out)
            }
            NodeKind::Seq(items) if has(&["items", "minItems", "maxItems"]) => {
                self.check_array(node, items, schema, place, out)
            }
            NodeKind::Int(_) | NodeKind::Float(_) if has(&["type"]) => {
                self.check_number(node, schema, place, out)
            }
            _ => {}
        }
    }

    fn check_alternatives(
        &self,
        node: &Node,
        alternatives: &'a [Value],
        place: &Place,
        out: &mut Vec<Diagnostic>,
    ) {
        let resolved: Vec<&Value> = alternatives.iter().map(|a| self.resolve(a)).collect();
        let constants: Vec<&str> = resolved
            .iter()
            .filter_map(|a| a.get("const").and_then(Value::as_str))
            .collect();
        if constants.len() == resolved.len() {
            self.check_choice(node, &constants, place, out);
            return;
        }
        let mut best: Option<Vec<Diagnostic>> = None;
        for alternative in resolved {
            let mut attempt = Vec::new();
            self.check(node, alternative, place, &mut attempt);
            if attempt.is_empty() {
                return;
            }
            // A branch that only disagrees on the type (e.g. `null`) explains less than one
            // that matched the type and found deeper problems.
            let only_type = attempt.iter().all(|d| d.code == "spec::wrong_type");
            let better = match &best {
                None => true,
                Some(current) => {
                    let current_only_type = current.iter().all(|d| d.code == "spec::wrong_type");
                    current_only_type && !only_type
                }
            };
            if better {
                best = Some(attempt);
            }
        }
        if let Some(best) = best {
            out.extend(best);
        }
    }

    fn check_choice(
        &self,
        node: &Node,
        choices: &[&str],
        place: &Place,
        out: &mut Vec<Diagnostic>,
    ) {
        let listed = choices
            .iter()
            .map(|c| format!("`{c}`"))
            .collect::<Vec<_>>()
            .join(", ");
        match &node.kind {
            NodeKind::Str(word) if choices.contains(&word.as_str()) => {}
            NodeKind::Str(word) => {
                let mut diagnostic = Diagnostic::new(
                    "spec::unknown_variant",
                    node.span,
                    format!("unknown value `{word}` for {}", place.name()),
                )
                .label("not one of the allowed values");
                diagnostic = match did_you_mean(word, choices.iter().copied()) {
                    Some(close) => {
                        diagnostic.help(format!("did you mean `{close}`? Allowed: {listed}"))
                    }
                    None => diagnostic.help(format!("allowed values: {listed}")),
                };
                out.push(diagnostic);
            }
            other => out.push(
                Diagnostic::new(
                    "spec::wrong_type",
                    node.span,
                    format!(
                        "{} must be one of {listed}, found {}",
                        place.name(),
                        other.describe()
                    ),
                )
                .label(format!("expected one of {listed}"))
                .help(format!("write one of {listed}")),
            ),
        }
    }

    fn check_const(&self, node: &Node, constant: &Value, place: &Place, out: &mut Vec<Diagnostic>) {
        if let Some(expected) = constant.as_str() {
            self.check_choice(node, &[expected], place, out);
        }
    }

    /// Returns whether the node has one of the allowed types (further checks make sense).
    fn check_type(
        &self,
        node: &Node,
        types: &Value,
        schema: &Value,
        place: &Place,
        out: &mut Vec<Diagnostic>,
    ) -> bool {
        let allowed: Vec<&str> = match types {
            Value::String(t) => vec![t.as_str()],
            Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
            _ => return true,
        };
        let matches = |t: &str| {
            matches!(
                (&node.kind, t),
                (NodeKind::Null, "null")
                    | (NodeKind::Bool(_), "boolean")
                    | (NodeKind::Int(_), "integer" | "number")
                    | (NodeKind::Float(_), "number")
                    | (NodeKind::Str(_), "string")
                    | (NodeKind::Seq(_), "array")
                    | (NodeKind::Map(_), "object")
            )
        };
        if allowed.iter().any(|t| matches(t)) {
            return true;
        }
        let wanted: Vec<String> = allowed
            .iter()
            .filter(|t| **t != "null")
            .map(|t| describe_type(t, schema))
            .collect();
        let wanted = if wanted.is_empty() {
            "null".to_owned()
        } else {
            wanted.join(" or ")
        };
        let found = match &node.kind {
            NodeKind::Str(s) => format!("the string \"{}\"", truncate(s, 40)),
            NodeKind::Float(f) => format!("the number {f}"),
            other => other.describe().to_owned(),
        };
        let help = match (&node.kind, wanted.as_str()) {
            (NodeKind::Float(_), w) if w.starts_with("an integer") => {
                "write a whole number, without a decimal point".to_owned()
            }
            (NodeKind::Str(_), w) if w.starts_with("a number") => {
                "write the number without quotes".to_owned()
            }
            (_, w) => format!("write {w}"),
        };
        out.push(
            Diagnostic::new(
                "spec::wrong_type",
                node.span,
                format!("{} must be {wanted}, found {found}", place.name()),
            )
            .label(format!("expected {wanted}"))
            .help(help),
        );
        false
    }

    fn check_object(
        &self,
        node: &Node,
        entries: &[(Node, Node)],
        schema: &'a Value,
        place: &Place,
        out: &mut Vec<Diagnostic>,
    ) {
        let properties = schema.get("properties").and_then(Value::as_object);
        let closed = schema.get("additionalProperties") == Some(&Value::Bool(false));
        let mut seen: Vec<(String, Span)> = Vec::new();
        for (key, value) in entries {
            let NodeKind::Str(name) = &key.kind else {
                out.push(
                    Diagnostic::new(
                        "spec::wrong_type",
                        key.span,
                        format!(
                            "keys of {} must be strings, found {}",
                            place.name(),
                            key.kind.describe()
                        ),
                    )
                    .label("not a string key")
                    .help("write the key as a plain word, e.g. `name:`"),
                );
                continue;
            };
            if let Some((_, first)) = seen.iter().find(|(k, _)| k == name) {
                out.push(
                    Diagnostic::new(
                        "spec::duplicate_key",
                        key.span,
                        format!("`{name}` is given twice in {}", place.name()),
                    )
                    .label("given again here")
                    .related(*first, "first given here")
                    .help("keep one of the two; YAML keys must be unique"),
                );
                continue;
            }
            seen.push((name.clone(), key.span));
            let field = place.field(name, key.span);
            match properties.and_then(|p| p.get(name)) {
                Some(property) => self.check(value, property, &field, out),
                None if closed => {
                    let known: Vec<&str> = properties
                        .map(|p| p.keys().map(String::as_str).collect())
                        .unwrap_or_default();
                    let listed = known
                        .iter()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ");
                    let mut diagnostic = Diagnostic::new(
                        "spec::unknown_field",
                        key.span,
                        format!("unknown key `{name}` in {}", place.name()),
                    )
                    .label("unknown key");
                    diagnostic = match did_you_mean(name, known.iter().copied()) {
                        Some(close) => diagnostic.help(format!("did you mean `{close}`?")),
                        None => diagnostic.help(format!("the keys allowed here are {listed}")),
                    };
                    out.push(diagnostic);
                }
                None => {}
            }
        }
        if let Some(required) = schema.get("required").and_then(Value::as_array) {
            let missing: Vec<&str> = required
                .iter()
                .filter_map(Value::as_str)
                .filter(|r| !seen.iter().any(|(k, _)| k == r))
                .collect();
            for name in missing {
                let span = place.key_span.unwrap_or(node.span);
                let description = properties
                    .and_then(|p| p.get(name))
                    .map(|p| self.resolve_description(p))
                    .unwrap_or_default();
                let mut diagnostic = Diagnostic::new(
                    "spec::missing_field",
                    span,
                    format!("{} is missing the required key `{name}`", place.name()),
                )
                .label(format!("needs `{name}`"));
                diagnostic = if description.is_empty() {
                    diagnostic.help(format!("add `{name}:`"))
                } else {
                    diagnostic.help(format!("add `{name}:` — {description}"))
                };
                out.push(diagnostic);
            }
        }
    }

    /// The first sentence of a property's description, for help lines.
    fn resolve_description(&self, property: &'a Value) -> String {
        let direct = property.get("description").and_then(Value::as_str);
        let text = direct.or_else(|| {
            let resolved = self.resolve(property);
            resolved
                .get("description")
                .and_then(Value::as_str)
                .or_else(|| {
                    property
                        .get("allOf")
                        .and_then(Value::as_array)
                        .and_then(|a| a.first())
                        .map(|first| self.resolve(first))
                        .and_then(|r| r.get("description"))
                        .and_then(Value::as_str)
                })
        });
        let text = text.unwrap_or_default().replace('\n', " ");
        match text.find(". ") {
            Some(end) => text[..=end].to_owned(),
            None => text,
        }
    }

    fn check_array(
        &self,
        node: &Node,
        items: &[Node],
        schema: &'a Value,
        place: &Place,
        out: &mut Vec<Diagnostic>,
    ) {
        let min = schema.get("minItems").and_then(Value::as_u64);
        let max = schema.get("maxItems").and_then(Value::as_u64);
        let len = items.len() as u64;
        let item_word = schema
            .get("items")
            .map(|i| describe_type_plural(self.resolve(i)))
            .unwrap_or_else(|| "items".to_owned());
        let wrong_length = match (min, max) {
            (Some(a), Some(b)) if a == b && len != a => Some(format!("exactly {a} {item_word}")),
            (Some(a), _) if len < a => Some(format!("at least {a} {item_word}")),
            (_, Some(b)) if len > b => Some(format!("at most {b} {item_word}")),
            _ => None,
        };
        if let Some(wanted) = wrong_length {
            out.push(
                Diagnostic::new(
                    "spec::wrong_length",
                    node.span,
                    format!("{} must have {wanted}, found {len}", place.name()),
                )
                .label(format!("{len} given"))
                .help(format!(
                    "write {wanted}, e.g. `{}`",
                    example_list(min.or(max).unwrap_or(1))
                )),
            );
        }
        if let Some(item_schema) = schema.get("items") {
            for (index, item) in items.iter().enumerate() {
                self.check(item, item_schema, &place.item(index), out);
            }
        }
    }

    fn check_number(&self, node: &Node, schema: &Value, place: &Place, out: &mut Vec<Diagnostic>) {
        let value = match node.kind {
            NodeKind::Int(i) => i as f64,
            NodeKind::Float(f) => f,
            _ => return,
        };
        if !value.is_finite() {
            out.push(
                Diagnostic::new(
                    "spec::non_finite",
                    node.span,
                    format!("{} must be a finite number, found {value}", place.name()),
                )
                .label("not finite")
                .help("write a finite number"),
            );
            return;
        }
        let bound = |key: &str| schema.get(key).and_then(Value::as_f64);
        let mut problem: Option<String> = None;
        if let Some(low) = bound("exclusiveMinimum")
            && value <= low
        {
            problem = Some(if low == 0.0 {
                "must be greater than 0".to_owned()
            } else {
                format!("must be greater than {low}")
            });
        }
        if let Some(low) = bound("minimum")
            && value < low
        {
            problem = Some(format!("must be at least {low}"));
        }
        if let Some(high) = bound("maximum")
            && value > high
        {
            problem = Some(format!("must be at most {high}"));
        }
        if let Some(high) = bound("exclusiveMaximum")
            && value >= high
        {
            problem = Some(format!("must be less than {high}"));
        }
        let integer_max = match schema.get("format").and_then(Value::as_str) {
            Some("uint32") => Some(u32::MAX as f64),
            Some("uint64") => Some(u64::MAX as f64),
            Some("int32") => Some(i32::MAX as f64),
            _ => None,
        };
        if let Some(high) = integer_max
            && value > high
        {
            problem = Some(format!("must be at most {high}"));
        }
        if let Some(problem) = problem {
            let shown = match node.kind {
                NodeKind::Int(i) => i.to_string(),
                _ => value.to_string(),
            };
            out.push(
                Diagnostic::new(
                    "spec::out_of_range",
                    node.span,
                    format!("{} {problem}, found {shown}", place.name()),
                )
                .label(problem.clone())
                .help(format!("the value {problem}")),
            );
        }
    }
}

fn describe_type(t: &str, schema: &Value) -> String {
    match t {
        "integer" => {
            let unsigned = schema
                .get("format")
                .and_then(Value::as_str)
                .is_some_and(|f| f.starts_with("uint"));
            if unsigned {
                "an integer ≥ 0".to_owned()
            } else {
                "an integer".to_owned()
            }
        }
        "number" => "a number".to_owned(),
        "string" => "a string".to_owned(),
        "boolean" => "`true` or `false`".to_owned(),
        "array" => "a list".to_owned(),
        "object" => "a mapping".to_owned(),
        other => other.to_owned(),
    }
}

fn describe_type_plural(item_schema: &Value) -> String {
    let t = match item_schema.get("type") {
        Some(Value::String(t)) => t.as_str(),
        _ => "",
    };
    match t {
        "number" => "numbers",
        "integer" => "integers",
        "string" => "strings",
        _ => "items",
    }
    .to_owned()
}

fn example_list(len: u64) -> String {
    let zeros = vec!["0.0"; len.min(8) as usize];
    format!("[{}]", zeros.join(", "))
}

fn truncate(text: &str, max_chars: usize) -> String {
    if text.chars().count() <= max_chars {
        text.to_owned()
    } else {
        let head: String = text.chars().take(max_chars).collect();
        format!("{head}…")
    }
}
