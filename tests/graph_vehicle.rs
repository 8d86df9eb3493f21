//! The graph beside a vehicle: one that is not our simulator (a Cyclone DDS vehicle with its own
//! frames and wall-clock stamps, one whose clock jumps), the mission node judging a vehicle it
//! knows only by its topics, and realtime stepping (the watchdog, learning beside acting, learning
//! only from executed commands). Real processes over real DDS on loopback, each run in its own
//! network namespace (`sarcoach_tests::harness`).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use sarcoach_tests::harness::{Net, cyclone_uri, lines, python, root, secs, serial, train};
use sarcoach_tests::{Need, can_run};
use serde_json::Value;
use std::process::Command;

/// `mission.sh --vehicle` for a multi-goal mission to goal (16, 10) and terminal (16, 16) with
/// `method`, run dir `run`, started as `launch`; returns once its three nodes are up.
fn vehicle_stack(net: &mut Net, method: &str) -> sarcoach_tests::harness::Pid {
    let mut c = net.command(root().join("launch_scripts/mission.sh"));
    c.args([
        "--vehicle",
        "--task",
        "multi-goal",
        "--goals",
        "16,10",
        "--terminal",
        "16,16",
    ])
    .args(["--method", method, "--run-dir"])
    .arg(net.file("run"));
    let launch = net.start("launch", c);
    for (log, line) in [
        ("run/mission.log", "mission node on"),
        ("run/advisor.log", "advisor on"),
        ("run/learner.log", " on /cmd_vel"),
    ] {
        net.wait_file(log, line, secs(60.0));
    }
    launch
}

/// `foreign_vehicle.py` with `args` (Cyclone DDS), as `vehicle`: its JSON summary on stdout.
fn foreign_vehicle(net: &mut Net, args: &[&str]) -> sarcoach_tests::harness::Pid {
    let mut c = net.command(python());
    c.arg(root().join("tests/peers/foreign_vehicle.py"))
        .args(args);
    net.start("vehicle", c)
}

/// A vehicle that is not our simulator (`foreign_vehicle.py`, Cyclone DDS): 720-ray scans over
/// 270° with NaNs in a `laser` frame mounted 0.1 m ahead and turned 45°, odometry in an `odom`
/// frame at (3, −2), 30° in the map, every message stamped by the wall clock, at 20 Hz, in an
/// obstacle-free world. `mission.sh --vehicle` (`sarcoach-mission` + advisor + learner) flies it:
/// advisor-only to its goal and terminal (success, judged where the vehicle really is); HSAC
/// (fresh, learning) with advice and commands flowing at the vehicle's rate.
#[test]
fn the_graph_flies_a_foreign_vehicle() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = serial();
    for (i, (method, seconds)) in [("advisor-only", "40"), ("hsac", "6")]
        .into_iter()
        .enumerate()
    {
        let mut net = Net::new(80 + i as u16);
        let uri = cyclone_uri(net.dir(), "");
        net.env("CYCLONEDDS_URI", uri);
        let launch = vehicle_stack(&mut net, method);
        let vehicle = foreign_vehicle(&mut net, &["10.0", "10.0", "20", seconds]);
        let st = net.exit(vehicle, secs(90.0));
        assert!(st.success(), "{method}: vehicle {st}\n{}", net.logs());
        // The run ends by itself (the learner's episode ends, or the vehicle leaves), cleanly.
        let st = net.exit(launch, secs(60.0));
        assert!(st.success(), "{method}: launch {st}\n{}", net.logs());
        let v: Value = serde_json::from_str(&net.out(vehicle))
            .unwrap_or_else(|e| panic!("{method}: {e}\n{}", net.logs()));
        let (steps, cmds, judged) = (
            v["steps"].as_f64().unwrap(),
            v["cmds"].as_f64().unwrap(),
            v["judged"].as_f64().unwrap(),
        );
        // Nearly every step judged and answered (the first few go out before the readers match).
        assert!(
            judged >= 0.8 * steps && cmds >= 0.8 * steps,
            "{method}: {v}\n{}",
            net.logs()
        );
        if method == "advisor-only" {
            assert_eq!(
                v["outcome"],
                1,
                "{method}: the mission ends in success: {v}\n{}",
                net.logs()
            );
            // Judged in the map: the vehicle is within the capture radius (1.5 m) of the terminal.
            let (x, y) = (v["x"].as_f64().unwrap(), v["y"].as_f64().unwrap());
            assert!(
                ((x - 16.0).powi(2) + (y - 16.0).powi(2)).sqrt() <= 1.5 + 1.0,
                "{method}: ended at ({x}, {y})\n{}",
                net.logs()
            );
            let ep = lines(&net.file("run/episodes.jsonl"));
            assert_eq!(ep[0]["outcome"], "success", "{}", net.logs());
        }
    }
}

/// A vehicle whose clock jumps (an NTP or GPS correction), an hour ahead or back, mid-flight:
/// the mission node drops the first stamps after the jump as implausible (they are beyond what
/// the stamps can have advanced, or older than the last step), takes the next complete step as
/// the new anchor once `graph.resync_after_s` has passed without one, says so once, and judges
/// on: the mission still ends in success, judged on the vehicle's new stamps.
#[test]
fn a_vehicle_whose_clock_jumps_is_judged_on() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = serial();
    for (i, jump) in ["3600", "-3600"].into_iter().enumerate() {
        let mut net = Net::new(82 + i as u16);
        let uri = cyclone_uri(net.dir(), "");
        net.env("CYCLONEDDS_URI", uri);
        let launch = vehicle_stack(&mut net, "advisor-only");
        let vehicle = foreign_vehicle(&mut net, &["10.0", "10.0", "20", "40", "2", jump]);
        let st = net.exit(vehicle, secs(90.0));
        assert!(st.success(), "jump {jump} s: vehicle {st}\n{}", net.logs());
        let st = net.exit(launch, secs(60.0));
        assert!(st.success(), "jump {jump} s: launch {st}\n{}", net.logs());
        let v: Value = serde_json::from_str(&net.out(vehicle))
            .unwrap_or_else(|e| panic!("jump {jump} s: {e}\n{}", net.logs()));
        assert_eq!(
            v["outcome"],
            1,
            "jump {jump} s: the mission ends in success: {v}\n{}",
            net.logs()
        );
        // At 20 Hz the flight after the jump is many steps; all but the first second's judged.
        let after = v["judged_after_jump"].as_u64().unwrap();
        assert!(
            after >= 40,
            "jump {jump} s: {after} steps judged after the jump: {v}\n{}",
            net.logs()
        );
        assert_eq!(
            net.read("run/mission.log").matches("back in step").count(),
            1,
            "jump {jump} s: {}",
            net.logs()
        );
    }
}

/// The goals and terminal of episode 0 of a graph run with `seed` on `task` (at obstacle density
/// `density`, the shipped one if `None`), as `-p` values for the mission node: the world the
/// simulator generates, generated here in-process.
fn mission_node_args(task: &str, seed: u64, density: Option<f64>) -> Vec<String> {
    let mut p =
        sarcoach_config::load(&sarcoach_config::default_files(&root().join("params"))).unwrap();
    if let Some(rho) = density {
        p.simulator.world.obstacle_density = rho;
    }
    p.simulator.scenario.task = if task == "multi_goal" {
        sarcoach_sim::Task::MultiGoal
    } else {
        sarcoach_sim::Task::MovingTarget
    };
    let w = sarcoach_sim::World::generate(
        &p.simulator,
        p.common.mission.grid_cells(),
        sarcoach_cli::episode::world_seed(seed, 0),
    )
    .unwrap();
    let goals: Vec<String> = w
        .goals
        .iter()
        .flat_map(|g| [g.x, g.y])
        .map(|v| format!("{v:?}"))
        .collect();
    [
        format!("graph.task:={task}"),
        format!("graph.goals_m:=[{}]", goals.join(",")),
        format!("graph.terminal_m:=[{:?},{:?}]", w.terminal.x, w.terminal.y),
    ]
    .into_iter()
    .flat_map(|a| ["-p".to_string(), a])
    .collect()
}

/// Advisor, mission node (with `mission_args`) and learner, then — once all three are up — the
/// simulator with its own `mission` moved to `mission_sim`, all reading `overrides` (a parameter
/// file), so that a realtime vehicle's first steps find them (in lockstep the simulator waits
/// for the learner anyway). The learner and the simulator end by themselves and must succeed;
/// the advisor and the mission node must stop cleanly on SIGINT.
fn simulator_beside_the_mission_node(net: &mut Net, overrides: &str, mission_args: &[String]) {
    let file = net.file("overrides.yaml");
    std::fs::write(&file, overrides).unwrap();
    let p = ["--ros-args", "--params-file", file.to_str().unwrap()];
    let advisor = net.node("advisor", "sarcoach-advisor", &p);
    let mut c = net.command(sarcoach_tests::harness::bin("sarcoach-mission"));
    c.args(p).args(mission_args);
    let mission = net.start("mission", c);
    let out = net.file("episodes.jsonl");
    let mut lp = vec!["--no-save", "--episodes-out", out.to_str().unwrap()];
    lp.extend(p);
    let learner = net.node("learner", "sarcoach-learner", &lp);
    net.wait_for(advisor, "advisor on", secs(60.0));
    net.wait_for(mission, "mission node on", secs(60.0));
    net.wait_for(learner, " on /cmd_vel", secs(60.0));
    let mut sp = p.to_vec();
    sp.extend(["-r", "mission:=mission_sim"]);
    let sim = net.node("sim", "sarcoach-simulator", &sp);
    let st = net.exit(sim, secs(120.0));
    assert!(st.success(), "simulator {st}\n{}", net.logs());
    let st = net.exit(learner, secs(30.0));
    assert!(st.success(), "learner {st}\n{}", net.logs());
    for (name, p) in [("advisor", advisor), ("mission", mission)] {
        let st = net.stop(p, secs(30.0));
        assert!(st.success(), "{name} {st}\n{}", net.logs());
    }
}

/// `sarcoach-mission` judges a vehicle it knows only by its topics as the simulator judges
/// itself: with the simulator's own mission moved aside (`-r mission:=mission_sim`) and the
/// mission node publishing `mission` from the simulator's scan, odometry, battery, target and
/// the learner's commands, a learning HDQN (multi-goal) and HSAC (moving target) episode is
/// exactly the in-process one — outcome, steps, return bit for bit (so every reward), updates
/// (so the learner learned from every step: the executed command was its own), trajectory.
#[test]
fn the_mission_node_judges_the_vehicle_as_the_simulator_does() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    for (i, (task, method, seed)) in [("multi_goal", "hdqn", 5u64), ("moving_target", "hsac", 3)]
        .into_iter()
        .enumerate()
    {
        let mut net = Net::new(70 + i as u16);
        let overrides = format!(
            "/**:\n  ros__parameters:\n    graph:\n      seed: {seed}\n      episodes: 1\nsimulator:\n  ros__parameters:\n    scenario:\n      task: {task}\nlearner:\n  ros__parameters:\n    graph:\n      method: {method}\n"
        );
        simulator_beside_the_mission_node(
            &mut net,
            &overrides,
            &mission_node_args(task, seed, None),
        );
        let inproc = net.file("in.jsonl");
        let ck = net.file("ck");
        train(
            &task.replace('_', "-"),
            method,
            1,
            seed,
            &[
                "--save".as_ref(),
                ck.as_os_str(),
                "--episodes-out".as_ref(),
                inproc.as_os_str(),
            ],
        );
        let (graph, local) = (lines(&net.file("episodes.jsonl")), lines(&inproc));
        assert_ne!(
            local[0]["outcome"], "collision",
            "{task}: pick a seed whose episode does not collide (the node's collision rule is the scan's, §G16)"
        );
        assert!(local[0]["updates"].as_u64().unwrap() > 0);
        assert_eq!(
            graph,
            local,
            "{task} {method}: the mission node's episode differs from the in-process one\n{}",
            net.logs()
        );
        assert!(
            net.read("mission.log").contains("mission over after"),
            "{}",
            net.logs()
        );
    }
}

/// The mission node in realtime: the vehicle steps at its own rate, the node judges what it
/// measures and takes the newest command as the executed one. An advisor-only episode in a world
/// without obstacles (realtime trajectories vary from run to run, and a collision is judged by
/// the scan in the node, by the swept disk in the simulator, §G16) ends as the simulator says it
/// ended, at the same step. Twice: with the simulator's step stamps, and with every message
/// stamped by the wall clock as it goes out (`graph.wall_stamps`, as a vehicle's independent
/// drivers stamp: no two topics of a step share a stamp, so a step completes only by sampling,
/// §G20). (A node may still log a stale input at its start: a step before its first scan.)
#[test]
fn the_mission_node_judges_a_realtime_vehicle() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    let (task, seed) = ("multi_goal", 5u64);
    for (i, wall) in [false, true].into_iter().enumerate() {
        let mut net = Net::new(72 + 4 * i as u16);
        let overrides = format!(
            "/**:\n  ros__parameters:\n    graph:\n      seed: {seed}\n      episodes: 1\n      mode: realtime\nsimulator:\n  ros__parameters:\n    world:\n      obstacle_density: 0.0\n    scenario:\n      task: {task}\n    graph:\n      rate_hz: 50.0\n      wall_stamps: {wall}\nlearner:\n  ros__parameters:\n    graph:\n      method: advisor-only\n"
        );
        simulator_beside_the_mission_node(
            &mut net,
            &overrides,
            &mission_node_args(task, seed, Some(0.0)),
        );
        let graph = lines(&net.file("episodes.jsonl"));
        assert_eq!(graph.len(), 1, "wall stamps {wall}: {}", net.logs());
        let (outcome, steps) = (
            graph[0]["outcome"].as_str().unwrap().to_string(),
            graph[0]["steps"].as_u64().unwrap(),
        );
        assert_ne!(outcome, "collision", "wall stamps {wall}: {}", net.logs());
        // The simulator's own line: "episode 0: Some(Success) after 111 steps, return …". Its first
        // steps may go out before the node's readers have matched its writers (best effort,
        // realtime: a subscriber joins a running vehicle), so the node may have judged a step or
        // two fewer.
        let sim = net.read("sim.log");
        let camel: String = outcome
            .split('_')
            .map(|w| w[..1].to_uppercase() + &w[1..])
            .collect();
        let tail = sim
            .split(&format!("episode 0: Some({camel}) after "))
            .nth(1)
            .unwrap_or_else(|| {
                panic!(
                    "wall stamps {wall}: the node ended {outcome}, the simulator otherwise\n{}",
                    net.logs()
                )
            });
        let sim_steps: u64 = tail.split(' ').next().unwrap().parse().unwrap();
        assert!(
            steps <= sim_steps && sim_steps - steps <= 2,
            "wall stamps {wall}: the node ended after {steps} steps, the simulator after {sim_steps}\n{}",
            net.logs()
        );
    }
}

/// Realtime mode: killing the learner makes the simulator hold the vehicle within the watchdog
/// time, and the simulator keeps publishing.
#[test]
fn realtime_watchdog_stops_the_vehicle_when_the_learner_dies() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(40);
    let ros = [
        "--ros-args",
        "-p",
        "graph.episodes:=0",
        "-p",
        "graph.seed:=2",
        "-p",
        "graph.mode:=realtime",
    ];
    let bag = net.file("bag");
    let mut rec = vec!["--output", bag.to_str().unwrap(), "--topics", "odom"];
    rec.extend(ros);
    let rec = net.node("rec", "sarcoach-recorder", &rec);
    let mut s = ros.to_vec();
    s.extend(["-p", "graph.rate_hz:=40.0", "-p", "graph.watchdog_ms:=200"]);
    let sim = net.node("sim", "sarcoach-simulator", &s);
    let adv = net.node("adv", "sarcoach-advisor", &ros);
    let mut l = vec!["--no-save"];
    l.extend(ros);
    l.extend(["-p", "graph.method:=advisor-only"]);
    let lrn = net.node("lrn", "sarcoach-learner", &l);
    net.wait_for(rec, "recording ", secs(60.0));
    net.wait_for(sim, "commands are back", secs(60.0));
    // Three seconds of flight under the learner's commands, then the learner dies.
    std::thread::sleep(secs(3.0));
    net.signal(lrn, "KILL");
    let killed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    // What is measured: 2.5 s after the kill.
    std::thread::sleep(secs(2.5));
    assert!(
        net.alive(sim),
        "the simulator died with the learner\n{}",
        net.logs()
    );
    for p in [rec, sim, adv] {
        let st = net.stop(p, secs(30.0));
        assert!(st.success(), "{st}\n{}", net.logs());
    }
    assert!(net.read("sim.log").contains("watchdog"), "{}", net.logs());
    let r = Command::new(python())
        .arg(root().join("tests/peers/read_bag.py"))
        .arg(&bag)
        .arg("--odom")
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", sarcoach_tests::harness::text(&r));
    let v: Value = serde_json::from_slice(&r.stdout).unwrap();
    let odom: Vec<(u64, f64, f64, f64)> = v["odom_samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (
                s[0].as_u64().unwrap(),
                s[1].as_f64().unwrap(),
                s[2].as_f64().unwrap(),
                s[3].as_f64().unwrap(),
            )
        })
        .collect();
    assert!(
        odom.iter().any(|s| s.0 < killed && s.3 > 0.0),
        "the vehicle never moved before the kill:\n{}",
        net.logs()
    );
    // Watchdog 200 ms, plus one 25 ms step and some slack for a loaded machine.
    let after: Vec<_> = odom.iter().filter(|s| s.0 > killed + 400_000_000).collect();
    assert!(
        after.len() >= 30,
        "the simulator stopped publishing: {} samples in the last 2 s",
        after.len()
    );
    for s in &after {
        assert_eq!(s.3, 0.0, "still moving after the watchdog time: {s:?}");
    }
    // Holding still; the position changes only if an episode ends (timeout) and the next starts.
    let jumps = after
        .windows(2)
        .filter(|w| (w[0].1, w[0].2) != (w[1].1, w[1].2))
        .count();
    assert!(jumps <= 1, "position changed {jumps} times while holding");
}

/// Realtime mode with learning: the learner updates on its own thread while a snapshot acts;
/// commands keep coming (the watchdog never fires) and the checkpoint saved at SIGINT holds the
/// updates.
#[test]
fn realtime_learning_runs_beside_acting() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(45);
    let ros = [
        "--ros-args",
        "-p",
        "graph.episodes:=0",
        "-p",
        "graph.seed:=4",
        "-p",
        "graph.mode:=realtime",
    ];
    let mut s = ros.to_vec();
    s.extend(["-p", "graph.rate_hz:=50.0"]);
    let sim = net.node("sim", "sarcoach-simulator", &s);
    let adv = net.node("adv", "sarcoach-advisor", &ros);
    let ck = net.file("ck");
    let mut l = vec!["--save", ck.to_str().unwrap()];
    l.extend(ros);
    let lrn = net.node("lrn", "sarcoach-learner", &l);
    net.wait_for(sim, "commands are back", secs(60.0));
    // Seven seconds of realtime flight while learning: what is measured.
    std::thread::sleep(secs(7.0));
    let running = net.read("sim.log");
    let st = net.stop(lrn, secs(60.0));
    assert!(st.success(), "learner {st}\n{}", net.logs());
    for p in [sim, adv] {
        net.stop(p, secs(30.0));
    }
    assert!(
        net.read("lrn.log").contains("learning on its own thread"),
        "{}",
        net.logs()
    );
    // (After SIGINT the learner saves its checkpoint while the simulator holds: not counted.)
    assert!(!running.contains("watchdog"), "commands stalled: {running}");
    let ck: Value = serde_json::from_str(&net.read("ck/checkpoint.json"))
        .unwrap_or_else(|e| panic!("{e}: {}", net.logs()));
    assert!(
        ck["counters"]["updates"].as_u64().unwrap() > 0,
        "no update in 7 s: {}\n{}",
        ck["counters"],
        net.logs()
    );
}

/// In realtime the simulator steps at its own rate with the newest valid command; when the
/// learner's answer comes late the vehicle executes an older one (or holds). The mission state
/// says which command was executed, and the learner learns from none of the steps whose command
/// was not its own: its replay holds exactly its transitions less those it counted as not its
/// own, and at 400 Hz against a learning HDQN there are some.
#[test]
fn the_learner_learns_only_from_steps_that_executed_its_own_command() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(67);
    let fast = net.file("fast.yaml");
    std::fs::write(
        &fast,
        "simulator:\n  ros__parameters:\n    graph:\n      rate_hz: 400.0\n      watchdog_ms: 50\n",
    )
    .unwrap();
    let run = net.file("run");
    net.mission(
        "mission",
        &[
            "--task",
            "multi-goal",
            "--method",
            "hdqn",
            "--mode",
            "realtime",
            "--episodes",
            "1",
            "--seed",
            "3",
        ]
        .into_iter()
        .chain([
            "--run-dir",
            run.to_str().unwrap(),
            "--",
            "--params-file",
            fast.to_str().unwrap(),
        ])
        .collect::<Vec<_>>(),
        secs(300.0),
    );
    let log = net.read("run/learner.log");
    let stats: Value = log
        .lines()
        .find_map(|l| {
            l.split_once("control loop: ")
                .map(|(_, j)| serde_json::from_str(j).unwrap())
        })
        .unwrap_or_else(|| panic!("no control-loop line:\n{log}"));
    let (seen, not_ours) = (
        stats["transitions"].as_u64().unwrap(),
        stats["steps_not_ours"].as_u64().unwrap(),
    );
    assert!(not_ours > 0 && not_ours < seen, "{stats}");
    assert!(log.contains("not our command for step"), "{log}");
    let ck: Value = serde_json::from_str(&net.read("run/checkpoint/checkpoint.json")).unwrap();
    assert_eq!(
        ck["counters"]["env_steps"].as_u64(),
        Some(seen - not_ours),
        "stored transitions: {stats}"
    );
}
