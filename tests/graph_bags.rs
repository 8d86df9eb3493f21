//! Bags: what `launch_scripts/record.sh` records reads back with `rosbags` (an independent
//! reader) and with `sarcoach map --bag`; a killed recorder's bag is reindexed with only its last
//! flush period lost. Real processes over real DDS on loopback, each run in its own network
//! namespace (`sarcoach_tests::harness`).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use sarcoach_tests::harness::{Net, bin, lines, python, root, secs, serial, text};
use sarcoach_tests::{Need, can_run};
use serde_json::{Value, json};
use std::path::Path;
use std::process::{Command, Output};

/// `read_bag.py BAG` (with `--odom`: every odometry sample too), run by the test's Python.
fn read_bag(bag: &Path, odom: bool) -> Output {
    let mut c = Command::new(python());
    c.arg(root().join("tests/peers/read_bag.py")).arg(bag);
    if odom {
        c.arg("--odom");
    }
    c.output().unwrap()
}

/// The distinct stamps of a topic in `read_bag.py`'s summary are evenly spaced (to 1 ns of
/// rounding): lockstep stamps step `k` at `k·dt`, so no step between the first and last is missing.
fn assert_no_step_missing(t: &Value, topic: &str) {
    let gap = t["gap_ns"]
        .as_array()
        .unwrap_or_else(|| panic!("{topic}: fewer than two stamps: {t}"));
    let (lo, hi) = (gap[0].as_u64().unwrap(), gap[1].as_u64().unwrap());
    assert!(
        lo > 0 && hi - lo <= 1,
        "{topic}: a step missing (gaps {lo}..{hi} ns): {t}"
    );
}

/// A bag recorded during a run is read back by `rosbags` with the expected topics and types,
/// every step once or more (republished copies identical), custom Advice and MissionState and the
/// advisor's markers included.
#[test]
fn recorded_bag_reads_back_with_rosbags() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(30);
    let (run, bag) = (net.file("run"), net.file("bag"));
    let mut c = net.command(root().join("launch_scripts/record.sh"));
    c.args([
        "--no-isolate",
        "--task",
        "multi-goal",
        "--method",
        "advisor-only",
        "--episodes",
        "1",
        "--seed",
        "1",
    ])
    .arg("--run-dir")
    .arg(&run)
    .arg("--bag")
    .arg(&bag);
    let st = net.run("record", c, secs(300.0));
    assert!(st.success(), "record.sh {st}\n{}", net.logs());
    let steps = lines(&run.join("episodes.jsonl"))[0]["steps"]
        .as_u64()
        .unwrap();
    let r = read_bag(&bag, false);
    assert!(r.status.success(), "{}", text(&r));
    let v: Value = serde_json::from_slice(&r.stdout).unwrap();
    let want = [
        ("/scan", "sensor_msgs/msg/LaserScan"),
        ("/odom", "nav_msgs/msg/Odometry"),
        ("/battery", "sensor_msgs/msg/BatteryState"),
        ("/mission", "sarcoach_msgs/msg/MissionState"),
        ("/advice", "sarcoach_msgs/msg/Advice"),
        ("/markers", "visualization_msgs/msg/MarkerArray"),
        ("/cmd_vel", "geometry_msgs/msg/TwistStamped"),
    ];
    for (topic, ty) in want {
        assert_eq!(v[topic]["type"], ty, "{topic}: {v}");
        // Every step from 0 to the terminal one (lockstep: nothing lost); a step the simulator
        // republished while no command had come (graph.resend_ms, a loaded machine) is recorded
        // again, as the same message byte for byte.
        assert_eq!(v[topic]["stamps"].as_u64(), Some(steps + 1), "{topic}: {v}");
        assert_no_step_missing(&v[topic], topic);
        assert_eq!(
            v[topic]["differing"],
            json!([]),
            "{topic}: a republished step changed: {v}"
        );
        let repeats = v[topic]["count"].as_u64().unwrap() - (steps + 1);
        assert!(
            repeats as usize >= v[topic]["repeated"].as_array().unwrap().len(),
            "{topic}: {v}"
        );
    }
    assert_eq!(v["/tf"]["type"], "tf2_msgs/msg/TFMessage");
    assert!(v["/tf"]["count"].as_u64().unwrap() > steps, "{v}");
    assert_eq!(v["/tf_static"]["count"], 1);
    assert_eq!(v["/map"]["count"], 1);
    assert_eq!(v["/map"]["last"]["cells"], 100 * 100);
    assert!(
        v.get("/target").is_none(),
        "no target in multi-goal delivery"
    );
    assert_eq!(v["/scan"]["last"]["rays"], 36);
    assert!((v["/advice"]["last"]["w_sum"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    // The markers, decoded by rosbags' own Jazzy definition: the whole picture of each step.
    assert_eq!(
        v["/markers"]["last"]["first_action"], 3,
        "DELETEALL first: {v}"
    );
    assert_eq!(v["/markers"]["last"]["frames"], json!(["map"]));
    assert_eq!(
        v["/markers"]["ns_seen"],
        json!([
            "active_goal",
            "advice",
            "avoided",
            "goals",
            "recommended",
            "regime",
            "sector",
            "terminal"
        ]),
        "{v}"
    );
    assert_ne!(
        v["/mission"]["last"]["outcome"], 0,
        "the last mission state is terminal"
    );
    assert_eq!(v["/mission"]["last"]["step"].as_u64(), Some(steps));

    // `sarcoach map --bag` reads the episode back: its path is the in-process episode's (lockstep
    // flies it exactly), position for position, and what rosbags decodes from the same bag.
    let b = sarcoach_cli::bagmap::read(&bag, None, "").unwrap();
    let mut p =
        sarcoach_config::load(&sarcoach_config::default_files(&root().join("params"))).unwrap();
    p.simulator.scenario.task = sarcoach_sim::Task::MultiGoal;
    let e = sarcoach_cli::episode::deploy(
        &p,
        sarcoach_cli::episode::Method::AdvisorOnly,
        sarcoach_core::ActionSpace::Continuous,
        1,
        0,
    )
    .unwrap();
    assert_eq!(
        (b.episode, b.steps, u64::from(b.steps)),
        (0, e.episode.steps, steps)
    );
    assert_eq!(
        b.path,
        e.episode
            .path
            .iter()
            .map(|q| (q.x, q.y))
            .collect::<Vec<_>>(),
        "the bag's path is not the episode's"
    );
    assert_eq!(
        b.goals.iter().map(|g| g.0).collect::<Vec<_>>(),
        e.world.goals.iter().map(|g| (g.x, g.y)).collect::<Vec<_>>()
    );
    assert_eq!(b.terminal, Some((e.world.terminal.x, e.world.terminal.y)));
    assert!(
        b.regimes.iter().all(Option::is_some),
        "every step was advised"
    );
    let occupied = b
        .grid
        .as_ref()
        .unwrap()
        .occupied
        .iter()
        .filter(|o| **o)
        .count();
    assert_eq!(occupied, e.world.grid.occupied_count());
    let mut theirs: Vec<(f64, f64)> = Vec::new();
    let r = read_bag(&bag, true);
    for s in serde_json::from_slice::<Value>(&r.stdout).unwrap()["odom_samples"]
        .as_array()
        .unwrap()
    {
        let q = (s[1].as_f64().unwrap(), s[2].as_f64().unwrap());
        if theirs.last() != Some(&q) {
            theirs.push(q);
        }
    }
    let mut ours = b.path.clone();
    ours.dedup();
    assert_eq!(ours, theirs, "our bag reader and rosbags disagree");
    let png = net.file("flight.png");
    let o = Command::new(bin("sarcoach"))
        .args(["map", "--bag"])
        .arg(&bag)
        .arg("--out")
        .arg(&png)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains(&format!(
            "episode 0 of [0]: {} after {steps} steps",
            sarcoach_cli::bagmap::outcome_name(b.outcome)
        )),
        "{}",
        text(&o)
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
}

/// A recorder killed with SIGKILL mid-run leaves a bag no standard reader opens (no summary,
/// footer or metadata.yaml); `sarcoach-recorder --reindex` rewrites it from the flushed chunks,
/// and then `rosbags` reads it: the mission state with no step missing, and nothing lost but the
/// last `graph.flush_every_s` (0.5 s here) before the kill. The graph itself runs on untouched.
#[test]
fn a_bag_of_a_killed_recorder_is_reindexed_with_only_its_last_flush_period_lost() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(66);
    let bag = net.file("bag");
    let rec = net.node(
        "rec",
        "sarcoach-recorder",
        &[
            "--output",
            bag.to_str().unwrap(),
            "--ros-args",
            "-p",
            "graph.flush_every_s:=0.5",
        ],
    );
    net.wait_for(rec, "recording ", secs(60.0));
    let mut c = net.command(root().join("launch_scripts/mission.sh"));
    c.args([
        "--no-isolate",
        "--task",
        "multi-goal",
        "--method",
        "advisor-only",
        "--episodes",
        "40",
        "--seed",
        "6",
    ])
    .arg("--run-dir")
    .arg(net.file("run"));
    let mission = net.start("mission", c);
    let chunk = bag.join("bag_0.mcap");
    net.wait_until("4 MB of bag", secs(120.0), |_| {
        std::fs::metadata(&chunk).is_ok_and(|m| m.len() > 4_000_000)
    });
    let kill_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as f64;
    net.signal(rec, "KILL");
    let st = net.exit(mission, secs(300.0));
    assert!(st.success(), "mission {st}\n{}", net.logs());
    // The dead recorder held nothing back (a dead reliable reader stalled every reliable writer
    // of the graph for rustdds's 50 s participant lease).
    for node in ["simulator", "advisor", "learner"] {
        let log = net.read(&format!("run/{node}.log"));
        assert!(
            !log.contains("WouldBlock"),
            "{node} was held back by the killed recorder:\n{log}"
        );
    }
    assert!(!bag.join("metadata.yaml").exists());
    assert!(
        !read_bag(&bag, true).status.success(),
        "a killed recorder's bag opened without reindexing"
    );

    let r = Command::new(bin("sarcoach-recorder"))
        .arg("--reindex")
        .arg(&bag)
        .env("SARCOACH_PARAMS_DIR", root().join("params"))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", text(&r));
    assert!(
        String::from_utf8_lossy(&r.stdout).contains("reindexed"),
        "{}",
        text(&r)
    );
    assert!(bag.join("bag_0.mcap.damaged").exists());
    let o = read_bag(&bag, true);
    assert!(o.status.success(), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let mission = &v["/mission"];
    let n = mission["count"].as_u64().unwrap();
    assert!(n > 500, "{n} mission states recovered");
    assert_no_step_missing(mission, "/mission");
    assert_eq!(
        mission["differing"],
        json!([]),
        "a republished mission state changed: {mission}"
    );
    assert_eq!(v["/map"]["count"].as_u64().map(|c| c >= 1), Some(true));
    let last_ns = v["odom_samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s[0].as_u64().unwrap())
        .max()
        .unwrap();
    let lost_s = (kill_ns - last_ns as f64) / 1e9;
    assert!(
        (0.0..1.5).contains(&lost_s),
        "{lost_s:.2} s before the kill lost (flush every 0.5 s)"
    );
}
