//! The node graph as real processes over real DDS on loopback, each test inside its own network
//! namespace with only loopback (`unshare -n`, root) and on its own ROS_DOMAIN_ID. Python peers
//! — the `rosbags` library and Eclipse Cyclone DDS — are independent implementations; the test
//! setup installs them into a virtual environment under the target directory (or uses
//! `$SARCOACH_PYTHON`).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use sarcoach_tests::{Need, can_run};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, OnceLock};

/// One graph at a time: the machine has two cores and the realtime test measures time.
static SERIAL: Mutex<()> = Mutex::new(());

fn bin_dir() -> PathBuf {
    sarcoach_tests::workspace_bins().to_path_buf()
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn python() -> &'static Path {
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(|| {
        if let Some(p) = std::env::var_os("SARCOACH_PYTHON") {
            return PathBuf::from(p);
        }
        let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pyenv");
        let py = venv.join("bin/python");
        let ready = venv.join(".installed");
        if !ready.exists() {
            let ok = |c: &mut Command| assert!(c.status().unwrap().success(), "{c:?} failed");
            ok(Command::new("python3").args(["-m", "venv"]).arg(&venv));
            ok(Command::new(&py).args([
                "-m",
                "pip",
                "install",
                "-q",
                "rosbags==0.11.9",
                "cyclonedds==11.0.1",
            ]));
            std::fs::write(&ready, "").unwrap();
        }
        py
    })
}

/// Runs `script` with sh inside a fresh network namespace with only loopback.
fn in_netns(script: &str, domain: u16) -> Output {
    Command::new("unshare")
        .args(["-n", "sh", "-c", &format!("ip link set lo up && {script}")])
        .current_dir(root())
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_DISTRO", "jazzy")
        // SARCOACH_TEST_LOG sets the nodes' RUST_LOG (for example `info,rustdds=info` to see discovery).
        .env(
            "RUST_LOG",
            std::env::var("SARCOACH_TEST_LOG")
                .unwrap_or_else(|_| "info,rustdds=off,ros2_client=off".into()),
        )
        .env("SARCOACH_PARAMS_DIR", root().join("params"))
        .env("SARCOACH_BIN_DIR", bin_dir())
        .output()
        .expect("unshare (util-linux) must be installed and the tests run as root")
}

/// A Cyclone DDS configuration for loopback without multicast; its path.
fn cyclone_config(dir: &Path) -> PathBuf {
    cyclone_config_with(dir, "")
}

/// [`cyclone_config`] with `discovery` (more `Discovery` elements) added.
fn cyclone_config_with(dir: &Path, discovery: &str) -> PathBuf {
    let cfg = dir.join("cyclone.xml");
    std::fs::write(
        &cfg,
        format!("<CycloneDDS><Domain Id=\"any\"><General><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer Address=\"127.0.0.1\"/></Peers>{discovery}</Discovery></Domain></CycloneDDS>"),
    )
    .unwrap();
    cfg
}

/// The simulator (with `sim_args`, log in `dir/sim.log`) beside `cyclone_peer.py peer_args`, in a
/// namespace on `domain`.
fn simulator_with_cyclone_peer(dir: &Path, sim_args: &str, peer_args: &str, domain: u16) -> Output {
    let cfg = cyclone_config(dir);
    let script = format!(
        "export CYCLONEDDS_URI=file://{}; {}/sarcoach-simulator --ros-args {sim_args} 2> {}/sim.log & SIM=$!; \
         {} tests/peers/cyclone_peer.py {peer_args}; kill -INT $SIM; wait $SIM",
        cfg.display(),
        bin_dir().display(),
        dir.display(),
        python().display()
    );
    in_netns(&script, domain)
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `sarcoach train --task T --method M --episodes N --seed S` plus `extra`, single-threaded.
fn train(task: &str, method: &str, episodes: u64, seed: u64, extra: &[&std::ffi::OsStr]) -> Output {
    let t = Command::new(bin_dir().join("sarcoach"))
        .args([
            "train",
            "--task",
            task,
            "--method",
            method,
            "--episodes",
            &episodes.to_string(),
            "--seed",
            &seed.to_string(),
        ])
        .args(extra)
        .env("RAYON_NUM_THREADS", "1")
        .env("SARCOACH_PARAMS_DIR", root().join("params"))
        .output()
        .unwrap();
    assert!(t.status.success(), "{}", text(&t));
    t
}

fn lines(p: &Path) -> Vec<Value> {
    std::fs::read_to_string(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// The graph in lockstep gives exactly the episodes of `sarcoach train` in-process: the same
/// outcomes, step counts, returns (bit for bit) and trajectories (hash of every position), for
/// both missions and both learner families; every episode runs to a terminal outcome; and a
/// checkpoint trained in-process continues in the graph as it does in-process.
#[test]
fn lockstep_over_dds_equals_in_process_training() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let cli = bin_dir().join("sarcoach");
    assert!(
        cli.exists(),
        "{} is missing: run the tests with --workspace so that sarcoach-cli is built",
        cli.display()
    );
    for (i, (task, method, seed)) in [("moving-target", "hsac", 3), ("multi-goal", "hdqn", 5)]
        .into_iter()
        .enumerate()
    {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        let o = in_netns(
            &format!(
                "launch_scripts/mission.sh --no-isolate --fresh --task {task} --method {method} --episodes 2 --seed {seed} --run-dir {}",
                run.display()
            ),
            20 + i as u16,
        );
        assert!(o.status.success(), "{}", text(&o));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert_eq!(
            stdout.lines().filter(|l| l.starts_with("episode ")).count(),
            2,
            "{}",
            text(&o)
        );
        let inproc = dir.path().join("in.jsonl");
        let ck0 = dir.path().join("ck");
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
        let ck = dir.path().join("ck1");
        train(task, method, 1, seed, &["--save".as_ref(), ck.as_os_str()]);
        let run2 = dir.path().join("run2");
        let o = in_netns(
            &format!(
                "launch_scripts/mission.sh --no-isolate --task {task} --method {method} --episodes 1 --seed {seed} --load {} --run-dir {} -- -p graph.first_episode:=1",
                ck.display(),
                run2.display()
            ),
            22 + i as u16,
        );
        assert!(o.status.success(), "{}", text(&o));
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
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    for (i, (task, seed, odom)) in [
        ("moving-target", 3, "[8.0, -4.5, 0.0]"),
        ("multi-goal", 6, "[8.0, -4.5, 30.0]"),
    ]
    .into_iter()
    .enumerate()
    {
        let frames = dir.path().join(format!("frames{i}.yaml"));
        std::fs::write(&frames, format!("simulator:\n  ros__parameters:\n    graph:\n      odom_in_map: {odom}\n      laser_yaw_deg: 90.0\n")).unwrap();
        let m = format!(
            "launch_scripts/mission.sh --no-isolate --task {task} --method advisor-only --episodes 1 --seed {seed}"
        );
        let (a, b) = (
            dir.path().join(format!("plain{i}")),
            dir.path().join(format!("placed{i}")),
        );
        let o = in_netns(
            &format!(
                "{m} --run-dir {} && {m} --run-dir {} -- --params-file {}",
                a.display(),
                b.display(),
                frames.display()
            ),
            74 + i as u16,
        );
        assert!(o.status.success(), "{}", text(&o));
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
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let o = in_netns(
        &format!(
            "launch_scripts/mission.sh --no-isolate --episodes 1 --run-dir {d}/shipped 2> {d}/shipped.err && launch_scripts/mission.sh --no-isolate --method hsac --episodes 1 --run-dir {d}/hsac 2> {d}/hsac.err && launch_scripts/mission.sh --no-isolate --fresh --episodes 1 --run-dir {d}/fresh 2> {d}/fresh.err && launch_scripts/mission.sh --no-isolate --task multi-goal --episodes 1 --run-dir {d}/mg 2> {d}/mg.err"
        ),
        28,
    );
    assert!(
        o.status.success(),
        "{}\n{}\n{}\n{}",
        text(&o),
        read(dir.path(), "shipped.err"),
        read(dir.path(), "hsac.err"),
        read(dir.path(), "fresh.err")
    );
    let launch = read(dir.path(), "shipped.err");
    assert!(launch.contains("sac, from ") && launch.contains("/results/coaching/policies/sac-seed0-after1000, execution collision-shield, frozen on moving-target"), "{launch}");
    assert!(
        read(dir.path(), "shipped/learner.log").contains("loaded sac after 1000 episodes"),
        "{}",
        read(dir.path(), "shipped/learner.log")
    );
    let launch = read(dir.path(), "hsac.err");
    assert!(
        launch.contains("hsac, from ")
            && launch.contains("/results/policy/hsac-moving-target, online on moving-target"),
        "{launch}"
    );
    assert!(
        read(dir.path(), "hsac/learner.log").contains("loaded hsac after 1000 episodes"),
        "{}",
        read(dir.path(), "hsac/learner.log")
    );
    assert!(
        read(dir.path(), "fresh.err")
            .contains("sac, fresh, execution collision-shield, online on moving-target"),
        "{}",
        read(dir.path(), "fresh.err")
    );
    assert!(
        !read(dir.path(), "fresh/learner.log").contains("loaded"),
        "{}",
        read(dir.path(), "fresh/learner.log")
    );
    // Multi-goal: the study's SAC, frozen, under the shield at the 0.2 m margin.
    let launch = read(dir.path(), "mg.err");
    assert!(
        launch.contains("/results/coaching/policies/sac-mg-seed0-after2000, execution collision-shield (swept-disk margin 0.2 m), frozen on multi-goal"),
        "{launch}"
    );
    assert!(
        read(dir.path(), "mg/overrides.yaml").contains(
            "advisor:\n  ros__parameters:\n    clearance:\n      contact_margin_m: 0.2\n"
        ),
        "{}",
        read(dir.path(), "mg/overrides.yaml")
    );
    assert!(
        read(dir.path(), "mg/learner.log").contains("loaded sac after 2000 episodes"),
        "{}",
        read(dir.path(), "mg/learner.log")
    );
    for (run, learns) in [
        ("shipped", false),
        ("hsac", true),
        ("fresh", true),
        ("mg", false),
    ] {
        let e = lines(&dir.path().join(format!("{run}/episodes.jsonl")));
        assert_eq!(e.len(), 1, "{run}");
        let (steps, updates) = (
            e[0]["steps"].as_u64().unwrap(),
            e[0]["updates"].as_u64().unwrap(),
        );
        let want = if learns { steps.saturating_sub(99) } else { 0 };
        assert_eq!(updates, want, "{run}: {steps} steps");
    }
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
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (i, (method, seconds)) in [("advisor-only", 40), ("hsac", 6)].into_iter().enumerate() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let cfg = cyclone_config(d);
        let dd = d.display();
        // The deployment launch: mission.sh --vehicle (sarcoach-mission in the simulator's place).
        let script = format!(
            "launch_scripts/mission.sh --vehicle --task multi-goal --goals 16,10 --terminal 16,16 --method {method} --run-dir {dd}/run > {dd}/launch.log 2>&1 & L=$!; \
             sleep 2; CYCLONEDDS_URI=file://{cfg} timeout 90 {py} tests/peers/foreign_vehicle.py 10.0 10.0 20 {seconds} > {dd}/vehicle.json 2> {dd}/vehicle.log; \
             wait $L; echo $? > {dd}/launch.rc",
            cfg = cfg.display(),
            py = python().display()
        );
        let o = in_netns(&script, 80 + i as u16);
        let logs = format!(
            "{}\nlaunch: {}\nvehicle: {}\nmission.log:\n{}\nadvisor.log:\n{}\nlearner.log:\n{}",
            text(&o),
            read(d, "launch.log"),
            read(d, "vehicle.log"),
            read(d, "run/mission.log"),
            read(d, "run/advisor.log"),
            read(d, "run/learner.log")
        );
        // The run ends by itself (the learner's episode ends, or the vehicle leaves), cleanly.
        assert_eq!(read(d, "launch.rc").trim(), "0", "{method}: {logs}");
        let v: Value = serde_json::from_str(&read(d, "vehicle.json"))
            .unwrap_or_else(|e| panic!("{method}: {e}\n{logs}"));
        let (steps, cmds, judged) = (
            v["steps"].as_f64().unwrap(),
            v["cmds"].as_f64().unwrap(),
            v["judged"].as_f64().unwrap(),
        );
        // Nearly every step judged and answered (the first few go out before the readers match).
        assert!(
            judged >= 0.8 * steps && cmds >= 0.8 * steps,
            "{method}: {v}\n{logs}"
        );
        if method == "advisor-only" {
            assert_eq!(
                v["outcome"], 1,
                "{method}: the mission ends in success: {v}\n{logs}"
            );
            // Judged in the map: the vehicle is within the capture radius (1.5 m) of the terminal.
            let (x, y) = (v["x"].as_f64().unwrap(), v["y"].as_f64().unwrap());
            assert!(
                ((x - 16.0).powi(2) + (y - 16.0).powi(2)).sqrt() <= 1.5 + 1.0,
                "{method}: ended at ({x}, {y})\n{logs}"
            );
            let ep = lines(&d.join("run/episodes.jsonl"));
            assert_eq!(ep[0]["outcome"], "success", "{logs}");
        }
    }
}

/// Two stacks side by side on one network, in namespaces /uav1 and /uav2: no cross-talk — each
/// gives the episodes one stack alone gives.
#[test]
fn two_stacks_in_their_own_namespaces_do_not_interfere() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let m = "launch_scripts/mission.sh --no-isolate --task multi-goal --method advisor-only --episodes 2 --seed 6";
    let o = in_netns(
        &format!(
            "{m} --run-dir {d}/solo && ({m} --ns /uav1 --run-dir {d}/a & {m} --ns /uav2 --run-dir {d}/b & wait)"
        ),
        60,
    );
    assert!(o.status.success(), "{}", text(&o));
    let solo = lines(&dir.path().join("solo/episodes.jsonl"));
    assert_eq!(solo.len(), 2);
    assert_eq!(lines(&dir.path().join("a/episodes.jsonl")), solo);
    assert_eq!(lines(&dir.path().join("b/episodes.jsonl")), solo);
    let log = std::fs::read_to_string(dir.path().join("a/simulator.log")).unwrap();
    assert!(log.contains("/uav1/scan"), "{log}");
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
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let (run, bag) = (dir.path().join("run"), dir.path().join("bag"));
    let o = in_netns(
        &format!(
            "launch_scripts/record.sh --no-isolate --task multi-goal --method advisor-only --episodes 1 --seed 1 --run-dir {} --bag {}",
            run.display(),
            bag.display()
        ),
        30,
    );
    assert!(o.status.success(), "{}", text(&o));
    let steps = lines(&run.join("episodes.jsonl"))[0]["steps"]
        .as_u64()
        .unwrap();
    let r = Command::new(py)
        .arg(root().join("tests/peers/read_bag.py"))
        .arg(&bag)
        .output()
        .unwrap();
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
    let r = Command::new(py)
        .arg(root().join("tests/peers/read_bag.py"))
        .arg(&bag)
        .arg("--odom")
        .output()
        .unwrap();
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
    let png = dir.path().join("flight.png");
    let o = Command::new(bin_dir().join("sarcoach"))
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

/// A node started before any interface has an IPv4 address would make a participant that announces
/// no locator and is never matched; instead it waits `graph.network_wait_s` and then says what is
/// wrong (here: loopback down in a fresh namespace). With loopback up it starts at once.
#[test]
fn a_node_without_network_waits_then_says_so() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let adv = bin_dir().join("sarcoach-advisor");
    let o = Command::new("unshare")
        .args([
            "-n",
            "sh",
            "-c",
            &format!(
                "ip link set lo down; {} --ros-args -p graph.network_wait_s:=0.3",
                adv.display()
            ),
        ])
        .env("SARCOACH_PARAMS_DIR", root().join("params"))
        .output()
        .expect("unshare (util-linux) must be installed and the tests run as root");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains(
            "no network interface has any IPv4 address after 0.3 s (graph.network_wait_s)"
        ),
        "{err}"
    );
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("adv.log");
    let o = in_netns(
        &format!(
            "{} --ros-args -p graph.network_wait_s:=0.3 2> {} & A=$!; sleep 1; kill -INT $A; wait $A",
            adv.display(),
            log.display()
        ),
        47,
    );
    let log = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(
        o.status.success() && log.contains("advisor on /advice"),
        "{}\n{log}",
        text(&o)
    );
}

/// Realtime mode: killing the learner makes the simulator hold the vehicle within the watchdog
/// time, and the simulator keeps publishing.
#[test]
fn realtime_watchdog_stops_the_vehicle_when_the_learner_dies() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let b = bin_dir();
    let b = b.display();
    let ros = "--ros-args -p graph.episodes:=0 -p graph.seed:=2 -p graph.mode:=realtime";
    let script = format!(
        "{b}/sarcoach-recorder --output {d}/bag --topics odom {ros} > {d}/rec.out 2> {d}/rec.log & REC=$!; \
         {b}/sarcoach-simulator {ros} -p graph.rate_hz:=40.0 -p graph.watchdog_ms:=200 2> {d}/sim.log & SIM=$!; \
         {b}/sarcoach-advisor {ros} 2> {d}/adv.log & ADV=$!; \
         {b}/sarcoach-learner --no-save {ros} -p graph.method:=advisor-only > {d}/lrn.out 2> {d}/lrn.log & LRN=$!; \
         for i in $(seq 300); do grep -q 'commands are back' {d}/sim.log && break; sleep 0.1; done; \
         sleep 3; kill -9 $LRN; date +%s%N > {d}/killed; sleep 2.5; \
         kill -0 $SIM && echo sim-alive > {d}/alive; \
         kill -INT $REC $SIM $ADV; wait $REC; wait $SIM; wait $ADV; true"
    );
    let o = in_netns(&script, 40);
    assert!(o.status.success(), "{}", text(&o));
    let read = |f: &str| std::fs::read_to_string(dir.path().join(f)).unwrap_or_default();
    assert_eq!(
        read("alive").trim(),
        "sim-alive",
        "the simulator died with the learner: {}",
        read("sim.log")
    );
    assert!(
        read("sim.log").contains("watchdog"),
        "{}\n{}",
        read("sim.log"),
        read("lrn.log")
    );
    let killed: u64 = read("killed").trim().parse().unwrap();
    let r = Command::new(py)
        .arg(root().join("tests/peers/read_bag.py"))
        .arg(dir.path().join("bag"))
        .arg("--odom")
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", text(&r));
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
        "the vehicle never moved before the kill:\n{}\n{}",
        read("lrn.log"),
        read("sim.log")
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
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let b = bin_dir();
    let b = b.display();
    let ros = "--ros-args -p graph.episodes:=0 -p graph.seed:=4 -p graph.mode:=realtime";
    let script = format!(
        "{b}/sarcoach-simulator {ros} -p graph.rate_hz:=50.0 2> {d}/sim.log & SIM=$!; \
         {b}/sarcoach-advisor {ros} 2> {d}/adv.log & ADV=$!; \
         {b}/sarcoach-learner --save {d}/ck {ros} > {d}/lrn.out 2> {d}/lrn.log & LRN=$!; \
         for i in $(seq 300); do grep -q 'commands are back' {d}/sim.log && break; sleep 0.1; done; \
         sleep 7; cp {d}/sim.log {d}/sim_running.log; kill -INT $LRN; wait $LRN; echo learner=$? > {d}/rc; kill -INT $SIM $ADV; wait $SIM; wait $ADV; true"
    );
    let o = in_netns(&script, 45);
    assert!(o.status.success(), "{}", text(&o));
    let read = |f: &str| std::fs::read_to_string(dir.path().join(f)).unwrap_or_default();
    assert_eq!(read("rc").trim(), "learner=0", "{}", read("lrn.log"));
    assert!(
        read("lrn.log").contains("learning on its own thread"),
        "{}",
        read("lrn.log")
    );
    // (After SIGINT the learner saves its checkpoint while the simulator holds: not counted.)
    assert!(
        !read("sim_running.log").contains("watchdog"),
        "commands stalled: {}",
        read("sim_running.log")
    );
    let ck: Value = serde_json::from_str(&read("ck/checkpoint.json"))
        .unwrap_or_else(|e| panic!("{e}: {}", read("lrn.log")));
    assert!(
        ck["counters"]["updates"].as_u64().unwrap() > 0,
        "no update in 7 s: {}\n{}\n{}",
        ck["counters"],
        read("lrn.log"),
        read("sim.log")
    );
}

/// Eclipse Cyclone DDS subscribes to `rt/scan` and `rt/odom` with the ROS 2 type names, receives
/// the simulator's data, and publishes `cmd_vel` that the simulator obeys (lockstep: it advances
/// only on those commands; the vehicle moves forward at the commanded 1 m/s, 0.5 m per step).
/// A command in an unknown frame is rejected with one log line and the simulator goes on.
#[test]
fn cyclone_dds_reads_the_simulator_and_drives_it() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let o = simulator_with_cyclone_peer(dir.path(), "-p graph.episodes:=0", "20 1.0", 50);
    assert!(o.status.success(), "{}", text(&o));
    let sim_log = std::fs::read_to_string(dir.path().join("sim.log")).unwrap();
    // The peer's first command (frame `odom`) is rejected in one line; the rest are obeyed.
    assert_eq!(sim_log.matches("rejected cmd_vel").count(), 1, "{sim_log}");
    assert!(sim_log.contains("frame_id `odom`"), "{sim_log}");
    let v: Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    assert!(v["answered"].as_u64().unwrap() >= 20, "{v}");
    let (steps, full_moves) = followed_commands(&v);
    assert!(steps.len() >= 20);
    assert!(
        full_moves >= 5,
        "the vehicle did not follow the commands: {steps:?}"
    );
}

/// A peer's steps (`[sec, nanosec, rays, x, y, speed]` each) and how many of them moved the full
/// 0.5 m the peer's 1 m/s command asks for; a commanded step moves at that speed and no farther
/// (less on a collision), with a scan of 36 rays.
fn followed_commands(v: &Value) -> (Vec<Vec<f64>>, usize) {
    let steps: Vec<Vec<f64>> = v["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            s.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    let mut full_moves = 0;
    for w in steps.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert_eq!(b[2], 36.0, "a scan of 36 rays");
        let dt = (b[0] - a[0]) + (b[1] - a[1]) * 1e-9;
        let dist = ((b[3] - a[3]).powi(2) + (b[4] - a[4]).powi(2)).sqrt();
        if (dt - 0.5).abs() < 1e-9 && b[5] != 0.0 {
            assert_eq!(b[5], 1.0, "the commanded speed");
            assert!(dist <= 0.5 + 1e-9, "{a:?} -> {b:?}");
            if (dist - 0.5).abs() < 1e-9 {
                full_moves += 1;
            }
        }
    }
    (steps, full_moves)
}

/// The Fast DDS peer (`tests/peers/fastdds_peer/`): C++ types generated by fastddsgen from
/// an IDL of the ROS messages, built once per source version under the test's target dir.
fn fastdds_peer() -> PathBuf {
    let src = root().join("tests/peers/fastdds_peer");
    let (idl, cpp) = (
        std::fs::read(src.join("ros_types.idl")).unwrap(),
        std::fs::read(src.join("peer.cpp")).unwrap(),
    );
    let key = sarcoach_cli::fnv1a(idl.iter().chain(&cpp).copied());
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fastdds_peer-{key:016x}"));
    let peer = dir.join("peer");
    if !peer.exists() {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("ros_types.idl"), &idl).unwrap();
        let generated = Command::new("fastddsgen")
            .args(["-replace", "ros_types.idl"])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(
            generated.status.success() && dir.join("ros_typesPubSubTypes.cxx").exists(),
            "fastddsgen: {}",
            text(&generated)
        );
        let cc = Command::new("g++")
            .args([
                "-std=c++17",
                "-O1",
                "-I.",
                "ros_types.cxx",
                "ros_typesPubSubTypes.cxx",
            ])
            .arg(src.join("peer.cpp"))
            .args(["-lfastrtps", "-lfastcdr", "-o", "peer.tmp"])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(
            cc.status.success(),
            "building the Fast DDS peer: {}",
            text(&cc)
        );
        std::fs::rename(dir.join("peer.tmp"), &peer).unwrap();
    }
    peer
}

/// eProsima Fast DDS — ROS 2's default middleware — interoperates with the graph. A
/// C++ peer on Fast DDS 2.9 (Debian) with types fastddsgen generates from an IDL of the ROS
/// messages subscribes to `rt/scan`, `rt/odom` and `rt/advice` with the ROS 2 type names, decodes
/// them, and drives the simulator through `rt/cmd_vel` in the learner's place (lockstep: it
/// answers a step once it has the step's scan, odometry and advice, and the simulator advances
/// only on its commands; forward at 1 m/s, 0.5 m per step). The advice it decodes is whole:
/// weights summing to 1, a known regime, the step counter going up by one within an episode.
#[test]
fn fast_dds_reads_scan_odom_and_advice_and_drives_the_simulator() {
    if !can_run(&[Need::Netns, Need::FastDds]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let peer = fastdds_peer();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let b = bin_dir();
    let script = format!(
        "{b}/sarcoach-simulator --ros-args -p graph.episodes:=0 2> {d}/sim.log & SIM=$!; {b}/sarcoach-advisor 2> {d}/adv.log & ADV=$!; \
         {peer} 30 1.0 40; kill -INT $SIM $ADV; wait $SIM; wait $ADV",
        b = b.display(),
        peer = peer.display()
    );
    // The nodes' logs, for a failure's message.
    let logs = || {
        ["sim.log", "adv.log"]
            .map(|f| {
                format!(
                    "--- {f}:\n{}",
                    std::fs::read_to_string(dir.path().join(f)).unwrap_or_default()
                )
            })
            .join("\n")
    };
    // The peer starts with the nodes: it may take the simulator's default DDS user-traffic port
    // (`a_foreign_process_on_a_default_dds_port_does_not_freeze_the_graph`).
    let o = in_netns(&script, 54);
    assert!(o.status.success(), "{}\n{}", text(&o), logs());
    let v: Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    assert!(v["answered"].as_u64().unwrap() >= 30, "{v}\n{}", logs());
    let (steps, full_moves) = followed_commands(&v);
    assert!(
        full_moves >= 10,
        "the vehicle did not follow the Fast DDS commands: {steps:?}"
    );
    let advice: Vec<Vec<f64>> = v["advice"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            s.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    let stamps: std::collections::BTreeSet<(u64, u64)> =
        advice.iter().map(|a| (a[0] as u64, a[1] as u64)).collect();
    // It answered only advised steps, so every step but the last (which it may not have answered)
    // was advised.
    for s in &steps[..steps.len() - 1] {
        assert!(
            stamps.contains(&(s[0] as u64, s[1] as u64)),
            "no advice for step at {}.{:09}: {v}",
            s[0],
            s[1]
        );
    }
    for a in &advice {
        assert!([0.0, 1.0, 2.0].contains(&a[3]), "regime {}", a[3]);
        assert!((a[4] - 1.0).abs() < 1e-12, "weights sum to {}", a[4]);
    }
    for w in advice.windows(2) {
        assert!(
            w[1][2] == w[0][2] + 1.0 || w[1][2] == 0.0,
            "advice steps {} then {}",
            w[0][2],
            w[1][2]
        );
    }
    assert!(
        advice.iter().any(|a| a[2] == 0.0) && advice.iter().any(|a| a[2] >= 3.0),
        "{v}"
    );
}

/// One forged 1,080-byte DATA_FRAG claiming a 1e9-byte sample made rustdds zero-fill
/// ~1 GB in any node. With the ingress filter (docs/design.md §G8) the node's resident memory does
/// not move under that datagram nor under 4,000 fuzzed ones, and the node keeps running; with the
/// filter off (the control) the same datagram costs hundreds of MB, so the attack is real here.
/// Under `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` datagrams from a non-loopback source (an extra
/// address on lo) are dropped in the kernel (counted in /proc/net/udp), and not under SUBNET; the
/// node logs the drops it sees counted on its sockets.
#[test]
fn forged_fragments_and_foreign_sources_do_not_reach_rustdds() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let adv = bin_dir().join("sarcoach-advisor");
    let forge = root().join("tests/peers/forge_rtps.py");
    let (adv, forge) = (adv.display(), forge.display());
    let script = format!(
        r#"ip addr add 10.9.9.1/32 dev lo
rss() {{ awk '/VmRSS/{{print $2}}' /proc/$1/status; }}
drops() {{ awk 'NR>1{{s+=$NF}} END{{print s+0}}' /proc/net/udp; }}
for f in true false; do
  {adv} --ros-args -p graph.ingress_filter:=$f 2>/dev/null & A=$!
  sleep 1.5; R0=$(rss $A)
  python3 {forge} $ROS_DOMAIN_ID claim 1 >/dev/null; sleep 1; R1=$(rss $A)
  if [ $f = true ]; then python3 {forge} $ROS_DOMAIN_ID fuzz 4000 >/dev/null; sleep 1; fi
  R2=$(rss $A)
  python3 {forge} $ROS_DOMAIN_ID packed 20 40 65000 >/dev/null; sleep 1; R3=$(rss $A)
  kill -0 $A && echo "filter=$f alive $R0 $R1 $R2 $R3"
  kill -INT $A; wait $A
done
L=$(mktemp)
for range in LOCALHOST SUBNET; do
  ROS_AUTOMATIC_DISCOVERY_RANGE=$range {adv} 2>$L & A=$!
  sleep 1.5; D0=$(drops)
  python3 {forge} $ROS_DOMAIN_ID plain 10 127.0.0.1 >/dev/null; sleep 0.3; D1=$(drops)
  python3 {forge} $ROS_DOMAIN_ID plain 10 10.9.9.1 >/dev/null; sleep 0.3; D2=$(drops)
  sleep 1.5
  kill -0 $A && echo "range=$range alive $D0 $D1 $D2"
  kill -INT $A; wait $A
  echo "logged=$range $(grep -c 'the kernel dropped' $L)"
  grep -m1 'the kernel dropped' $L
done
rm -f $L"#
    );
    let o = in_netns(&script, 48);
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let row = |key: &str| -> Vec<f64> {
        let l = out
            .lines()
            .find(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("no {key} line (node died?)\n{}", text(&o)));
        l.split_whitespace()
            .skip(2)
            .map(|x| x.parse().unwrap())
            .collect()
    };
    let on = row("filter=true ");
    assert!(
        on[1] - on[0] < 20_000.0 && on[2] - on[0] < 50_000.0,
        "with the filter the node grew (kB): {on:?}"
    );
    // Datagrams of 40 DATA_FRAGs, each claiming 65,000 bytes for a sample of its own: the filter
    // admits two claims per message, so it drops them whole.
    assert!(
        on[3] - on[2] < 10_000.0,
        "with the filter, packed claims grew the node (kB): {on:?}"
    );
    let off = row("filter=false ");
    assert!(
        off[3] - off[2] > 40_000.0,
        "control: without the filter 20 datagrams of 40 claims should cost > 40 MB, kB: {off:?}"
    );
    // How much of the 1e9-byte claim rustdds touches varies (a fresh-clone CI run measured
    // 279 MB against the former 300 MB bound): the control only has to show that the datagram is
    // costly unfiltered, an order of magnitude beyond what the filtered node may grow.
    assert!(
        off[1] - off[0] > 200_000.0,
        "control: without the filter the forged datagram should cost > 200 MB, kB: {off:?}"
    );
    let lo = row("range=LOCALHOST ");
    assert_eq!(
        lo[1], lo[0],
        "loopback datagrams must pass under LOCALHOST: {lo:?}"
    );
    assert!(
        lo[2] - lo[1] >= 10.0,
        "foreign-source datagrams must be dropped under LOCALHOST: {lo:?}"
    );
    let subnet = row("range=SUBNET ");
    assert_eq!(
        subnet[2], subnet[0],
        "under SUBNET nothing harmless is dropped: {subnet:?}"
    );
    // The filter cannot log; the node reads the kernel's per-socket count and says what it dropped.
    let logged = |key: &str| -> u32 {
        out.lines()
            .find_map(|l| l.strip_prefix(key))
            .and_then(|n| n.trim().parse().ok())
            .unwrap_or_else(|| panic!("no {key} line\n{}", text(&o)))
    };
    assert!(
        logged("logged=LOCALHOST ") >= 1 && out.contains("refused by the ingress filter"),
        "the drops under LOCALHOST were not logged\n{}",
        text(&o)
    );
    assert_eq!(
        logged("logged=SUBNET "),
        0,
        "nothing dropped, nothing logged\n{}",
        text(&o)
    );
}

/// What the ingress filter cannot stop, measured: rustdds 0.15.1 remembers the source of every
/// well-formed RTPS message by its GUID prefix (`MessageReceiver::record_observation`) and forgets
/// it only when a discovered participant is lost, so every new prefix costs memory for good
/// (docs/rustdds-prefix-memory.md). 50,000 header-only messages from loopback, each with its own
/// prefix: the node grows by about a kilobyte per prefix and gives none of it back 12 s later.
/// When this fails because the growth is gone, rustdds has fixed it: update that page.
#[test]
fn every_new_sender_prefix_costs_rustdds_memory_for_good() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let adv = bin_dir().join("sarcoach-advisor");
    let forge = root().join("tests/peers/forge_rtps.py");
    let (adv, forge) = (adv.display(), forge.display());
    let script = format!(
        r#"rss() {{ awk '/VmRSS/{{print $2}}' /proc/$1/status; }}
{adv} 2>/dev/null & A=$!
sleep 1.5; R0=$(rss $A)
python3 {forge} $ROS_DOMAIN_ID plain 50000 127.0.0.1 >/dev/null; sleep 2; R1=$(rss $A)
sleep 12; R2=$(rss $A)
kill -0 $A && echo "prefixes $R0 $R1 $R2"
kill -INT $A; wait $A"#
    );
    let o = in_netns(&script, 47);
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let kb: Vec<f64> = out
        .lines()
        .find_map(|l| l.strip_prefix("prefixes "))
        .unwrap_or_else(|| panic!("no prefixes line (node died?)\n{}", text(&o)))
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    let per_prefix = (kb[1] - kb[0]) * 1024.0 / 50_000.0;
    assert!(
        (300.0..3000.0).contains(&per_prefix),
        "{per_prefix:.0} bytes per new prefix (RSS kB {kb:?})"
    );
    assert!(
        kb[2] > kb[1] - 0.1 * (kb[1] - kb[0]),
        "the memory came back (RSS kB {kb:?})"
    );
}

/// SIGTERM to a running mission.sh stops every node and exits 143 (128 + 15, as a
/// shell reports it; it used to say 130, SIGINT's), leaving no node behind.
#[test]
fn mission_script_stops_on_sigterm_with_its_exit_code() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let o = in_netns(
        &format!(
            "launch_scripts/mission.sh --no-isolate --task multi-goal --method advisor-only --episodes 0 --run-dir {} & M=$!; sleep 4; kill -TERM $M; wait $M; echo rc=$?; sleep 0.5; \
             if pgrep -f 'sarcoach-(simulator|advisor|learner) ' >/dev/null; then echo leftover; else echo clean; fi",
            run.display()
        ),
        49,
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("rc=143"), "{}", text(&o));
    assert!(out.contains("clean"), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("stopping (SIGTERM)"),
        "{}",
        text(&o)
    );
}

/// kill -9 of mission.sh stops every node it started (each has its launcher as parent-death
/// signal source: it used to leave them all running and flying). Under `--bag`, a recorder killed
/// with SIGKILL mid-run leaves the graph flying to its last episode: mission.sh says the bag was
/// cut short and exits 0 (it used to stop the whole mission).
#[test]
fn nodes_stop_with_a_killed_launcher_and_fly_on_without_a_killed_recorder() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    // `[s]`: the pattern must not match this script's own command line.
    let nodes = "pgrep -f '[s]arcoach-(simulator|advisor|learner|recorder) ' >/dev/null";
    let script = format!(
        "launch_scripts/mission.sh --no-isolate --task multi-goal --method advisor-only --episodes 0 --run-dir {d}/run1 2>{d}/m1.log & M=$!; sleep 4; \
         if {nodes}; then echo running; fi; kill -9 $M; sleep 2; if {nodes}; then echo leftover; else echo clean; fi; \
         launch_scripts/mission.sh --no-isolate --task multi-goal --method advisor-only --episodes 30 --seed 6 --bag {d}/bag --run-dir {d}/run2 > {d}/m2.log 2>&1 & M=$!; \
         for i in $(seq 300); do grep -q 'recording ' {d}/run2/recorder.log 2>/dev/null && break; sleep 0.05; done; sleep 1; \
         pkill -9 -f '[s]arcoach-recorder '; sleep 0.5; kill -0 $M && echo flying; wait $M; echo rc=$?; \
         if {nodes}; then echo leftover2; else echo clean2; fi"
    );
    let o = in_netns(&script, 69);
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let logs = format!(
        "{}\n--- m1\n{}\n--- m2\n{}",
        text(&o),
        read(dir.path(), "m1.log"),
        read(dir.path(), "m2.log")
    );
    assert!(
        out.contains("running") && out.contains("clean") && !out.contains("leftover\n"),
        "nodes outlived a killed mission.sh:\n{logs}"
    );
    assert!(
        out.contains("flying"),
        "the mission stopped with its recorder:\n{logs}"
    );
    assert!(out.contains("rc=0") && out.contains("clean2"), "{logs}");
    let m2 = read(dir.path(), "m2.log");
    assert!(
        m2.contains("the recorder died") && m2.contains("cut short"),
        "{logs}"
    );
    let episodes = read(dir.path(), "run2/episodes.jsonl");
    assert_eq!(episodes.lines().count(), 30, "{logs}");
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
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (i, jump) in [3600, -3600].into_iter().enumerate() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let cfg = cyclone_config(d);
        let dd = d.display();
        let script = format!(
            "launch_scripts/mission.sh --vehicle --task multi-goal --goals 16,10 --terminal 16,16 --method advisor-only --run-dir {dd}/run > {dd}/launch.log 2>&1 & L=$!; \
             sleep 2; CYCLONEDDS_URI=file://{cfg} timeout 90 {py} tests/peers/foreign_vehicle.py 10.0 10.0 20 40 2 {jump} > {dd}/vehicle.json 2> {dd}/vehicle.log; \
             wait $L; echo $? > {dd}/launch.rc",
            cfg = cfg.display(),
            py = python().display()
        );
        let o = in_netns(&script, 82 + i as u16);
        let logs = format!(
            "{}\nlaunch: {}\nvehicle: {}\nmission.log:\n{}\nlearner.log:\n{}",
            text(&o),
            read(d, "launch.log"),
            read(d, "vehicle.log"),
            read(d, "run/mission.log"),
            read(d, "run/learner.log")
        );
        assert_eq!(read(d, "launch.rc").trim(), "0", "jump {jump} s: {logs}");
        let v: Value = serde_json::from_str(&read(d, "vehicle.json"))
            .unwrap_or_else(|e| panic!("jump {jump} s: {e}\n{logs}"));
        assert_eq!(
            v["outcome"], 1,
            "jump {jump} s: the mission ends in success: {v}\n{logs}"
        );
        // At 20 Hz the flight after the jump is many steps; all but the first second's judged.
        let after = v["judged_after_jump"].as_u64().unwrap();
        assert!(
            after >= 40,
            "jump {jump} s: {after} steps judged after the jump: {v}\n{logs}"
        );
        let mission = read(d, "run/mission.log");
        assert_eq!(
            mission.matches("back in step").count(),
            1,
            "jump {jump} s: {logs}"
        );
    }
}

/// A reliable reader outside the graph killed with SIGKILL (a `ros2 topic echo` with reliable QoS,
/// a bridge) stays matched, never acknowledging again, for its participant's whole announced
/// lease (120 s here): it used to hold every reliable writer of a lockstep graph back for that
/// long once 8,192 samples were unacknowledged. Each writer it holds back is made again: the
/// mission flies on to its last episode long before the lease ends, and its episodes are the
/// undisturbed ones.
#[test]
fn a_killed_reliable_reader_holds_the_graph_back_for_a_moment_only() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let cfg = cyclone_config_with(dir.path(), "<LeaseDuration>120s</LeaseDuration>");
    // Enough steps after the kill for every per-step writer to reach 8,192 unacknowledged samples.
    let mission = "launch_scripts/mission.sh --no-isolate --task moving-target --method advisor-only --episodes 60 --seed 4";
    let script = format!(
        "export CYCLONEDDS_URI=file://{cfg}; \
         echo t0=$(date +%s.%N); {mission} --run-dir {d}/alone > {d}/alone.log 2>&1; echo alone=$?; echo t1=$(date +%s.%N); \
         {py} tests/peers/cyclone_peer.py dead 20 > {d}/dead.json 2> {d}/dead.err & R=$!; \
         {mission} --run-dir {d}/run > {d}/run.log 2>&1 & M=$!; \
         for i in $(seq 600); do [ -s {d}/dead.json ] && break; sleep 0.05; done; kill -9 $R; echo t2=$(date +%s.%N); \
         ( sleep 90; kill $M ) 2>/dev/null & W=$!; wait $M; echo rc=$?; echo t3=$(date +%s.%N); kill $W 2>/dev/null; true",
        cfg = cfg.display(),
        py = python().display()
    );
    let o = in_netns(&script, 86);
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let logs = || {
        let mut t = format!(
            "{}\n--- reader\n{}{}",
            text(&o),
            read(dir.path(), "dead.json"),
            read(dir.path(), "dead.err")
        );
        for n in [
            "run.log",
            "run/simulator.log",
            "run/advisor.log",
            "run/learner.log",
        ] {
            t += &format!("\n--- {n}\n{}", read(dir.path(), n));
        }
        t
    };
    assert!(
        out.contains("alone=0"),
        "{}\n{}",
        logs(),
        read(dir.path(), "alone.log")
    );
    let counts: Value = serde_json::from_str(read(dir.path(), "dead.json").trim())
        .unwrap_or_else(|e| panic!("{e}\n{}", logs()));
    for t in ["rt/mission", "rt/advice", "rt/cmd_vel", "rt/tf"] {
        assert!(
            counts[t].as_u64().unwrap_or(0) >= 20,
            "the reader never matched {t}\n{}",
            logs()
        );
    }
    assert!(
        out.contains("rc=0"),
        "the killed reader held the graph back:\n{}",
        logs()
    );
    for (node, topic) in [
        ("simulator", "/mission"),
        ("simulator", "/tf"),
        ("advisor", "/advice"),
        ("learner", "/cmd_vel"),
    ] {
        let log = read(dir.path(), &format!("run/{node}.log"));
        assert!(
            log.contains(&format!(
                "publishing {topic}: a matched reliable reader has acknowledged none"
            )),
            "{node} never made {topic} again:\n{}",
            logs()
        );
    }
    let outcomes = |run: &str| -> Vec<(String, u64)> {
        lines(&dir.path().join(run).join("episodes.jsonl"))
            .iter()
            .map(|e| (e["outcome"].to_string(), e["steps"].as_u64().unwrap()))
            .collect()
    };
    let alone = outcomes("alone");
    assert_eq!(alone.len(), 60);
    assert_eq!(outcomes("run"), alone, "{}", logs());
}

/// A process holding the default user-traffic UDP port of DDS participant 0 (as a Fast DDS
/// participant starting at the same instant may) does not freeze the graph. rustdds would bind an
/// ephemeral port instead yet announce its writers on the default one, so the late advisor's
/// reader could never ask the simulator's `tf_static` writer for the transforms written before
/// it matched; the simulator, and then the advisor or the learner, make their participants again
/// under the next free participant id, and the episode is flown.
#[test]
fn a_foreign_process_on_a_default_dds_port_does_not_freeze_the_graph() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let b = bin_dir();
    let b = b.display();
    // Domain 57, participant 0: 7400 + 250 * 57 + 11.
    let script = format!(
        "python3 -c 'import socket,time; s=socket.socket(socket.AF_INET,socket.SOCK_DGRAM); s.bind((\"0.0.0.0\",21661)); print(\"held\",flush=True); time.sleep(60)' & H=$!; \
         sleep 0.5; P='--ros-args -p graph.episodes:=1'; \
         {b}/sarcoach-simulator $P -p graph.startup_timeout_s:=10 2>{d}/sim.log & S=$!; sleep 1.5; \
         {b}/sarcoach-advisor 2>{d}/adv.log & A=$!; \
         {b}/sarcoach-learner --no-save $P -p graph.method:=advisor-only 2>{d}/lrn.log & L=$!; \
         wait $S; echo sim=$?; wait $L; kill -INT $A; wait $A; kill $H"
    );
    let o = in_netns(&script, 57);
    let (sim, adv) = (read(dir.path(), "sim.log"), read(dir.path(), "adv.log"));
    let out = text(&o);
    assert!(out.contains("held"), "the port holder did not start: {out}");
    assert!(
        out.contains("sim=0") && sim.contains("episode 0: Some("),
        "{out}\nsim:\n{sim}\nadv:\n{adv}"
    );
    let remade = |log: &str| {
        log.contains(
            "holds UDP port 21661, the DDS user-traffic port of participant 0 in domain 57",
        ) && log.contains("making the participant again")
    };
    // The simulator starts alone; of the advisor and the learner, started together, the one that
    // takes participant 0 first makes its participant again.
    let lrn = read(dir.path(), "lrn.log");
    assert!(remade(&sim), "sim:\n{sim}");
    assert!(remade(&adv) || remade(&lrn), "adv:\n{adv}\nlrn:\n{lrn}");
}

/// Nodes started by hand in lockstep: when the simulator is killed with SIGKILL, the advisor and
/// the learner say that no step has come since (they used to wait silently forever), naming
/// their inputs' matched publishers.
#[test]
fn survivors_of_a_killed_simulator_say_that_no_step_comes() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let b = bin_dir();
    let b = b.display();
    let script = format!(
        "P='--ros-args -p graph.quiet_warn_s:=1.0 -p graph.episodes:=0'; \
         {b}/sarcoach-advisor $P 2>{d}/adv.log & A=$!; \
         {b}/sarcoach-learner --no-save $P -p graph.method:=advisor-only 2>{d}/lrn.log & L=$!; \
         {b}/sarcoach-simulator $P 2>{d}/sim.log & S=$!; \
         sleep 5; kill -9 $S; sleep 3.5; kill -INT $A $L; wait $A $L"
    );
    let o = in_netns(&script, 70);
    for log in ["adv.log", "lrn.log"] {
        let t = read(dir.path(), log);
        // The line after the kill names the inputs' matched publishers: the killed simulator's
        // writers stay matched (count 1) until its announced lease runs out, so the line says
        // that steps stopped coming, whatever the count.
        assert!(
            t.lines().any(|l| l.contains("no complete step for")
                && l.contains("the simulator or vehicle stopped")
                && l.contains("/mission ")),
            "{log}:\n{t}\n{}\nsim:\n{}",
            text(&o),
            read(dir.path(), "sim.log")
        );
    }
}

/// `mission.sh --secure` makes the keystore when it is missing and reuses it after, and every
/// node runs enrolled (DDS Security on, Enforce); a directory that is not a keystore is refused.
#[test]
fn mission_secure_makes_or_reuses_a_keystore_and_enrols_every_node() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let run = |n: u32| {
        format!(
            "launch_scripts/mission.sh --no-isolate --secure --keystore {d}/ks --task multi-goal --method advisor-only --episodes 1 --seed 3 --run-dir {d}/run{n} 2>{d}/m{n}.log; echo rc{n}=$?"
        )
    };
    let script = format!(
        "{}; {}; mkdir {d}/notks; launch_scripts/mission.sh --no-isolate --secure --keystore {d}/notks --episodes 1 2>{d}/m3.log; echo rc3=$?",
        run(1),
        run(2)
    );
    let o = in_netns(&script, 71);
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let logs = format!(
        "{}\n{}\n{}\n{}",
        text(&o),
        read(dir.path(), "m1.log"),
        read(dir.path(), "m2.log"),
        read(dir.path(), "m3.log")
    );
    assert!(
        out.contains("rc1=0") && out.contains("rc2=0") && out.contains("rc3=2"),
        "{logs}"
    );
    assert!(
        read(dir.path(), "m1.log").contains("making the keystore"),
        "{logs}"
    );
    assert!(
        read(dir.path(), "m2.log").contains("DDS Security with the keystore"),
        "{logs}"
    );
    assert!(
        read(dir.path(), "m3.log").contains("is not a keystore"),
        "{logs}"
    );
    for n in [1, 2] {
        for node in ["simulator", "advisor", "learner"] {
            let log = read(dir.path(), &format!("run{n}/{node}.log"));
            assert!(
                log.contains("DDS Security on: enclave /sarcoach/"),
                "run {n}, {node}:\n{log}"
            );
        }
    }
}

/// Realtime: beside a good publisher (20 Hz, forward at 1 m/s), a bad one at
/// 50 Hz whose frame_id is a newline, a forged log line and 60 kB. The vehicle keeps obeying the
/// last valid command (it travels nearly the full 1 m/s; it used to hold whenever the bad command
/// was the newest), and the simulator's log stays short: at most one rejection line per second
/// with the count of the others, the peer's text escaped and cut, no forged line.
#[test]
fn a_bad_publisher_neither_displaces_valid_commands_nor_floods_the_log() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let o = simulator_with_cyclone_peer(
        dir.path(),
        "-p graph.mode:=realtime -p graph.episodes:=0 -p world.obstacle_density:=0.0",
        "bad 4 50 1.0",
        51,
    );
    assert!(o.status.success(), "{}", text(&o));
    let v: Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    let path = v["path"].as_f64().unwrap();
    assert!(
        path > 0.75 * 4.0,
        "the vehicle travelled {path} m in 4 s at 1 m/s: valid commands were displaced ({v})"
    );
    let log = std::fs::read_to_string(dir.path().join("sim.log")).unwrap();
    assert!(log.len() < 16_000, "{} bytes of log in 4 s", log.len());
    assert!(
        !log.lines()
            .any(|l| l.contains("FORGED") && !l.contains("rejected cmd_vel")),
        "a forged line:\n{log}"
    );
    let rejections = log.matches("rejected cmd_vel").count();
    assert!(
        (1..=6).contains(&rejections),
        "{rejections} rejection lines:\n{log}"
    );
    assert!(log.contains("more like it left out"), "{log}");
}

/// The text of `dir/name`, or "" if it is missing.
fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_default()
}

/// Runs `mission` alone (run dir `solo`), then again (run dir `a`, at most 60 s) while `beside`
/// runs, and checks that the second run succeeded with exactly the episodes of the first.
fn alone_then_beside(dir: &Path, mission: &str, beside: &str, domain: u16, what: &str) {
    let d = dir.display();
    let script = format!(
        "{mission} --run-dir {d}/solo > /dev/null || exit 1; \
         (timeout 60 {mission} --run-dir {d}/a > {d}/a.out 2>&1; echo $? > {d}/a.rc) & {beside}; wait"
    );
    let o = in_netns(&script, domain);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        read(dir, "a.rc").trim(),
        "0",
        "the graph beside {what} failed or froze:\n{}",
        read(dir, "a.out")
    );
    let solo = lines(&dir.join("solo/episodes.jsonl"));
    assert_eq!(solo.len(), 10);
    assert_eq!(
        lines(&dir.join("a/episodes.jsonl")),
        solo,
        "{what} changed the graph's episodes"
    );
}

/// A second graph started on the same domain without its own namespace is refused (its first
/// node to find its name taken exits non-zero with a message naming `--ns` and
/// `ROS_DOMAIN_ID`), and the graph already running gives exactly the episodes it gives alone.
#[test]
fn a_second_graph_without_its_own_namespace_is_refused() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let m = "launch_scripts/mission.sh --no-isolate --task multi-goal --method advisor-only --episodes 10 --seed 6";
    // B starts once A's learner is up.
    let b = format!(
        "for i in $(seq 200); do grep -q ' on /cmd_vel' {d}/a/learner.log 2>/dev/null && break; sleep 0.05; done; \
         timeout 60 {m} --run-dir {d}/b > {d}/b.out 2>&1; echo $? > {d}/b.rc"
    );
    alone_then_beside(dir.path(), m, &b, 61, "a second graph");
    assert_ne!(
        read(dir.path(), "b.rc").trim(),
        "0",
        "graph B was not refused:\n{}",
        read(dir.path(), "b.out")
    );
    let b = read(dir.path(), "b.out");
    assert!(
        b.contains("is already on ROS_DOMAIN_ID 61")
            && b.contains("--ns")
            && b.contains("ROS_DOMAIN_ID"),
        "{b}"
    );
}

/// Two graphs without `--ns` on one domain, started 0.3 s apart so that each node's start-up
/// check sees the other graph's namesake: the graph started first flies all its episodes,
/// undisturbed (each of its nodes used to refuse or not by its own timing, so both graphs lost a
/// node); the later one refuses and flies none.
#[test]
fn of_two_graphs_started_together_the_first_flies_whole_and_the_later_refuses() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let m = "launch_scripts/mission.sh --no-isolate --task multi-goal --method advisor-only --episodes 10 --seed 6";
    let b =
        format!("sleep 0.3; timeout 60 {m} --run-dir {d}/b > {d}/b.out 2>&1; echo $? > {d}/b.rc");
    alone_then_beside(dir.path(), m, &b, 67, "a graph started 0.3 s later");
    let out = read(dir.path(), "b.out");
    assert_ne!(
        read(dir.path(), "b.rc").trim(),
        "0",
        "graph B was not refused:\n{out}"
    );
    assert!(
        out.contains("is already on ROS_DOMAIN_ID 67") && out.contains("of a graph started"),
        "{out}"
    );
    let flown = std::fs::read_to_string(dir.path().join("b/episodes.jsonl")).unwrap_or_default();
    assert_eq!(flown.lines().count(), 0, "graph B flew:\n{out}");
    // The first graph's nodes saw the later one and went on.
    let a: String = ["simulator", "advisor", "learner"]
        .iter()
        .map(|n| read(dir.path(), &format!("a/{n}.log")))
        .collect();
    assert!(a.contains("that graph refuses, this one goes on"), "{a}");
}

/// A foreign participant (Cyclone DDS) copies one real step of the graph and republishes it
/// stamped far ahead, ten times: the lockstep graph neither freezes (without the stamp rule it
/// stopped for good) nor changes its episodes, and the advisor's log says what it dropped and
/// that its inputs have a second publisher.
#[test]
fn forged_steps_from_a_foreign_publisher_neither_freeze_nor_change_the_graph() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let m = "launch_scripts/mission.sh --no-isolate --task multi-goal --method advisor-only --episodes 10 --seed 6";
    let forger = format!(
        "{} tests/peers/cyclone_peer.py forge 10 > {}/peer.json",
        python().display(),
        dir.path().display()
    );
    alone_then_beside(dir.path(), m, &forger, 62, "forged steps");
    let peer: Value = serde_json::from_str(&read(dir.path(), "peer.json"))
        .unwrap_or_else(|e| panic!("{e}: {}", read(dir.path(), "peer.json")));
    assert_eq!(peer["sets"], 10, "the forger saw no complete step");
    let log = read(dir.path(), "a/advisor.log");
    // The forged stamps are 1000000 s + i; the first set may go out before the advisor's reader
    // has matched the forger's writer (best effort, a loaded machine), so any of them will do.
    assert!(log.contains("dropped a message stamped 100000"), "{log}");
    assert!(
        log.contains("more than one publisher on /scan (2)"),
        "{log}"
    );
}

/// A keystore made by `launch_scripts/keystore.sh` in `dir/ks`; its path.
fn keystore(dir: &Path) -> PathBuf {
    let ks = dir.join("ks");
    let o = Command::new("bash")
        .arg(root().join("launch_scripts/keystore.sh"))
        .arg(&ks)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    ks
}

/// The environment that turns DDS Security on with keystore `ks` (missing files are errors).
fn secure_env(ks: &Path) -> String {
    format!(
        "ROS_SECURITY_ENABLE=true ROS_SECURITY_KEYSTORE={} ROS_SECURITY_STRATEGY=Enforce",
        ks.display()
    )
}

/// Under DDS Security (SROS2 keystore from launch_scripts/keystore.sh: authentication, join
/// access control, encrypted discovery and RTPS) the graph gives exactly the episodes it gives
/// without; a node in an enclave whose permissions do not allow a topic cannot make it — the
/// learner started with the advisor's enclave is refused its `advice` subscription and its
/// `cmd_vel` publisher, with an error naming the topic and the enclave.
#[test]
fn secured_graph_runs_its_episodes_and_permissions_bind() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let ks = keystore(dir.path());
    let d = dir.path().display();
    let m = "launch_scripts/mission.sh --no-isolate --task moving-target --method hsac --episodes 2 --seed 4";
    let env = secure_env(&ks);
    let script = format!(
        "{m} --run-dir {d}/plain > /dev/null || exit 1; env {env} {m} --run-dir {d}/secure > {d}/secure.out 2>&1 || {{ cat {d}/secure.out; exit 1; }}; \
         env {env} timeout 20 {}/sarcoach-learner --no-save --ros-args -e /sarcoach/advisor > {d}/wrong.out 2>&1; echo $? > {d}/wrong.rc",
        bin_dir().display()
    );
    let o = in_netns(&script, 63);
    assert!(o.status.success(), "{}", text(&o));
    let plain = lines(&dir.path().join("plain/episodes.jsonl"));
    assert_eq!(plain.len(), 2);
    assert_eq!(
        lines(&dir.path().join("secure/episodes.jsonl")),
        plain,
        "DDS Security changed the episodes"
    );
    for node in ["simulator", "advisor", "learner"] {
        let log = read(dir.path(), &format!("secure/{node}.log"));
        assert!(
            log.contains(&format!("DDS Security on: enclave /sarcoach/{node}")),
            "{node}: {log}"
        );
    }
    assert_eq!(
        read(dir.path(), "wrong.rc").trim(),
        "1",
        "{}",
        read(dir.path(), "wrong.out")
    );
    let wrong = read(dir.path(), "wrong.out");
    assert!(
        wrong.contains("/advice")
            && wrong.contains("not allowed by security")
            && wrong.contains("/sarcoach/advisor"),
        "{wrong}"
    );
}

/// A participant that is not enrolled (Eclipse Cyclone DDS without security) beside a secured
/// simulator reads no scan or odometry and cannot move the vehicle: its command writer is never
/// matched, and the simulator gives up on having no commander.
#[test]
fn an_unenrolled_participant_neither_reads_nor_commands_a_secured_graph() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let ks = keystore(dir.path());
    let cfg = cyclone_config(dir.path());
    let d = dir.path().display();
    let script = format!(
        "export CYCLONEDDS_URI=file://{}; env {} {}/sarcoach-simulator --ros-args -e /sarcoach/simulator -p graph.startup_timeout_s:=8 2> {d}/sim.log & SIM=$!; \
         {} tests/peers/cyclone_peer.py 5 1.0 6 > {d}/peer.json; wait $SIM; echo $? > {d}/sim.rc",
        cfg.display(),
        secure_env(&ks),
        bin_dir().display(),
        python().display()
    );
    let o = in_netns(&script, 64);
    assert!(o.status.success(), "{}", text(&o));
    let peer: Value = serde_json::from_str(&read(dir.path(), "peer.json"))
        .unwrap_or_else(|e| panic!("{e}: {}", read(dir.path(), "peer.json")));
    assert_eq!(
        peer["steps"].as_array().map(Vec::len),
        Some(0),
        "the unenrolled peer read the secured graph: {peer}"
    );
    assert_eq!(peer["answered"], 0);
    let log = read(dir.path(), "sim.log");
    assert_eq!(read(dir.path(), "sim.rc").trim(), "1", "{log}");
    assert!(
        log.contains("DDS Security on") && log.contains("no publisher on /cmd_vel"),
        "{log}"
    );
}

/// An enrolled participant of another implementation — Cyclone DDS's C library (Debian's
/// libddsc0debian, which ships the DDS Security plugins), in an enclave with the learner's
/// permissions — reads the secured simulator's scans and drives it with commands.
#[test]
#[ignore = "rustdds 0.15.1 and Cyclone DDS 0.10.2 do not complete the DDS Security handshake (docs/rustdds-security-interop.md); needs cyclonedds-dev, cyclonedds-tools, libddsc0debian"]
fn enrolled_cyclone_peer_interoperates_under_dds_security() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let src = root().join("tests/peers/secure_peer");
    let ok = |c: &mut Command| {
        let o = c.output().unwrap();
        assert!(o.status.success(), "{c:?}: {}", text(&o));
    };
    ok(Command::new("idlc")
        .current_dir(dir.path())
        .arg(src.join("peer_types.idl")));
    ok(Command::new("gcc")
        .current_dir(dir.path())
        .args(["-O2", "-o", "peer"])
        .arg(src.join("peer.c"))
        .args(["peer_types.c", "-I.", "-lddsc"]));
    let ks = dir.path().join("ks");
    ok(Command::new("bash")
        .arg(root().join("launch_scripts/keystore.sh"))
        .arg(&ks)
        .args(["--enclave", "peer/learner:learner"]));
    let (e, lib) = (
        ks.join("enclaves/peer/learner"),
        "/usr/lib/x86_64-linux-gnu/libddsc0debian",
    );
    let f = |name: &str| format!("file:{}", e.join(name).display());
    let cfg = dir.path().join("cyclone-secure.xml");
    std::fs::write(
        &cfg,
        format!(
            "<CycloneDDS><Domain Id=\"any\"><General><AllowMulticast>false</AllowMulticast></General>\
             <Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer Address=\"127.0.0.1\"/></Peers></Discovery><Security>\
             <Authentication><Library path=\"{lib}/libdds_security_auth.so\" initFunction=\"init_authentication\" finalizeFunction=\"finalize_authentication\"/>\
             <IdentityCA>{}</IdentityCA><IdentityCertificate>{}</IdentityCertificate><PrivateKey>{}</PrivateKey></Authentication>\
             <AccessControl><Library path=\"{lib}/libdds_security_ac.so\" initFunction=\"init_access_control\" finalizeFunction=\"finalize_access_control\"/>\
             <PermissionsCA>{}</PermissionsCA><Governance>{}</Governance><Permissions>{}</Permissions></AccessControl>\
             <Cryptographic><Library path=\"{lib}/libdds_security_crypto.so\" initFunction=\"init_crypto\" finalizeFunction=\"finalize_crypto\"/></Cryptographic>\
             </Security></Domain></CycloneDDS>",
            f("identity_ca.cert.pem"),
            f("cert.pem"),
            f("key.pem"),
            f("permissions_ca.cert.pem"),
            f("governance.p7s"),
            f("permissions.p7s")
        ),
    )
    .unwrap();
    let d = dir.path().display();
    let script = format!(
        "export CYCLONEDDS_URI=file://{}; env {} {}/sarcoach-simulator --ros-args -e /sarcoach/simulator 2> {d}/sim.log & SIM=$!; \
         {d}/peer 20 1.0 30 > {d}/peer.json; kill -INT $SIM; wait $SIM",
        cfg.display(),
        secure_env(&ks),
        bin_dir().display()
    );
    let o = in_netns(&script, 65);
    assert!(
        o.status.success(),
        "{}\n{}",
        text(&o),
        read(dir.path(), "sim.log")
    );
    let peer: Value = serde_json::from_str(&read(dir.path(), "peer.json"))
        .unwrap_or_else(|e| panic!("{e}: {}", read(dir.path(), "peer.json")));
    assert_eq!(peer["steps"], 20, "{peer}\n{}", read(dir.path(), "sim.log"));
    assert_eq!(peer["rays"], 36);
    assert_eq!(peer["answered"], 20);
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
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let bin = bin_dir();
    let script = format!(
        "{b}/sarcoach-recorder --output {d}/bag --ros-args -p graph.flush_every_s:=0.5 2> {d}/rec.log & REC=$!; \
         for i in $(seq 200); do grep -q 'recording ' {d}/rec.log && break; sleep 0.05; done; sleep 0.5; \
         launch_scripts/mission.sh --no-isolate --task multi-goal --method advisor-only --episodes 40 --seed 6 --run-dir {d}/run > {d}/mission.out 2>&1 & M=$!; \
         for i in $(seq 400); do [ $(stat -c %s {d}/bag/bag_0.mcap 2>/dev/null || echo 0) -gt 4000000 ] && break; sleep 0.05; done; \
         date +%s%N > {d}/kill_ns; kill -9 $REC; wait $M; echo $? > {d}/mission.rc",
        b = bin.display()
    );
    let o = in_netns(&script, 66);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        read(dir.path(), "mission.rc").trim(),
        "0",
        "{}",
        read(dir.path(), "mission.out")
    );
    // The dead recorder held nothing back (a dead reliable reader stalled every reliable writer
    // of the graph for rustdds's 50 s participant lease).
    for node in ["simulator", "advisor", "learner"] {
        let log = read(dir.path(), &format!("run/{node}.log"));
        assert!(
            !log.contains("WouldBlock"),
            "{node} was held back by the killed recorder:\n{log}"
        );
    }
    let bag = dir.path().join("bag");
    assert!(!bag.join("metadata.yaml").exists());
    let rosbags = |bag: &Path| {
        Command::new(python())
            .arg(root().join("tests/peers/read_bag.py"))
            .arg(bag)
            .arg("--odom")
            .output()
            .unwrap()
    };
    assert!(
        !rosbags(&bag).status.success(),
        "a killed recorder's bag opened without reindexing"
    );

    let r = Command::new(bin.join("sarcoach-recorder"))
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
    let o = rosbags(&bag);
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
    let kill_ns: u64 = read(dir.path(), "kill_ns").trim().parse().unwrap();
    let last_ns = v["odom_samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s[0].as_u64().unwrap())
        .max()
        .unwrap();
    let lost_s = (kill_ns as f64 - last_ns as f64) / 1e9;
    assert!(
        (0.0..1.5).contains(&lost_s),
        "{lost_s:.2} s before the kill lost (flush every 0.5 s)"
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
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let fast = dir.path().join("fast.yaml");
    std::fs::write(
        &fast,
        "simulator:\n  ros__parameters:\n    graph:\n      rate_hz: 400.0\n      watchdog_ms: 50\n",
    )
    .unwrap();
    let o = in_netns(
        &format!(
            "launch_scripts/mission.sh --no-isolate --task multi-goal --method hdqn --mode realtime --episodes 1 --seed 3 --run-dir {d}/run -- --params-file {}",
            fast.display()
        ),
        67,
    );
    assert!(o.status.success(), "{}", text(&o));
    let log = read(dir.path(), "run/learner.log");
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
    let ck: Value =
        serde_json::from_str(&read(dir.path(), "run/checkpoint/checkpoint.json")).unwrap();
    assert_eq!(
        ck["counters"]["env_steps"].as_u64(),
        Some(seen - not_ours),
        "stored transitions: {stats}"
    );
}

/// With the option memory of older kernels (`net.core.optmem_max` = 20 KiB, set in the test's own
/// namespace) the full ingress program does not fit; the node attaches the longest walk that does,
/// says so, and the forged 1e9-byte fragment still costs it nothing.
#[test]
fn with_a_small_option_memory_the_filter_shrinks_and_still_stops_the_forged_fragment() {
    if !can_run(&[Need::Netns, Need::Python]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let script = format!(
        r#"sysctl -w net.core.optmem_max=20480 >/dev/null
rss() {{ awk '/VmRSS/{{print $2}}' /proc/$1/status; }}
{adv} 2> {d}/adv.log & A=$!
sleep 1.5; R0=$(rss $A)
python3 {forge} $ROS_DOMAIN_ID claim 1 >/dev/null; sleep 1; R1=$(rss $A)
kill -0 $A && echo "alive $R0 $R1"
kill -INT $A; wait $A"#,
        adv = bin_dir().join("sarcoach-advisor").display(),
        forge = root().join("tests/peers/forge_rtps.py").display()
    );
    let o = in_netns(&script, 49);
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let log = read(dir.path(), "adv.log");
    let row: Vec<f64> = out
        .lines()
        .find(|l| l.starts_with("alive "))
        .unwrap_or_else(|| panic!("the node died\n{}\n{log}", text(&o)))
        .split_whitespace()
        .skip(1)
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(
        row[1] - row[0] < 20_000.0,
        "the forged fragment cost {} kB",
        row[1] - row[0]
    );
    assert!(log.contains("reduced to a walk of"), "{log}");
}

/// The goals and terminal of episode 0 of a graph run with `seed` on `task` (at obstacle density
/// `density`, the shipped one if `None`), as `-p` values for
/// the mission node: the world the simulator generates, generated here in-process.
fn mission_node_args(task: &str, seed: u64, density: Option<f64>) -> String {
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
    format!(
        "-p graph.task:={task} -p graph.goals_m:=[{}] -p graph.terminal_m:=[{:?},{:?}]",
        goals.join(","),
        w.terminal.x,
        w.terminal.y
    )
}

/// Advisor, mission node (with `mission_args`) and learner, then the simulator with its own
/// `mission` moved to `mission_sim`, all reading `overrides` (a parameter file) in `d`, on
/// `domain`. The simulator starts last, once everyone has subscribed (after graph.unique_check_s),
/// so that a realtime vehicle's first steps find them; in lockstep it waits for the learner anyway.
/// The exit codes are on stdout (`learner L simulator S mission M`); the second value is every log.
fn simulator_beside_the_mission_node(
    d: &Path,
    overrides: &str,
    mission_args: &str,
    domain: u16,
) -> (Output, String) {
    std::fs::write(d.join("overrides.yaml"), overrides).unwrap();
    let (b, p) = (
        bin_dir().display().to_string(),
        format!(
            "--ros-args --params-file {}",
            d.join("overrides.yaml").display()
        ),
    );
    let dd = d.display();
    let script = format!(
        "{b}/sarcoach-advisor {p} 2> {dd}/advisor.log & A=$!; \
         {b}/sarcoach-mission {p} {mission_args} 2> {dd}/mission.log & M=$!; \
         {b}/sarcoach-learner --no-save --episodes-out {dd}/episodes.jsonl {p} 2> {dd}/learner.log & L=$!; \
         sleep 2.5; timeout -s INT 120 {b}/sarcoach-simulator {p} -r mission:=mission_sim 2> {dd}/sim.log; S=$?; \
         wait $L; L=$?; sleep 0.5; kill -INT $A $M; wait $A; wait $M; M=$?; echo learner $L simulator $S mission $M"
    );
    let o = in_netns(&script, domain);
    let logs = format!(
        "{}\nmission.log:\n{}\nlearner.log:\n{}\nsim.log:\n{}",
        text(&o),
        read(d, "mission.log"),
        read(d, "learner.log"),
        read(d, "sim.log")
    );
    (o, logs)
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
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (i, (task, method, seed)) in [("multi_goal", "hdqn", 5u64), ("moving_target", "hsac", 3)]
        .into_iter()
        .enumerate()
    {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let overrides = format!(
            "/**:\n  ros__parameters:\n    graph:\n      seed: {seed}\n      episodes: 1\nsimulator:\n  ros__parameters:\n    scenario:\n      task: {task}\nlearner:\n  ros__parameters:\n    graph:\n      method: {method}\n"
        );
        let (o, logs) = simulator_beside_the_mission_node(
            d,
            &overrides,
            &mission_node_args(task, seed, None),
            70 + i as u16,
        );
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("learner 0 simulator 0 mission 0"),
            "{logs}"
        );
        let inproc = d.join("in.jsonl");
        let ck = d.join("ck");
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
        let (graph, local) = (lines(&d.join("episodes.jsonl")), lines(&inproc));
        assert_ne!(
            local[0]["outcome"], "collision",
            "{task}: pick a seed whose episode does not collide (the node's collision rule is the scan's, §G16)"
        );
        assert!(local[0]["updates"].as_u64().unwrap() > 0);
        assert_eq!(
            graph, local,
            "{task} {method}: the mission node's episode differs from the in-process one\n{logs}"
        );
        assert!(
            read(d, "mission.log").contains("mission over after"),
            "{logs}"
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
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (task, seed) = ("multi_goal", 5u64);
    for (i, wall) in [false, true].into_iter().enumerate() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let overrides = format!(
            "/**:\n  ros__parameters:\n    graph:\n      seed: {seed}\n      episodes: 1\n      mode: realtime\nsimulator:\n  ros__parameters:\n    world:\n      obstacle_density: 0.0\n    scenario:\n      task: {task}\n    graph:\n      rate_hz: 50.0\n      wall_stamps: {wall}\nlearner:\n  ros__parameters:\n    graph:\n      method: advisor-only\n"
        );
        let (o, logs) = simulator_beside_the_mission_node(
            d,
            &overrides,
            &mission_node_args(task, seed, Some(0.0)),
            72 + 4 * i as u16,
        );
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("learner 0 simulator 0 mission 0"),
            "wall stamps {wall}: {logs}"
        );
        let graph: Vec<Value> = read(d, "episodes.jsonl")
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(graph.len(), 1, "wall stamps {wall}: {logs}");
        let (outcome, steps) = (
            graph[0]["outcome"].as_str().unwrap().to_string(),
            graph[0]["steps"].as_u64().unwrap(),
        );
        assert_ne!(outcome, "collision", "wall stamps {wall}: {logs}");
        // The simulator's own line: "episode 0: Some(Success) after 111 steps, return …". Its first
        // steps may go out before the node's readers have matched its writers (best effort, realtime:
        // a subscriber joins a running vehicle), so the node may have judged a step or two fewer.
        let sim = read(d, "sim.log");
        let camel: String = outcome
            .split('_')
            .map(|w| w[..1].to_uppercase() + &w[1..])
            .collect();
        let tail = sim
            .split(&format!("episode 0: Some({camel}) after "))
            .nth(1)
            .unwrap_or_else(|| {
                panic!(
                    "wall stamps {wall}: the node ended {outcome}, the simulator otherwise\n{logs}"
                )
            });
        let sim_steps: u64 = tail.split(' ').next().unwrap().parse().unwrap();
        assert!(
            steps <= sim_steps && sim_steps - steps <= 2,
            "wall stamps {wall}: the node ended after {steps} steps, the simulator after {sim_steps}\n{logs}"
        );
    }
}

/// `ros2 param get/set` over the nodes' own parameter services (rcl_interfaces, as ros2-client
/// serves them), from another participant (`examples/param_client.rs`): a running node shows the
/// values it loaded and refuses every change with the reason, and the value stays (§G14); the
/// learner has no advisor parameter to show (§G22: it loads `/**` and its own block).
#[test]
fn running_nodes_show_their_parameters_and_refuse_changes() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let client = bin_dir().join("examples/param_client");
    assert!(
        client.exists(),
        "{} is missing: workspace_bins() builds the examples",
        client.display()
    );
    let dir = tempfile::tempdir().unwrap();
    let (b, d, c) = (
        bin_dir().display().to_string(),
        dir.path().display(),
        client.display(),
    );
    let script = format!(
        "{b}/sarcoach-advisor 2> {d}/adv.log & ADV=$!; {b}/sarcoach-learner --no-save -p graph.method:=hdqn 2> {d}/lrn.log & LRN=$!; \
         until grep -q 'advisor on' {d}/adv.log && grep -q 'learner hdqn on' {d}/lrn.log; do sleep 0.1; done; \
         {c} advisor get clearance.r_stop_m && {c} advisor set clearance.r_stop_m:=1.5 && {c} advisor get clearance.r_stop_m && \
         {c} learner set training.gamma:=0.5 && {c} learner get training.gamma clearance.r_stop_m; R=$?; kill -INT $ADV $LRN; wait $ADV $LRN; exit $R"
    );
    let o = in_netns(&script.replace("-p graph", "--ros-args -p graph"), 68);
    assert!(
        o.status.success(),
        "{}\nadvisor:\n{}\nlearner:\n{}",
        text(&o),
        read(dir.path(), "adv.log"),
        read(dir.path(), "lrn.log")
    );
    let got: Vec<Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let refused = |name: &str| json!({ "name": name, "successful": false, "reason": format!("sarcoach nodes read their parameters once, at start: `{name}` stays as it is; restart the node with --ros-args -p {name}:=VALUE") });
    assert_eq!(
        got,
        vec![
            json!({ "name": "clearance.r_stop_m", "value": 1.0 }),
            refused("clearance.r_stop_m"),
            json!({ "name": "clearance.r_stop_m", "value": 1.0 }),
            refused("training.gamma"),
            json!({ "name": "training.gamma", "value": 0.99 }),
            json!({ "name": "clearance.r_stop_m", "value": "NotSet" }),
        ],
        "{}",
        text(&o)
    );
}
