//! `launch_scripts/slurm_paper.sh` run under Slurm: a one-node cluster started by the
//! test (Debian's slurm-wlm and munge, `slurm_cluster.sh`) in a private network namespace with only
//! loopback, the script submitted as a job array of 3 shards over the smoke preset, then its merge
//! job; the merged tables must equal those of an unsharded run byte for byte.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use sarcoach_tests::{Need, can_run};
use std::path::Path;
use std::process::Command;

#[test]
fn the_slurm_job_array_and_its_merge_give_the_unsharded_tables() {
    if !can_run(&[Need::Slurm, Need::Netns]) {
        return;
    }
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .canonicalize()
        .unwrap();
    let bin = env!("CARGO_BIN_EXE_sarcoach");
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("cluster");
    let o = Command::new("unshare")
        .arg("-n")
        .arg("bash")
        .arg(root.join("crates/cli/tests/slurm_cluster.sh"))
        .arg(&t)
        .arg(&root)
        .arg(bin)
        .env("SARCOACH_PARAMS_DIR", root.join("params"))
        .output()
        .unwrap();
    let log = |f: &str| std::fs::read_to_string(t.join(f)).unwrap_or_default();
    let text = format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}\nslurmctld.log:\n{}\nmerge.out:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
        log("slurmctld.log")
            .lines()
            .rev()
            .take(20)
            .collect::<Vec<_>>()
            .join("\n"),
        log("merge.out")
    );
    assert!(o.status.success(), "{text}");
    // Each shard ran as a task of the array (its own Slurm log), the merge after all three.
    let stdout = String::from_utf8_lossy(&o.stdout);
    let job: String = stdout
        .lines()
        .find_map(|l| l.strip_prefix("array "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap_or_else(|| panic!("{text}"))
        .to_string();
    for i in 0..3 {
        assert!(
            t.join(format!("slurm-{job}_{i}.out")).exists(),
            "task {i} of array {job} left no log: {text}"
        );
        assert!(
            t.join(format!("out/shard-{i}/runs.jsonl")).exists(),
            "shard {i}: {text}"
        );
    }
    let whole = dir.path().join("whole");
    let u = Command::new(bin)
        .args(["reproduce", "--preset", "smoke", "--out"])
        .arg(&whole)
        .env("SARCOACH_PARAMS_DIR", root.join("params"))
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(u.status.success(), "{}", String::from_utf8_lossy(&u.stderr));
    let mut compared = 0;
    for entry in std::fs::read_dir(&whole).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if name.ends_with(".md") || name.ends_with(".csv") {
            let (a, b) = (
                std::fs::read(whole.join(&name)).unwrap(),
                std::fs::read(t.join("out").join(&name)).unwrap_or_default(),
            );
            assert!(
                a == b,
                "{name}: the merged Slurm run differs from the unsharded one\n{text}"
            );
            compared += 1;
        }
    }
    assert!(compared >= 10, "{compared} tables compared");
}
