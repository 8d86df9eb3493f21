//! The graph in lockstep is the in-process harness: the same episodes, bit for bit, through DDS,
//! tf frames, checkpoints, namespaces and the main job's launch. Real processes over real DDS on
//! loopback, each run in its own network namespace (`sarcoach_tests::harness`).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use sarcoach_tests::harness::{Net, lines, secs, serial, train};
use sarcoach_tests::{Need, can_run};

/// The graph in lockstep gives exactly the episodes of `sarcoach train` in-process: the same
/// outcomes, step counts, returns (bit for bit) and trajectories (hash of every position), for
/// both missions and both learner families; every episode runs to a terminal outcome; and a
/// checkpoint trained in-process continues in the graph as it does in-process.
#[test]
fn lockstep_over_dds_equals_in_process_training() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    for (i, (task, method, seed)) in [("moving-target", "hsac", 3), ("multi-goal", "hdqn", 5)]
        .into_iter()
        .enumerate()
    {
        let mut net = Net::new(20 + i as u16);
        let run = net.file("run");
        let seed_s = seed.to_string();
        let common = ["--task", task, "--method", method, "--seed", &seed_s];
        let mut args = vec![
            "--fresh",
            "--episodes",
            "2",
            "--run-dir",
            run.to_str().unwrap(),
        ];
        args.extend(common);
        net.mission("mission", &args, secs(300.0));
        let inproc = net.file("in.jsonl");
        let ck0 = net.file("ck");
        train(
            task,
            method,
            2,
            seed,
            &[
                "--save".as_ref(),
                ck0.as_os_str(),
                "--episodes-out".as_ref(),
                inproc.as_os_str(),
            ],
        );
        let (dds, local) = (lines(&run.join("episodes.jsonl")), lines(&inproc));
        assert_eq!(dds.len(), 2);
        assert_eq!(
            net.read("mission.out")
                .lines()
                .filter(|l| l.starts_with("episode "))
                .count(),
            2,
            "{}",
            net.logs()
        );
        assert_eq!(
            dds, local,
            "{task} {method}: DDS and in-process episodes differ"
        );
        for e in &dds {
            assert!(
                ["success", "collision", "battery_depleted", "timeout"]
                    .contains(&e["outcome"].as_str().unwrap())
            );
            assert!(e["steps"].as_u64().unwrap() > 0);
        }
        // A checkpoint of one in-process episode (networks, optimisers, generator and replay),
        // deployed in the graph with --load on the next world, goes on exactly as the
        // uninterrupted in-process run did.
        let ck = net.file("ck1");
        train(task, method, 1, seed, &["--save".as_ref(), ck.as_os_str()]);
        let run2 = net.file("run2");
        let mut args = vec!["--episodes", "1", "--load", ck.to_str().unwrap()];
        args.extend(["--run-dir", run2.to_str().unwrap()]);
        args.extend(common);
        args.extend(["--", "-p", "graph.first_episode:=1"]);
        net.mission("resumed", &args, secs(300.0));
        let graph_resumed = lines(&run2.join("episodes.jsonl"));
        assert_eq!(graph_resumed[0]["episode"], 1);
        assert!(
            graph_resumed[0]["updates"].as_u64().unwrap() > 0,
            "{task} {method}: the resumed episode learned"
        );
        assert_eq!(
            graph_resumed,
            local[1..],
            "{task} {method}: --load in the graph differs from the uninterrupted run"
        );
    }
}

/// A vehicle whose odometry frame is offset (and turned) in the map (tf_static `map` → `odom`)
/// and whose laser is turned 90° on the body (scans in `laser`, tf_static `base_link` → `laser`):
/// the advisor and learner place it back in the map through tf and fly the episodes they fly
/// with identity frames — the same outcomes and steps, the return to rounding (the offset pose
/// goes through a transform and back). The turned laser alone is exact (a permutation of rays).
/// A turned odometry frame changes headings in the last bit, and that can flip a tie: moving
/// target, seed 3, step 274, the advisor-only policy turns toward a heading ≈ 180° away, +60° with
/// one rounding and −60° with the other, and the episodes part (measured); so the moving-target
/// run shifts `odom` without turning it.
#[test]
fn nodes_place_the_vehicle_through_tf_frames() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    for (i, (task, seed, odom)) in [
        ("moving-target", "3", "[8.0, -4.5, 0.0]"),
        ("multi-goal", "6", "[8.0, -4.5, 30.0]"),
    ]
    .into_iter()
    .enumerate()
    {
        let mut net = Net::new(74 + i as u16);
        let frames = net.file("frames.yaml");
        std::fs::write(&frames, format!("simulator:\n  ros__parameters:\n    graph:\n      odom_in_map: {odom}\n      laser_yaw_deg: 90.0\n")).unwrap();
        let m = [
            "--task",
            task,
            "--method",
            "advisor-only",
            "--episodes",
            "1",
            "--seed",
            seed,
        ];
        let (a, b) = (net.file("plain"), net.file("placed"));
        let mut args = m.to_vec();
        args.extend(["--run-dir", a.to_str().unwrap()]);
        net.mission("plain", &args, secs(300.0));
        let mut args = m.to_vec();
        args.extend(["--run-dir", b.to_str().unwrap(), "--", "--params-file"]);
        args.push(frames.to_str().unwrap());
        net.mission("placed", &args, secs(300.0));
        let (plain, placed) = (
            lines(&a.join("episodes.jsonl")),
            lines(&b.join("episodes.jsonl")),
        );
        assert_eq!((plain.len(), placed.len()), (1, 1));
        for key in ["outcome", "steps"] {
            assert_eq!(
                plain[0][key], placed[0][key],
                "{task}: {key}\n{plain:?}\n{placed:?}"
            );
        }
        let (r0, r1) = (
            plain[0]["return"].as_f64().unwrap(),
            placed[0]["return"].as_f64().unwrap(),
        );
        assert!(
            (r0 - r1).abs() <= 1e-9 * r0.abs().max(1.0),
            "{task}: return {r0} vs {r1}"
        );
    }
}

/// The main job on its defaults deploys the shipped SAC policy frozen under the collision-only
/// shield; `--method hsac` deploys the shipped HSAC policy and learns on from it, `--fresh` starts
/// from an untrained learner. Learning online from a policy loaded without its replay buffer, or
/// from scratch, the first update comes with the 100th transition (`learning_starts`, one update
/// per step): an episode of n steps makes max(0, n − 99) updates.
#[test]
fn the_main_job_deploys_the_shipped_policy_and_fresh_does_not() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(28);
    let runs: [(&str, &[&str], bool); 4] = [
        ("shipped", &[], false),
        ("hsac", &["--method", "hsac"], true),
        ("fresh", &["--fresh"], true),
        ("mg", &["--task", "multi-goal"], false),
    ];
    for (run, extra, _) in runs {
        let dir = net.file(run);
        let mut args = vec!["--episodes", "1", "--run-dir", dir.to_str().unwrap()];
        args.extend(extra);
        net.mission(run, &args, secs(300.0));
    }
    let launch = net.read("shipped.log");
    assert!(launch.contains("sac, from ") && launch.contains("/results/coaching/policies/sac-seed0-after1000, execution collision-shield, frozen on moving-target"), "{launch}");
    let has = |file: &str, what: &str| {
        let t = net.read(file);
        assert!(t.contains(what), "{file} lacks `{what}`:\n{t}");
    };
    has("shipped/learner.log", "loaded sac after 1000 episodes");
    let launch = net.read("hsac.log");
    assert!(
        launch.contains("hsac, from ")
            && launch.contains("/results/policy/hsac-moving-target, online on moving-target"),
        "{launch}"
    );
    has("hsac/learner.log", "loaded hsac after 1000 episodes");
    has(
        "fresh.log",
        "sac, fresh, execution collision-shield, online on moving-target",
    );
    assert!(
        !net.read("fresh/learner.log").contains("loaded"),
        "{}",
        net.read("fresh/learner.log")
    );
    // Multi-goal: the study's SAC, frozen, under the shield at the 0.2 m margin.
    has(
        "mg.log",
        "/results/coaching/policies/sac-mg-seed0-after2000, execution collision-shield (swept-disk margin 0.2 m), frozen on multi-goal",
    );
    has(
        "mg/overrides.yaml",
        "advisor:\n  ros__parameters:\n    clearance:\n      contact_margin_m: 0.2\n",
    );
    has("mg/learner.log", "loaded sac after 2000 episodes");
    for (run, _, learns) in runs {
        let e = lines(&net.file(run).join("episodes.jsonl"));
        assert_eq!(e.len(), 1, "{run}");
        let (steps, updates) = (
            e[0]["steps"].as_u64().unwrap(),
            e[0]["updates"].as_u64().unwrap(),
        );
        let want = if learns { steps.saturating_sub(99) } else { 0 };
        assert_eq!(updates, want, "{run}: {steps} steps");
    }
}

/// Two stacks side by side on one network, in namespaces /uav1 and /uav2: no cross-talk — each
/// gives the episodes one stack alone gives.
#[test]
fn two_stacks_in_their_own_namespaces_do_not_interfere() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(60);
    let m = [
        "--task",
        "multi-goal",
        "--method",
        "advisor-only",
        "--episodes",
        "2",
        "--seed",
        "6",
    ];
    let solo = net.file("solo");
    let mut args = m.to_vec();
    args.extend(["--run-dir", solo.to_str().unwrap()]);
    net.mission("solo", &args, secs(300.0));
    let mut stacks = Vec::new();
    for (name, ns) in [("a", "/uav1"), ("b", "/uav2")] {
        let mut c = net.command(sarcoach_tests::harness::root().join("launch_scripts/mission.sh"));
        c.arg("--no-isolate")
            .args(m)
            .args(["--ns", ns, "--run-dir"])
            .arg(net.file(name));
        stacks.push(net.start(name, c));
    }
    for p in stacks {
        let st = net.exit(p, secs(300.0));
        assert!(st.success(), "{st}\n{}", net.logs());
    }
    let solo = lines(&solo.join("episodes.jsonl"));
    assert_eq!(solo.len(), 2);
    assert_eq!(lines(&net.file("a/episodes.jsonl")), solo);
    assert_eq!(lines(&net.file("b/episodes.jsonl")), solo);
    let log = net.read("a/simulator.log");
    assert!(log.contains("/uav1/scan"), "{log}");
}
