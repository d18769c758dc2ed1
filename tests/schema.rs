//! Model files conform to the repository's JSON Schema (`schema/model-file.v1.schema.json`),
//! checked by a small independent validator of the keywords that schema uses.

use serde_json::Value;
use std::path::Path;

fn schema() -> Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("schema/model-file.v1.schema.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn resolve<'a>(root: &'a Value, s: &'a Value) -> &'a Value {
    match s.get("$ref").and_then(Value::as_str) {
        Some(r) => {
            let name = r.trim_start_matches("#/$defs/");
            &root["$defs"][name]
        }
        None => s,
    }
}

fn type_ok(t: &str, v: &Value) -> bool {
    match t {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "number" => v.is_number(),
        "integer" => v.is_u64() || v.is_i64(),
        "null" => v.is_null(),
        "boolean" => v.is_boolean(),
        _ => false,
    }
}

/// Errors of `v` against schema `s`, with JSON-pointer-like paths.
pub fn validate(root: &Value, s: &Value, v: &Value, at: &str, errs: &mut Vec<String>) {
    let s = resolve(root, s);
    if let Some(c) = s.get("const") {
        if c != v {
            errs.push(format!("{at}: expected {c}, found {v}"));
        }
    }
    if let Some(e) = s.get("enum").and_then(Value::as_array) {
        if !e.contains(v) {
            errs.push(format!("{at}: {v} is not one of {e:?}"));
        }
    }
    match s.get("type") {
        Some(Value::String(t)) if !type_ok(t, v) => {
            errs.push(format!("{at}: expected {t}, found {v}"))
        }
        Some(Value::Array(ts)) if !ts.iter().any(|t| type_ok(t.as_str().unwrap_or(""), v)) => {
            errs.push(format!("{at}: expected one of {ts:?}, found {v}"))
        }
        _ => {}
    }
    if let Some(min) = s.get("minimum").and_then(Value::as_f64) {
        if v.as_f64().is_some_and(|x| x < min) {
            errs.push(format!("{at}: {v} is below {min}"));
        }
    }
    if let (Some(obj), Some(req)) = (v.as_object(), s.get("required").and_then(Value::as_array)) {
        for r in req {
            let r = r.as_str().unwrap();
            if !obj.contains_key(r) {
                errs.push(format!("{at}: missing required field `{r}`"));
            }
        }
    }
    if let Some(obj) = v.as_object() {
        let props = s.get("properties").and_then(Value::as_object);
        for (k, val) in obj {
            if let Some(ps) = props.and_then(|p| p.get(k)) {
                validate(root, ps, val, &format!("{at}/{k}"), errs);
            } else if let Some(ap) = s.get("additionalProperties") {
                validate(root, ap, val, &format!("{at}/{k}"), errs);
            }
        }
    }
    if let (Some(arr), Some(items)) = (v.as_array(), s.get("items")) {
        for (i, val) in arr.iter().enumerate() {
            validate(root, items, val, &format!("{at}/{i}"), errs);
        }
    }
}

/// Check one model file's JSON against the schema; returns the errors.
pub fn check(v: &Value) -> Vec<String> {
    let root = schema();
    let mut errs = vec![];
    validate(&root, &root, v, "", &mut errs);
    errs
}

#[test]
fn a_written_model_file_conforms_and_a_broken_one_does_not() {
    use sysid::dataset::Kind;
    use sysid::modelfile::{ModelFile, Param};
    let dir = tempfile::tempdir().unwrap();
    let mut m = ModelFile::new(
        Kind::Transient,
        "ode2",
        vec![sysid::model::Effect::ValveDelay],
        sysid::rig::RawRig::default(),
    );
    m.parameters.insert(
        "k1".into(),
        Param {
            value: 2.5e-4,
            stderr: f64::NAN,
            unit: "s^2",
        }
        .into(),
    );
    let p = m.write_new(dir.path()).unwrap();
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    let errs = check(&v);
    assert!(errs.is_empty(), "{errs:?}");
    // the NaN standard error went out as null and comes back as NaN
    assert!(ModelFile::load(&p).unwrap().parameters["k1"]
        .stderr
        .is_nan());
    let mut broken = v.clone();
    broken.as_object_mut().unwrap().remove("metrics");
    broken["kind"] = Value::from("pomp");
    let errs = check(&broken);
    assert!(
        errs.iter().any(|e| e.contains("metrics")) && errs.iter().any(|e| e.contains("pomp")),
        "{errs:?}"
    );
}
