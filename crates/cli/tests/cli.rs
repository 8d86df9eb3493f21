//! The `sarcoach` binary end to end: determinism across two processes, resume, bad input.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    missing_docs,
    clippy::needless_range_loop
)]

use std::path::Path;
use std::process::Command;

fn sarcoach(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sarcoach"))
        .args(args)
        .env("SARCOACH_PARAMS_DIR", sarcoach_config::source_dir())
        .output()
        .unwrap()
}

fn sorted_lines(p: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    v.sort();
    v
}

#[test]
fn two_runs_with_the_same_seeds_write_identical_episodes() {
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    for out in [&a, &b] {
        let o = sarcoach(&[
            "run",
            "--task",
            "multi-goal",
            "--density",
            "0.2",
            "--seeds",
            "2",
            "--maps",
            "4",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(stdout.contains("| Method | Success | Collision | Battery depletion | Timeout | Steps to success | Return |"), "{stdout}");
    }
    let la = sorted_lines(&a.join("episodes.jsonl"));
    assert_eq!(la.len(), 8);
    assert_eq!(la, sorted_lines(&b.join("episodes.jsonl")));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("run.json")).unwrap()).unwrap();
    assert!(
        run["git_commit"].is_string() && run["params"]["advisor"]["clearance"]["r_stop_m"] == 1.0
    );
}

/// Every episode line counts its steps by eq. (10) component and by relation to the advice: an
/// arbitrated learner's components add up to its steps; the others are never arbitrated. (π_rec's
/// action is not always in the recommended region: the turn per step is bounded, and it falls
/// back to π_safe when its projection is avoided.)
#[test]
fn episode_lines_count_components_and_advice() {
    let d = tempfile::tempdir().unwrap();
    for method in ["hsac", "hdqn", "advisor-only", "sac"] {
        let out = d.path().join(method);
        let o = sarcoach(&[
            "run",
            "--task",
            "moving-target",
            "--method",
            method,
            "--seeds",
            "1",
            "--maps",
            "3",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        for line in sorted_lines(&out.join("episodes.jsonl")) {
            let v: serde_json::Value = serde_json::from_str(&line).unwrap();
            let a = &v["actions"];
            let n = |k: &str| {
                a[k].as_u64()
                    .unwrap_or_else(|| panic!("{method}: no `{k}` in {a}"))
            };
            let steps = v["steps"].as_u64().unwrap();
            let arbitrated = n("recommend") + n("safe") + n("explore");
            if method.starts_with('h') {
                assert_eq!(arbitrated, steps, "{method}: {a}");
            } else {
                assert_eq!(arbitrated, 0, "{method}: {a}");
            }
            assert!(
                n("in_recommended") <= steps
                    && n("in_avoided") <= steps
                    && n("emergency") + n("avoidance") <= steps,
                "{method}: {a}"
            );
        }
    }
}

#[test]
fn resume_skips_finished_episodes_and_survives_a_truncated_line() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("r");
    let args = |maps: &'static str| {
        vec![
            "run".to_string(),
            "--task".into(),
            "moving-target".into(),
            "--seeds".into(),
            "1".into(),
            "--maps".into(),
            maps.into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ]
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
    let lines: Vec<String> = sorted_lines(&out.join("episodes.jsonl"))
        .into_iter()
        .filter(|l| l.ends_with('}'))
        .collect();
    assert_eq!(lines.len(), 5, "3 kept + 2 new");
    assert!(first.iter().all(|l| lines.contains(l)));
}

#[test]
fn bad_input_gets_a_clear_error() {
    let o = sarcoach(&[
        "run",
        "--density",
        "0.7",
        "--seeds",
        "1",
        "--maps",
        "1",
        "--out",
        "/tmp/sarcoach-never",
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("obstacle_density"), "{e}");
    let o = sarcoach(&["map", "--out", "/tmp/x.bmp"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains(".png or .svg"));
    let o = sarcoach(&["run", "--params-file", "/nonexistent.yaml"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("/nonexistent.yaml"), "{e}");
    // The cause once, not twice.
    assert_eq!(e.matches("No such file or directory").count(), 1, "{e}");
    // A negative number is a value, refused by its range, not an unknown option.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let out = out.to_str().unwrap();
    let o = sarcoach(&[
        "run",
        "--density",
        "-0.1",
        "--seeds",
        "1",
        "--maps",
        "1",
        "--out",
        out,
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("obstacle_density") && !e.contains("unexpected argument"),
        "{e}"
    );
    // Huge values print as numbers a person can read.
    let o = sarcoach(&[
        "run",
        "--target-speed",
        "1e308",
        "--seeds",
        "1",
        "--maps",
        "1",
        "--out",
        out,
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("scenario.target_speed_mps = 1e308"),
        "{e}"
    );
    // A method that no unit of the outputs asked for has is named (it used to run nothing, exit 0).
    let o = sarcoach(&[
        "reproduce",
        "--preset",
        "smoke",
        "--only",
        "table2",
        "--methods",
        "sac-shield",
        "--out",
        out,
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && e.contains("no unit of these outputs has method `sac-shield`")
            && e.contains("hsac"),
        "{e}"
    );
    // Nothing to run is an error, not an empty table with exit 0; so is a seed range past u64.
    for args in [
        &["--seeds", "0"][..],
        &["--maps", "0"],
        &["--first-seed", "18446744073709551615", "--seeds", "2"],
    ] {
        let mut a = vec!["run", "--method", "advisor-only", "--out", out];
        a.extend_from_slice(args);
        let o = sarcoach(&a);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(
            e.contains(args[0]) || e.contains(&args[0][2..]),
            "{args:?}: {e}"
        );
    }
    assert!(
        !dir.path().join("never").exists(),
        "a refused run must write nothing"
    );
}

#[test]
fn map_draws_png_and_svg() {
    let d = tempfile::tempdir().unwrap();
    for name in ["m.png", "m.svg"] {
        let p = d.path().join(name);
        let o = sarcoach(&[
            "map",
            "--task",
            "moving-target",
            "--seed",
            "1",
            "--out",
            p.to_str().unwrap(),
            "--size-px",
            "200",
        ]);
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

/// Every method in every regime at smoke size: the outputs exist and parse, and the union of
/// two shards, merged, renders exactly the tables of the unsharded run.
#[test]
fn reproduce_smoke_every_output_and_shards_merge_to_the_same_tables() {
    let d = tempfile::tempdir().unwrap();
    let full = d.path().join("full");
    let o = sarcoach(&[
        "reproduce",
        "--preset",
        "smoke",
        "--jobs",
        "2",
        "--out",
        full.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "fig1.csv",
        "table2.csv",
        "table3.csv",
        "table4.csv",
        "table5.csv",
        "table6.csv",
        "tables.md",
        "run.json",
        "fig1.svg",
        "fig1.png",
        "fig2.svg",
        "fig2.png",
    ] {
        let len = std::fs::metadata(full.join(f))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(len > 0, "{f} missing or empty");
    }
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(full.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let methods: std::collections::HashSet<String> = lines
        .iter()
        .map(|r| {
            r["episode"]["method"]
                .as_str()
                .or(r["method"].as_str())
                .unwrap()
                .to_string()
        })
        .collect();
    for m in [
        "dqn",
        "hdqn",
        "sac",
        "hsac",
        "hsac-no-maer",
        "advisor-only",
        "planner",
    ] {
        assert!(methods.contains(m), "{m} did not run: {methods:?}");
    }
    let trains: Vec<&serde_json::Value> = lines.iter().filter(|r| r["kind"] == "train").collect();
    assert!(
        !trains.is_empty()
            && trains
                .iter()
                .all(|t| !t["evaluations"].as_array().unwrap().is_empty())
    );
    // Table II has the paper's four rows and the planner's; CSV rows parse as numbers.
    let t2 = std::fs::read_to_string(full.join("table2.csv")).unwrap();
    assert_eq!(t2.lines().count(), 6, "{t2}");
    assert!(t2.contains("Planner (full map)"), "{t2}");
    for row in t2.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        assert!(cells[1].parse::<f64>().is_ok(), "{row}");
    }
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(full.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["preset"]["name"], "smoke");

    // Two shards, then merge.
    let (s0, s1, merged) = (
        d.path().join("s0"),
        d.path().join("s1"),
        d.path().join("merged"),
    );
    for (s, dir) in [("0/2", &s0), ("1/2", &s1)] {
        let o = sarcoach(&[
            "reproduce",
            "--preset",
            "smoke",
            "--shard",
            s,
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (n0, n1) = (
        sorted_lines(&s0.join("runs.jsonl")).len(),
        sorted_lines(&s1.join("runs.jsonl")).len(),
    );
    assert!(
        n0 > 0 && n1 > 0 && n0 + n1 == lines.len(),
        "{n0} + {n1} vs {}",
        lines.len()
    );
    let o = sarcoach(&[
        "merge",
        "--preset",
        "smoke",
        "--out",
        merged.to_str().unwrap(),
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        sorted_lines(&merged.join("runs.jsonl")),
        sorted_lines(&full.join("runs.jsonl"))
    );
    for t in [
        "fig1.csv",
        "table2.csv",
        "table3.csv",
        "table4.csv",
        "table5.csv",
        "table6.csv",
    ] {
        assert_eq!(
            std::fs::read_to_string(merged.join(t)).unwrap(),
            std::fs::read_to_string(full.join(t)).unwrap(),
            "{t}"
        );
    }
    // A rerun finds everything done and changes nothing, provenance and timing included.
    let read = |f: &str| std::fs::read_to_string(full.join(f)).unwrap();
    let before = (read("runs.jsonl"), read("run.json"), read("timing.json"));
    let o = sarcoach(&[
        "reproduce",
        "--preset",
        "smoke",
        "--out",
        full.to_str().unwrap(),
        "--jobs",
        "1",
    ]);
    assert!(o.status.success());
    assert_eq!(
        (read("runs.jsonl"), read("run.json"), read("timing.json")),
        before
    );
    // Bad shard and output names are refused with a message.
    let o = sarcoach(&[
        "reproduce",
        "--preset",
        "smoke",
        "--shard",
        "2/2",
        "--out",
        full.to_str().unwrap(),
    ]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--shard 2/2"));
    let o = sarcoach(&[
        "reproduce",
        "--preset",
        "smoke",
        "--only",
        "table7",
        "--out",
        full.to_str().unwrap(),
    ]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("table7"));
}

#[test]
fn train_saves_a_checkpoint_that_resumes_and_refuses_another_method() {
    let d = tempfile::tempdir().unwrap();
    let (a, b, c) = (d.path().join("a"), d.path().join("b"), d.path().join("c"));
    let (split, whole) = (d.path().join("split.jsonl"), d.path().join("whole.jsonl"));
    let small = ["--task", "moving-target", "--density", "0.1"];
    let mut args = vec![
        "train",
        "--method",
        "hdqn",
        "--episodes",
        "2",
        "--save",
        a.to_str().unwrap(),
        "--episodes-out",
        split.to_str().unwrap(),
    ];
    args.extend(small);
    let o = sarcoach(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::metadata(a.join("model.safetensors"))
            .unwrap()
            .len()
            > 100_000,
        "two 256-unit Q-networks and Adam moments"
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(meta["episodes"], 2);
    assert_eq!(meta["params"]["learner"]["training"]["batch_size"], 256);
    let steps = meta["counters"]["env_steps"].as_u64().unwrap();
    // Every transition so far is in the replay file (the capacity is far larger).
    assert_eq!(meta["replay"]["len"].as_u64(), Some(steps));
    assert!(
        std::fs::metadata(a.join("replay.safetensors"))
            .unwrap()
            .len()
            > steps * 2 * 4 * 40,
        "obs and next_obs of {steps} transitions"
    );
    let mut args = vec![
        "train",
        "--method",
        "hdqn",
        "--episodes",
        "1",
        "--load",
        a.to_str().unwrap(),
        "--save",
        b.to_str().unwrap(),
        "--episodes-out",
        split.to_str().unwrap(),
    ];
    args.extend(small);
    let o = sarcoach(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("resumed hdqn after 2 episodes"));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(meta["episodes"], 3);
    assert!(
        meta["counters"]["env_steps"].as_u64().unwrap() > steps,
        "counters continue from the checkpoint"
    );
    // Stopped after 2 episodes and resumed = never stopped: the same episodes, the same learner.
    let mut args = vec![
        "train",
        "--method",
        "hdqn",
        "--episodes",
        "3",
        "--save",
        c.to_str().unwrap(),
        "--episodes-out",
        whole.to_str().unwrap(),
    ];
    args.extend(small);
    let o = sarcoach(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |p: &Path| std::fs::read_to_string(p).unwrap();
    assert_eq!(
        read(&split),
        read(&whole),
        "resumed training differs from the uninterrupted run"
    );
    assert!(
        meta["counters"]["updates"].as_u64().unwrap() > 0,
        "the resumed episode learned from the restored replay"
    );
    let counters = |p: &Path| {
        serde_json::from_str::<serde_json::Value>(&read(&p.join("checkpoint.json"))).unwrap()["counters"].clone()
    };
    assert_eq!(counters(&b), counters(&c));
    assert_eq!(
        std::fs::read(b.join("model.safetensors")).unwrap(),
        std::fs::read(c.join("model.safetensors")).unwrap()
    );
    let mut args = vec![
        "train",
        "--method",
        "hsac",
        "--episodes",
        "1",
        "--load",
        a.to_str().unwrap(),
        "--save",
        b.to_str().unwrap(),
    ];
    args.extend(small);
    let o = sarcoach(&args);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("a hdqn checkpoint, not hsac"), "{err}");
}

/// Ctrl-C during `sarcoach train` finishes the episode, saves the checkpoint of every episode
/// printed so far, and says how to go on.
#[test]
fn train_saves_on_sigint_and_says_how_to_go_on() {
    use std::io::BufRead;
    let d = tempfile::tempdir().unwrap();
    let ck = d.path().join("ck");
    let mut child = Command::new(env!("CARGO_BIN_EXE_sarcoach"))
        .args([
            "train",
            "--method",
            "hdqn",
            "--task",
            "moving-target",
            "--density",
            "0.1",
            "--episodes",
            "400",
            "--save",
            ck.to_str().unwrap(),
        ])
        .env("SARCOACH_PARAMS_DIR", sarcoach_config::source_dir())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
    let mut printed = 0u64;
    while printed < 2 {
        let l = lines
            .next()
            .expect("train ended before two episodes")
            .unwrap();
        printed += u64::from(l.starts_with("episode "));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    printed += lines
        .map_while(Result::ok)
        .filter(|l| l.starts_with("episode "))
        .count() as u64;
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains(&format!("interrupted after {printed} episodes")) && err.contains("--load"),
        "{err}"
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ck.join("checkpoint.json")).unwrap())
            .unwrap();
    assert_eq!(meta["episodes"].as_u64(), Some(printed));
}

/// A run records the commit the binary was built from, even when started outside any checkout
/// (it used to ask git in the current directory, which gave another repository's or none).
#[test]
fn a_run_records_the_commit_it_was_built_from_wherever_it_runs() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let head = Command::new("git")
        .args(["-C", root, "rev-parse", "HEAD"])
        .output()
        .unwrap();
    let head = String::from_utf8_lossy(&head.stdout).trim().to_string();
    let d = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_sarcoach"))
        .args([
            "run",
            "--task",
            "multi-goal",
            "--seeds",
            "1",
            "--maps",
            "1",
            "--out",
            "out",
        ])
        .current_dir(d.path())
        .env("SARCOACH_PARAMS_DIR", sarcoach_config::source_dir())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("out/run.json")).unwrap())
            .unwrap();
    let commit = run["git_commit"].as_str().unwrap();
    assert_eq!(head.len(), 40, "the source tree is a git checkout");
    assert!(
        commit == head || commit == format!("{head}-dirty"),
        "recorded {commit}, built from {head}"
    );
}

/// `sarcoach evaluate` flies the shipped policy frozen: on the test maps under its own execution
/// it gives exactly the campaign's frozen evaluation (the records of `results/paper/runs.jsonl`
/// for that unit, map by map); on the validation maps the collision shield never executes an
/// action in A_avoid's collision part, and the learner alone is never arbitrated; a rerun resumes
/// and adds nothing; a policy directory that is not one is refused by name.
#[test]
fn evaluate_reproduces_the_campaign_and_flies_each_execution() {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let policy = root.join("results/policy/hsac-moving-target");
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("test");
    let maps = 12;
    let o = sarcoach(&[
        "evaluate",
        "--policy",
        policy.to_str().unwrap(),
        "--map-set",
        "test",
        "--maps",
        &maps.to_string(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The campaign's records of the exported unit after 1000 episodes.
    let runs = std::fs::read_to_string(root.join("results/paper/runs.jsonl")).unwrap();
    let unit = runs
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|r| r["method"] == "hsac" && r["seed"] == 2)
        .expect("HSAC seed 2 in the campaign");
    let eval = unit["evaluations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["after_episodes"] == 1000)
        .unwrap();
    let mut got: Vec<serde_json::Value> = sorted_lines(&out.join("episodes.jsonl"))
        .iter()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    got.sort_by_key(|l| l["episode"]["map"].as_u64());
    assert_eq!(got.len(), maps);
    for (g, want) in got.iter().zip(eval["episodes"].as_array().unwrap()) {
        let e = &g["episode"];
        assert_eq!(g["execution"], "arbitrated");
        for k in ["map", "world_seed", "outcome", "steps", "return"] {
            assert_eq!(e[k], want[k], "map {}: {k}", e["map"]);
        }
    }
    let val = d.path().join("val");
    let args = [
        "evaluate",
        "--policy",
        policy.to_str().unwrap(),
        "--advisor",
        "--execution",
        "learner,collision-shield",
        "--maps",
        "4",
        "--out",
        val.to_str().unwrap(),
    ];
    let o = sarcoach(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lines = sorted_lines(&val.join("episodes.jsonl"));
    assert_eq!(lines.len(), 12);
    for l in &lines {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        let a = &v["episode"]["actions"];
        assert_eq!(v["map_set"], "validation");
        assert_ne!(v["episode"]["world_seed"], got[0]["episode"]["world_seed"]);
        match v["execution"].as_str() {
            Some("learner") => assert_eq!(
                a["recommend"].as_u64().unwrap()
                    + a["safe"].as_u64().unwrap()
                    + a["explore"].as_u64().unwrap(),
                0,
                "{a}"
            ),
            Some("collision-shield") => assert_eq!(a["recommend"], 0, "{a}"),
            None => assert_eq!(v["policy"], "advisor-only"),
            other => panic!("execution {other:?}"),
        }
    }
    let summary = std::fs::read_to_string(val.join("summary.md")).unwrap();
    assert!(
        summary.contains("| HSAC | learner |")
            && summary.contains("| HSAC | collision-shield |")
            && summary.contains("| Advisor-only | – |"),
        "{summary}"
    );
    let o = sarcoach(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(sorted_lines(&val.join("episodes.jsonl")), lines);
    let o = sarcoach(&[
        "evaluate",
        "--policy",
        d.path().to_str().unwrap(),
        "--out",
        val.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("checkpoint.json"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = sarcoach(&[
        "evaluate",
        "--policy",
        policy.to_str().unwrap(),
        "--execution",
        "shield",
        "--out",
        val.to_str().unwrap(),
    ]);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("unknown execution `shield`"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The full-map planner flies both missions to success on every one of a handful of worlds at the
/// densest setting, never touching an obstacle, with the vehicle's own limits (the simulator
/// judges it exactly as any policy); `map` draws it.
#[test]
fn the_planner_succeeds_where_the_map_allows() {
    let d = tempfile::tempdir().unwrap();
    for task in ["multi-goal", "moving-target"] {
        let out = d.path().join(task);
        let o = sarcoach(&[
            "run",
            "--task",
            task,
            "--method",
            "planner",
            "--density",
            "0.3",
            "--seeds",
            "2",
            "--maps",
            "6",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        for line in sorted_lines(&out.join("episodes.jsonl")) {
            let v: serde_json::Value = serde_json::from_str(&line).unwrap();
            assert_eq!(v["outcome"], "success", "{task}: {line}");
            assert_eq!(v["updates"], 0);
        }
    }
    let png = d.path().join("p.png");
    let o = sarcoach(&[
        "map",
        "--task",
        "multi-goal",
        "--method",
        "planner",
        "--out",
        png.to_str().unwrap(),
        "--size-px",
        "200",
    ]);
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).contains("Success"),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The jump-start hand-over: a training episode shorter than h is the advisor-only policy's own
/// flight in the same world (outcome, steps and return exactly), learned from; a run stopped and
/// resumed goes on exactly as the uninterrupted one, schedule included; a resumed jump-start run
/// without its schedule is refused.
#[test]
fn jump_start_hands_over_from_the_advisor_and_resumes_exactly() {
    let d = tempfile::tempdir().unwrap();
    let adv = d.path().join("adv");
    let o = sarcoach(&[
        "run",
        "--method",
        "advisor-only",
        "--seeds",
        "8",
        "--maps",
        "1",
        "--out",
        adv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let h: u64 = std::fs::read_to_string(sarcoach_config::source_dir().join("coaching.yaml"))
        .unwrap()
        .lines()
        .find_map(|l| l.trim().strip_prefix("initial_steps:"))
        .unwrap()
        .split('#')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    let short: serde_json::Value = sorted_lines(&adv.join("episodes.jsonl"))
        .iter()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|e| e["steps"].as_u64().unwrap() < h)
        .expect("an advisor flight shorter than h");
    let seed = short["seed"].as_u64().unwrap().to_string();
    let train = |dir: &Path, n: &str, load: Option<&Path>| {
        let mut args = vec![
            "train",
            "--method",
            "sac-jsrl",
            "--seed",
            &seed,
            "--episodes",
            n,
            "--save",
            dir.to_str().unwrap(),
        ];
        if let Some(l) = load {
            args.extend(["--load", l.to_str().unwrap()]);
        }
        let o = sarcoach(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| l.starts_with("episode"))
            .map(String::from)
            .collect::<Vec<_>>()
    };
    let (whole, half) = (d.path().join("whole"), d.path().join("half"));
    let all = train(&whole, "3", None);
    let first = format!(
        "episode 0: {} after {} steps, return {:.1}, ",
        match short["outcome"].as_str().unwrap() {
            "success" => "Success",
            "collision" => "Collision",
            "battery_depleted" => "BatteryDepleted",
            _ => "Timeout",
        },
        short["steps"],
        short["return"].as_f64().unwrap()
    );
    assert!(all[0].starts_with(&first), "{} vs {first}", all[0]);
    assert!(
        !all[0].ends_with(" 0 updates"),
        "the guided steps are learned from: {}",
        all[0]
    );
    let mut resumed = train(&half, "1", None);
    resumed.extend(train(&half, "2", Some(&half)));
    assert_eq!(resumed, all);
    for f in ["model.safetensors", "replay.safetensors", "jump_start.json"] {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(half.join(f)).unwrap(),
            "{f}"
        );
    }
    std::fs::remove_file(half.join("jump_start.json")).unwrap();
    let o = sarcoach(&[
        "train",
        "--method",
        "sac-jsrl",
        "--episodes",
        "1",
        "--load",
        half.to_str().unwrap(),
        "--save",
        half.to_str().unwrap(),
    ]);
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("jump_start.json"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The guided learners (docs/design.md §L11, §L12): each keeps the coaching values it started
/// with beside its checkpoint; a run stopped and resumed goes on exactly as the uninterrupted one
/// (the cloning learner's replay holds the advisor's action beside the executed one); an
/// evaluation flies the policy with the saved values and refuses it without them; a
/// no-pretraining deployment refuses the method.
#[test]
fn guided_learners_keep_their_coaching_values_and_resume_exactly() {
    let d = tempfile::tempdir().unwrap();
    for method in ["sac-bc", "sac-residual"] {
        let train = |dir: &Path, n: &str, load: Option<&Path>| {
            let mut args = vec![
                "train",
                "--method",
                method,
                "--seed",
                "3",
                "--episodes",
                n,
                "--save",
                dir.to_str().unwrap(),
            ];
            if let Some(l) = load {
                args.extend(["--load", l.to_str().unwrap()]);
            }
            let o = sarcoach(&args);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .filter(|l| l.starts_with("episode"))
                .map(String::from)
                .collect::<Vec<_>>()
        };
        let (whole, half) = (
            d.path().join(format!("{method}-whole")),
            d.path().join(format!("{method}-half")),
        );
        let all = train(&whole, "3", None);
        let mut resumed = train(&half, "1", None);
        resumed.extend(train(&half, "2", Some(&half)));
        assert_eq!(resumed, all, "{method}");
        for f in ["model.safetensors", "replay.safetensors", "guidance.json"] {
            assert_eq!(
                std::fs::read(whole.join(f)).unwrap(),
                std::fs::read(half.join(f)).unwrap(),
                "{method}: {f}"
            );
        }
        let saved: serde_json::Value =
            serde_json::from_slice(&std::fs::read(whole.join("guidance.json")).unwrap()).unwrap();
        let shipped =
            std::fs::read_to_string(sarcoach_config::source_dir().join("coaching.yaml")).unwrap();
        let scale = shipped
            .lines()
            .find_map(|l| l.trim().strip_prefix("scale:"))
            .unwrap()
            .split('#')
            .next()
            .unwrap()
            .trim()
            .parse::<f64>()
            .unwrap();
        assert_eq!(saved["residual"]["scale"].as_f64(), Some(scale));
        let evaluate = |out: &str| {
            sarcoach(&[
                "evaluate",
                "--policy",
                whole.to_str().unwrap(),
                "--map-set",
                "validation",
                "--maps",
                "1",
                "--jobs",
                "1",
                "--out",
                d.path().join(out).to_str().unwrap(),
            ])
        };
        let o = evaluate(&format!("{method}-eval"));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::remove_file(whole.join("guidance.json")).unwrap();
        let o = evaluate(&format!("{method}-eval2"));
        assert!(
            !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("guidance.json"),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let o = sarcoach(&[
            "run",
            "--method",
            method,
            "--seeds",
            "1",
            "--maps",
            "1",
            "--out",
            d.path().join(format!("{method}-run")).to_str().unwrap(),
        ]);
        assert!(
            !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("guided learner"),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}
