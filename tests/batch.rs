//! `unfold batch` end to end: every file processed, bad ones recorded and skipped, the summary
//! written, the exit status saying whether all succeeded.

use assert_cmd::Command;
use std::path::Path;

fn unfold() -> Command {
    Command::cargo_bin("unfold").unwrap()
}

const DEMO: &[u8] = include_bytes!("../assets/bff_spothead.obj");

/// A folder with the bundled disk mesh, a copy of it as `b.obj`, a truncated OBJ, a closed
/// tetrahedron (param refuses it without a cut) and a text file that is not a mesh.
fn inputs(dir: &Path) {
    std::fs::write(dir.join("a.obj"), DEMO).unwrap();
    std::fs::write(dir.join("b.obj"), DEMO).unwrap();
    std::fs::write(dir.join("broken.obj"), "v 0 0 0\nv 1 0\n").unwrap();
    std::fs::write(
        dir.join("tet.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n",
    )
    .unwrap();
    std::fs::write(dir.join("notes.txt"), "not a mesh").unwrap();
}

fn rows(csv: &str) -> Vec<Vec<String>> {
    // The test's fields hold no commas or quotes except the error column, which is last but
    // four: split from both ends.
    csv.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let n = f.len();
            let mut r = vec![f[0].to_string(), f[1].to_string()];
            r.push(f[2..n - 5].join(","));
            r.extend(f[n - 5..].iter().map(|s| s.to_string()));
            r
        })
        .collect()
}

#[test]
fn batch_goes_on_past_bad_files_and_summarises_every_one() {
    let d = tempfile::tempdir().unwrap();
    let (inp, out) = (d.path().join("in"), d.path().join("out"));
    std::fs::create_dir(&inp).unwrap();
    inputs(&inp);
    let a = unfold()
        .args(["batch"])
        .arg(&inp)
        .arg(&out)
        .args(["--jobs", "2", "--method", "lscm", "-q"])
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("2 of 4 files failed"), "{err}");
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let r = rows(&csv);
    // Sorted by name; the .txt file is not a mesh.
    let names: Vec<String> = r
        .iter()
        .map(|x| {
            Path::new(&x[0])
                .file_name()
                .unwrap()
                .to_string_lossy()
                .to_string()
        })
        .collect();
    assert_eq!(names, ["a.obj", "b.obj", "broken.obj", "tet.obj"]);
    let status: Vec<&str> = r.iter().map(|x| x[1].as_str()).collect();
    assert_eq!(status, ["ok", "ok", "failed", "failed"]);
    assert!(
        r[2][2].contains("broken.obj") && r[2][2].contains(":2"),
        "{:?}",
        r[2]
    );
    assert!(r[3][2].contains("closed"), "{:?}", r[3]);
    // The good ones: faces of the demo mesh, an energy, no flips; identical outputs.
    for x in &r[..2] {
        assert_eq!(x[3], "9024");
        assert!(x[5].parse::<f64>().unwrap() > 0.0);
        assert_eq!(x[6], "0");
    }
    let (oa, ob) = (
        std::fs::read(out.join("a.obj")).unwrap(),
        std::fs::read(out.join("b.obj")).unwrap(),
    );
    assert_eq!(oa, ob);
    assert!(!out.join("broken.obj").exists());
    // The JSON summary says the same.
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        (j["files"].as_u64(), j["failed"].as_u64()),
        (Some(4), Some(2))
    );
    assert_eq!(j["results"][0]["status"], "ok");
    assert_eq!(j["results"][3]["status"], "failed");
}

#[test]
fn batch_atlas_of_good_files_exits_zero() {
    let d = tempfile::tempdir().unwrap();
    let (inp, out) = (d.path().join("in"), d.path().join("out"));
    std::fs::create_dir(&inp).unwrap();
    std::fs::write(inp.join("a.obj"), DEMO).unwrap();
    std::fs::write(
        inp.join("tet.off"),
        "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 2 0 3\n",
    )
    .unwrap();
    unfold()
        .args(["batch"])
        .arg(&inp)
        .arg(&out)
        .args(["--mode", "atlas", "-q", "--resolution", "256"])
        .assert()
        .success();
    let r = rows(&std::fs::read_to_string(out.join("summary.csv")).unwrap());
    assert_eq!(r.len(), 2);
    assert!(r.iter().all(|x| x[1] == "ok" && x[6] == "0"), "{r:?}");
    // OFF has no UVs: its atlas is written as OBJ beside the name.
    assert!(out.join("tet.off.obj").is_file() && out.join("a.obj").is_file());
}

#[test]
fn a_run_past_its_timeout_is_stopped_and_recorded() {
    let d = tempfile::tempdir().unwrap();
    let (inp, out) = (d.path().join("in"), d.path().join("out"));
    std::fs::create_dir(&inp).unwrap();
    std::fs::write(inp.join("a.obj"), DEMO).unwrap();
    // Thousands of ARAP iterations with no tolerance take far longer than 0.2 s.
    let t = std::time::Instant::now();
    unfold()
        .args(["batch"])
        .arg(&inp)
        .arg(&out)
        .args([
            "--timeout",
            "0.2",
            "-q",
            "--iterations",
            "100000",
            "--tol",
            "0",
        ])
        .timeout(std::time::Duration::from_secs(60))
        .assert()
        .failure();
    assert!(t.elapsed().as_secs() < 60);
    let r = rows(&std::fs::read_to_string(out.join("summary.csv")).unwrap());
    assert_eq!(r[0][1], "timeout", "{r:?}");
    assert!(!out.join("a.obj").exists());
}

#[test]
fn bad_batch_options_fail_before_any_file_runs() {
    let d = tempfile::tempdir().unwrap();
    let (inp, out) = (d.path().join("in"), d.path().join("out"));
    std::fs::create_dir(&inp).unwrap();
    std::fs::write(inp.join("a.obj"), DEMO).unwrap();
    for bad in [
        &["--no-such-option"][..],
        &["--report", "x.json"],
        &["-o", "x.obj"],
        &["--preview", "x.png"],
    ] {
        let a = unfold()
            .args(["batch"])
            .arg(&inp)
            .arg(&out)
            .args(bad)
            .assert()
            .failure();
        let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
        assert!(err.contains("batch options"), "{err}");
        assert!(!out.join("summary.csv").exists());
    }
    // The output folder may not be the input folder.
    let a = unfold()
        .args(["batch"])
        .arg(&inp)
        .arg(&inp)
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("never overwrites"), "{err}");
}

#[test]
fn two_inputs_with_one_output_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let (inp, out) = (d.path().join("in"), d.path().join("out"));
    std::fs::create_dir(&inp).unwrap();
    let off = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    std::fs::write(inp.join("a.off"), off).unwrap();
    std::fs::write(
        inp.join("a.off.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let a = unfold()
        .args(["batch"])
        .arg(&inp)
        .arg(&out)
        .arg("-q")
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("would both be written"), "{err}");
    assert!(!out.join("summary.csv").exists());
}
