//! The `sarcoach` binary end to end: determinism across two processes, resume, bad input.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs, clippy::needless_range_loop)]

use std::path::Path;
use std::process::Command;

fn sarcoach(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sarcoach"))
        .args(args)
        .env("SARCOACH_PARAMS_DIR", concat!(env!("CARGO_MANIFEST_DIR"), "/../../params"))
        .output()
        .unwrap()
}

fn sorted_lines(p: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_to_string(p).unwrap().lines().map(String::from).collect();
    v.sort();
    v
}

#[test]
fn two_runs_with_the_same_seeds_write_identical_episodes() {
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    for out in [&a, &b] {
        let o = sarcoach(&["run", "--task", "multi-goal", "--density", "0.2", "--seeds", "2", "--maps", "4", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(stdout.contains("| Method | Success | Collision | Battery depletion | Timeout | Steps to success | Return |"), "{stdout}");
    }
    let la = sorted_lines(&a.join("episodes.jsonl"));
    assert_eq!(la.len(), 8);
    assert_eq!(la, sorted_lines(&b.join("episodes.jsonl")));
    let run: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(a.join("run.json")).unwrap()).unwrap();
    assert!(run["git_commit"].is_string() && run["params"]["advisor"]["clearance"]["r_stop_m"] == 1.0);
}

#[test]
fn resume_skips_finished_episodes_and_survives_a_truncated_line() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("r");
    let args = |maps: &'static str| {
        vec!["run".to_string(), "--task".into(), "moving-target".into(), "--seeds".into(), "1".into(), "--maps".into(), maps.into(), "--out".into(), out.to_str().unwrap().into()]
    };
    let run = |a: Vec<String>| sarcoach(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(run(args("3")).status.success());
    let first = sorted_lines(&out.join("episodes.jsonl"));
    // Simulate a kill mid-write, then extend the sweep to 5 maps.
    let mut text = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    text.push_str("{\"task\":\"moving-ta");
    std::fs::write(out.join("episodes.jsonl"), text).unwrap();
    let o = run(args("5"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lines: Vec<String> = sorted_lines(&out.join("episodes.jsonl")).into_iter().filter(|l| l.ends_with('}')).collect();
    assert_eq!(lines.len(), 5, "3 kept + 2 new");
    assert!(first.iter().all(|l| lines.contains(l)));
}

#[test]
fn bad_input_gets_a_clear_error() {
    let o = sarcoach(&["run", "--density", "0.7", "--seeds", "1", "--maps", "1", "--out", "/tmp/sarcoach-never"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("obstacle_density"), "{e}");
    let o = sarcoach(&["map", "--out", "/tmp/x.bmp"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains(".png or .svg"));
    let o = sarcoach(&["run", "--params-file", "/nonexistent.yaml"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent.yaml"));
}

#[test]
fn map_draws_png_and_svg() {
    let d = tempfile::tempdir().unwrap();
    for name in ["m.png", "m.svg"] {
        let p = d.path().join(name);
        let o = sarcoach(&["map", "--task", "moving-target", "--seed", "1", "--out", p.to_str().unwrap(), "--size-px", "200"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&p).unwrap();
        assert!(bytes.len() > 500);
        if name.ends_with("png") {
            assert_eq!(&bytes[..4], b"\x89PNG");
        } else {
            assert!(String::from_utf8_lossy(&bytes).contains("<svg"));
        }
    }
}
