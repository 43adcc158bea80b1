//! Every key path of the JSON outputs recorded before the typed reports (tests/fixtures/
//! json-keys.json, written by the untyped CLI on the same inputs) is still there; new keys may be
//! added (`schema_version` is one).

mod common;

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

use serde_json::Value;

fn keys(v: &Value, pre: &str, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = format!("{pre}/{k}");
                out.insert(p.clone());
                keys(x, &p, out);
            }
        }
        Value::Array(a) => {
            for x in a {
                keys(x, &format!("{pre}/*"), out);
            }
        }
        _ => {}
    }
}

fn unfold(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_unfold"))
        .args(args)
        .output()
        .expect("run unfold");
    assert!(
        out.status.success(),
        "unfold {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

fn key_set(path: &Path) -> BTreeSet<String> {
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("json");
    let mut s = BTreeSet::new();
    keys(&v, "", &mut s);
    s
}

#[test]
fn json_outputs_keep_every_key_path() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let want: serde_json::Map<String, Value> =
        serde_json::from_str(include_str!("fixtures/json-keys.json")).expect("fixture");
    let tmp = tempfile::tempdir().expect("tempdir");
    let t = |n: &str| tmp.path().join(n).to_string_lossy().into_owned();
    let cat = dir.join("gc_cat_head.obj").to_string_lossy().into_owned();
    let fox = dir.join("gc_fox.obj").to_string_lossy().into_owned();
    for m in ["arap", "slim", "lscm", "abf", "scp", "tutte-cotan"] {
        let (o, r) = (t(&format!("{m}.obj")), t(&format!("param_{m}.json")));
        unfold(&[
            "param",
            &cat,
            "-o",
            &o,
            "--method",
            m,
            "--backend",
            "cpu",
            "-q",
            "--report",
            &r,
        ]);
    }
    unfold(&[
        "param",
        &fox,
        "-o",
        &t("cut.obj"),
        "--method",
        "lscm",
        "--cut",
        "auto",
        "-q",
        "--report",
        &t("param_cut.json"),
    ]);
    unfold(&[
        "atlas",
        &fox,
        "-o",
        &t("atlas.obj"),
        "-q",
        "--report",
        &t("atlas.json"),
    ]);
    std::fs::write(t("info.json"), unfold(&["info", &cat, "--json"])).expect("write");
    std::fs::write(
        t("metrics.json"),
        unfold(&["metrics", &t("arap.obj"), "--json"]),
    )
    .expect("write");
    std::fs::write(
        t("metrics_atlas.json"),
        unfold(&["metrics", &t("atlas.obj"), "--atlas", "--json"]),
    )
    .expect("write");
    let (bin, bout) = (tmp.path().join("in"), tmp.path().join("out"));
    std::fs::create_dir(&bin).expect("mkdir");
    std::fs::copy(&cat, bin.join("gc_cat_head.obj")).expect("copy");
    unfold(&[
        "batch",
        &bin.to_string_lossy(),
        &bout.to_string_lossy(),
        "-q",
    ]);
    std::fs::copy(bout.join("summary.json"), t("batch_summary.json")).expect("copy");
    for (case, keys) in &want {
        let have = key_set(&tmp.path().join(format!("{case}.json")));
        let lost: Vec<&str> = keys
            .as_array()
            .expect("list")
            .iter()
            .filter_map(|k| k.as_str())
            .filter(|k| !have.contains(*k))
            .collect();
        assert!(lost.is_empty(), "{case}: key paths lost: {lost:?}");
        if case.starts_with("param_") || case == "atlas" {
            assert!(
                have.contains("/schema_version"),
                "{case}: no schema_version"
            );
        }
    }
    // The batch read its child's report: the energy column is filled.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(bout.join("summary.json")).expect("read"))
            .expect("json");
    assert!(
        summary["results"][0]["energy"]
            .as_f64()
            .is_some_and(|e| e > 0.0),
        "{summary}"
    );
}
