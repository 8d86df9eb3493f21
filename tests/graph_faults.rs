//! Faults and hostile peers: no network at start, forged and fuzzed RTPS, foreign sources, the
//! memory rustdds keeps per sender, signals and killed processes (launcher, recorder, simulator,
//! a reliable reader), a foreign process on a default DDS port, a bad publisher, second graphs
//! and forged steps. Real processes over real DDS on loopback, each run in its own network
//! namespace (`sarcoach_tests::harness`). Where a test measures over a period (memory after a
//! datagram has been handled, the graph beside a peer) it waits that period; everything else
//! waits on events.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use sarcoach_tests::harness::{
    Net, Pid, bin, cyclone_uri, lines, python, root, rss_kb, secs, serial,
};
use sarcoach_tests::{Need, can_run};
use serde_json::Value;
use std::process::Command;

/// `forge_rtps.py` with `args` (on the test's domain), run to its end.
fn forge(net: &mut Net, args: &[&str]) {
    let mut c = net.command("python3");
    c.arg(root().join("tests/peers/forge_rtps.py"))
        .arg(net.domain().to_string())
        .args(args);
    let st = net.run("forge", c, secs(120.0));
    assert!(st.success(), "forge_rtps.py {args:?}: {st}\n{}", net.logs());
}

/// The datagrams the kernel dropped on the UDP sockets of `pid`'s network namespace
/// (`/proc/PID/net/udp`, last column).
fn drops(pid: u32) -> f64 {
    std::fs::read_to_string(format!("/proc/{pid}/net/udp"))
        .unwrap()
        .lines()
        .skip(1)
        .filter_map(|l| {
            l.split_whitespace()
                .last()
                .and_then(|d| d.parse::<f64>().ok())
        })
        .sum()
}

/// An advisor started as `name` with `args`, once it is up.
fn advisor(net: &mut Net, name: &str, args: &[&str]) -> Pid {
    let a = net.node(name, "sarcoach-advisor", args);
    net.wait_for(a, "advisor on", secs(60.0));
    a
}

/// A handled datagram's effect on memory shows within this long.
const SETTLE_S: f64 = 1.0;

/// A node started before any interface has an IPv4 address would make a participant that announces
/// no locator and is never matched; instead it waits `graph.network_wait_s` and then says what is
/// wrong (here: loopback down in a fresh namespace). With loopback up it starts at once.
#[test]
fn a_node_without_network_waits_then_says_so() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    let adv = bin("sarcoach-advisor");
    // A namespace of its own, loopback left down.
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
    let mut net = Net::new(47);
    let a = advisor(
        &mut net,
        "adv",
        &["--ros-args", "-p", "graph.network_wait_s:=0.3"],
    );
    let st = net.stop(a, secs(30.0));
    assert!(
        st.success() && net.log(a).contains("advisor on /advice"),
        "{st}\n{}",
        net.logs()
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
    let _g = serial();
    let mut net = Net::new(48);
    let mut c = net.command("ip");
    c.args(["addr", "add", "10.9.9.1/32", "dev", "lo"]);
    assert!(net.run("addr", c, secs(10.0)).success(), "{}", net.logs());
    let settle = || std::thread::sleep(secs(SETTLE_S));
    let mut kb = |filter: bool| -> [f64; 4] {
        let a = advisor(
            &mut net,
            &format!("adv-{filter}"),
            &[
                "--ros-args",
                "-p",
                &format!("graph.ingress_filter:={filter}"),
            ],
        );
        let pid = net.pid(a);
        let r0 = rss_kb(pid);
        forge(&mut net, &["claim", "1"]);
        settle();
        let r1 = rss_kb(pid);
        if filter {
            forge(&mut net, &["fuzz", "4000"]);
            settle();
        }
        let r2 = rss_kb(pid);
        forge(&mut net, &["packed", "20", "40", "65000"]);
        settle();
        let r3 = rss_kb(pid);
        assert!(
            net.alive(a),
            "filter {filter}: the node died\n{}",
            net.logs()
        );
        net.stop(a, secs(30.0));
        [r0, r1, r2, r3]
    };
    let on = kb(true);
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
    let off = kb(false);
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
    for range in ["LOCALHOST", "SUBNET"] {
        let mut c = net.command(bin("sarcoach-advisor"));
        c.env("ROS_AUTOMATIC_DISCOVERY_RANGE", range);
        let name = format!("range-{range}");
        let a = net.start(&name, c);
        net.wait_for(a, "advisor on", secs(60.0));
        let pid = net.pid(a);
        let d0 = drops(pid);
        forge(&mut net, &["plain", "10", "127.0.0.1"]);
        let d1 = drops(pid);
        forge(&mut net, &["plain", "10", "10.9.9.1"]);
        let d2 = drops(pid);
        // The node reads its sockets' drop counts once a second.
        std::thread::sleep(secs(1.5));
        assert!(net.alive(a), "{range}: the node died\n{}", net.logs());
        net.stop(a, secs(30.0));
        let logged = net.log(a).matches("the kernel dropped").count();
        if range == "LOCALHOST" {
            assert_eq!(d1, d0, "loopback datagrams must pass under LOCALHOST");
            assert!(
                d2 - d1 >= 10.0,
                "foreign-source datagrams must be dropped under LOCALHOST: {d0} {d1} {d2}"
            );
            // The filter cannot log; the node reads the kernel's per-socket count and says what
            // it dropped.
            assert!(
                logged >= 1 && net.log(a).contains("refused by the ingress filter"),
                "the drops under LOCALHOST were not logged\n{}",
                net.logs()
            );
        } else {
            assert_eq!(d2, d0, "under SUBNET nothing harmless is dropped");
            assert_eq!(logged, 0, "nothing dropped, nothing logged\n{}", net.logs());
        }
    }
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
    let _g = serial();
    let mut net = Net::new(47);
    let a = advisor(&mut net, "adv", &[]);
    let pid = net.pid(a);
    let r0 = rss_kb(pid);
    forge(&mut net, &["plain", "50000", "127.0.0.1"]);
    std::thread::sleep(secs(2.0));
    let r1 = rss_kb(pid);
    // Whether it comes back: 12 s later.
    std::thread::sleep(secs(12.0));
    let r2 = rss_kb(pid);
    assert!(net.alive(a), "the node died\n{}", net.logs());
    net.stop(a, secs(30.0));
    let kb = [r0, r1, r2];
    let per_prefix = (r1 - r0) * 1024.0 / 50_000.0;
    assert!(
        (300.0..3000.0).contains(&per_prefix),
        "{per_prefix:.0} bytes per new prefix (RSS kB {kb:?})"
    );
    assert!(
        r2 > r1 - 0.1 * (r1 - r0),
        "the memory came back (RSS kB {kb:?})"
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
    let _g = serial();
    let mut net = Net::new(49);
    let mut c = net.command("sysctl");
    c.args(["-w", "net.core.optmem_max=20480"]);
    assert!(net.run("sysctl", c, secs(10.0)).success(), "{}", net.logs());
    let a = advisor(&mut net, "adv", &[]);
    let pid = net.pid(a);
    let r0 = rss_kb(pid);
    forge(&mut net, &["claim", "1"]);
    std::thread::sleep(secs(SETTLE_S));
    let r1 = rss_kb(pid);
    assert!(net.alive(a), "the node died\n{}", net.logs());
    net.stop(a, secs(30.0));
    assert!(
        r1 - r0 < 20_000.0,
        "the forged fragment cost {} kB",
        r1 - r0
    );
    assert!(
        net.log(a).contains("reduced to a walk of"),
        "{}",
        net.logs()
    );
}

/// `mission.sh` with `args` started as `name`, run dir `run`, returned once its simulator,
/// advisor and learner are up.
fn mission_up(net: &mut Net, name: &str, run: &str, args: &[&str]) -> Pid {
    let mut c = net.command(root().join("launch_scripts/mission.sh"));
    c.arg("--no-isolate")
        .args(args)
        .arg("--run-dir")
        .arg(net.file(run));
    let m = net.start(name, c);
    for (node, line) in [
        ("simulator", "simulator on"),
        ("advisor", "advisor on"),
        ("learner", " on /cmd_vel"),
    ] {
        net.wait_file(&format!("{run}/{node}.log"), line, secs(60.0));
    }
    m
}

/// The node processes among the namespace's members (a program named `sarcoach-…`).
fn nodes_left(net: &Net) -> Vec<(u32, String)> {
    net.members()
        .into_iter()
        .filter(|(_, c)| {
            let program = c.split(' ').next().unwrap_or("");
            program
                .rsplit('/')
                .next()
                .is_some_and(|b| b.starts_with("sarcoach-"))
        })
        .collect()
}

const ADVISOR_ONLY_MG: [&str; 4] = ["--task", "multi-goal", "--method", "advisor-only"];

/// SIGTERM to a running mission.sh stops every node and exits 143 (128 + 15, as a
/// shell reports it; it used to say 130, SIGINT's), leaving no node behind.
#[test]
fn mission_script_stops_on_sigterm_with_its_exit_code() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(49);
    let m = mission_up(
        &mut net,
        "mission",
        "run",
        &[&ADVISOR_ONLY_MG[..], &["--episodes", "0"]].concat(),
    );
    net.signal(m, "TERM");
    let st = net.exit(m, secs(30.0));
    assert_eq!(st.code(), Some(143), "{}", net.logs());
    net.wait_until("no node left", secs(5.0), |n| nodes_left(n).is_empty());
    assert!(net.log(m).contains("stopping (SIGTERM)"), "{}", net.logs());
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
    let _g = serial();
    let mut net = Net::new(69);
    let m = mission_up(
        &mut net,
        "m1",
        "run1",
        &[&ADVISOR_ONLY_MG[..], &["--episodes", "0"]].concat(),
    );
    assert_eq!(nodes_left(&net).len(), 3, "{:?}", nodes_left(&net));
    net.signal(m, "KILL");
    net.exit(m, secs(10.0));
    net.wait_until(
        "no node left after kill -9 of mission.sh",
        secs(10.0),
        |n| nodes_left(n).is_empty(),
    );
    let bag = net.file("bag");
    let m = mission_up(
        &mut net,
        "m2",
        "run2",
        &[
            &ADVISOR_ONLY_MG[..],
            &[
                "--episodes",
                "30",
                "--seed",
                "6",
                "--bag",
                bag.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    net.wait_file("run2/recorder.log", "recording ", secs(60.0));
    net.wait_until("a first episode", secs(60.0), |n| {
        !n.read("run2/episodes.jsonl").is_empty()
    });
    let rec: Vec<u32> = nodes_left(&net)
        .into_iter()
        .filter(|(_, c)| c.starts_with(&bin("sarcoach-recorder").display().to_string()))
        .map(|(p, _)| p)
        .collect();
    assert_eq!(rec.len(), 1, "{:?}", nodes_left(&net));
    let _ = Command::new("kill")
        .args(["-KILL", &rec[0].to_string()])
        .status();
    let flown = net.read("run2/episodes.jsonl").lines().count();
    net.wait_until("an episode after the recorder died", secs(60.0), |n| {
        n.read("run2/episodes.jsonl").lines().count() > flown
    });
    let st = net.exit(m, secs(300.0));
    assert!(st.success(), "{st}\n{}", net.logs());
    net.wait_until("no node left", secs(5.0), |n| nodes_left(n).is_empty());
    let m2 = net.log(m);
    assert!(
        m2.contains("the recorder died") && m2.contains("cut short"),
        "{}",
        net.logs()
    );
    assert_eq!(
        net.read("run2/episodes.jsonl").lines().count(),
        30,
        "{}",
        net.logs()
    );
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
    let _g = serial();
    let mut net = Net::new(86);
    let uri = cyclone_uri(net.dir(), "<LeaseDuration>120s</LeaseDuration>");
    net.env("CYCLONEDDS_URI", uri);
    // Enough steps after the kill for every per-step writer to reach 8,192 unacknowledged samples.
    let m = [
        "--task",
        "moving-target",
        "--method",
        "advisor-only",
        "--episodes",
        "60",
        "--seed",
        "4",
        "--run-dir",
    ];
    let alone = net.file("alone");
    net.mission(
        "alone",
        &[&m[..], &[alone.to_str().unwrap()]].concat(),
        secs(300.0),
    );
    let mut c = net.command(python());
    c.arg(root().join("tests/peers/cyclone_peer.py"))
        .args(["dead", "20"]);
    let reader = net.start("dead", c);
    let mut c = net.command(root().join("launch_scripts/mission.sh"));
    c.arg("--no-isolate").args(m).arg(net.file("run"));
    let mission = net.start("run", c);
    net.wait_until("the reader's counts", secs(60.0), |n| {
        !n.read("dead.out").trim().is_empty()
    });
    net.signal(reader, "KILL");
    let st = net.exit(mission, secs(90.0));
    let counts: Value = serde_json::from_str(net.read("dead.out").trim())
        .unwrap_or_else(|e| panic!("{e}\n{}", net.logs()));
    for t in ["rt/mission", "rt/advice", "rt/cmd_vel", "rt/tf"] {
        assert!(
            counts[t].as_u64().unwrap_or(0) >= 20,
            "the reader never matched {t}\n{}",
            net.logs()
        );
    }
    assert!(
        st.success(),
        "the killed reader held the graph back: {st}\n{}",
        net.logs()
    );
    for (node, topic) in [
        ("simulator", "/mission"),
        ("simulator", "/tf"),
        ("advisor", "/advice"),
        ("learner", "/cmd_vel"),
    ] {
        let log = net.read(&format!("run/{node}.log"));
        assert!(
            log.contains(&format!(
                "publishing {topic}: a matched reliable reader has acknowledged none"
            )),
            "{node} never made {topic} again:\n{}",
            net.logs()
        );
    }
    let outcomes = |run: &str| -> Vec<(String, u64)> {
        lines(&net.file(run).join("episodes.jsonl"))
            .iter()
            .map(|e| (e["outcome"].to_string(), e["steps"].as_u64().unwrap()))
            .collect()
    };
    let alone = outcomes("alone");
    assert_eq!(alone.len(), 60);
    assert_eq!(outcomes("run"), alone, "{}", net.logs());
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
    let _g = serial();
    let mut net = Net::new(57);
    // Domain 57, participant 0: 7400 + 250 * 57 + 11.
    let mut c = net.command("python3");
    c.args(["-c", "import socket,time; s=socket.socket(socket.AF_INET,socket.SOCK_DGRAM); s.bind((\"0.0.0.0\",21661)); print(\"held\",flush=True); time.sleep(120)"]);
    let holder = net.start("holder", c);
    net.wait_for(holder, "held", secs(30.0));
    let p = ["--ros-args", "-p", "graph.episodes:=1"];
    let sim = net.node(
        "sim",
        "sarcoach-simulator",
        &[&p[..], &["-p", "graph.startup_timeout_s:=10"]].concat(),
    );
    // The simulator alone first: it finds the port held.
    net.wait_for(sim, "simulator on", secs(60.0));
    let adv = net.node("adv", "sarcoach-advisor", &[]);
    let lrn = net.node(
        "lrn",
        "sarcoach-learner",
        &[
            &["--no-save"][..],
            &p,
            &["-p", "graph.method:=advisor-only"],
        ]
        .concat(),
    );
    let st = net.exit(sim, secs(120.0));
    assert!(
        st.success() && net.log(sim).contains("episode 0: Some("),
        "{st}\n{}",
        net.logs()
    );
    net.exit(lrn, secs(60.0));
    net.stop(adv, secs(30.0));
    let remade = |log: &str| {
        log.contains(
            "holds UDP port 21661, the DDS user-traffic port of participant 0 in domain 57",
        ) && log.contains("making the participant again")
    };
    // Of the advisor and the learner, started together, the one that takes participant 0 first
    // makes its participant again.
    assert!(remade(&net.log(sim)), "{}", net.logs());
    assert!(
        remade(&net.log(adv)) || remade(&net.log(lrn)),
        "{}",
        net.logs()
    );
}

/// Nodes started by hand in lockstep: when the simulator is killed with SIGKILL, the advisor and
/// the learner say that no step has come since (they used to wait silently forever), naming
/// their inputs' matched publishers.
#[test]
fn survivors_of_a_killed_simulator_say_that_no_step_comes() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(70);
    let p = [
        "--ros-args",
        "-p",
        "graph.quiet_warn_s:=1.0",
        "-p",
        "graph.episodes:=0",
    ];
    let a = net.node("adv", "sarcoach-advisor", &p);
    let l = net.node(
        "lrn",
        "sarcoach-learner",
        &[
            &["--no-save"][..],
            &p,
            &["-p", "graph.method:=advisor-only"],
        ]
        .concat(),
    );
    let s = net.node("sim", "sarcoach-simulator", &p);
    // Steps flow: the first episode has ended.
    net.wait_for(s, "episode 1: world", secs(120.0));
    net.signal(s, "KILL");
    for p in [a, l] {
        // The line after the kill names the inputs' matched publishers: the killed simulator's
        // writers stay matched (count 1) until its announced lease runs out, so the line says
        // that steps stopped coming, whatever the count.
        net.wait_until("a no-step line", secs(15.0), |n| {
            n.log(p).lines().any(|l| {
                l.contains("no complete step for")
                    && l.contains("the simulator or vehicle stopped")
                    && l.contains("/mission ")
            })
        });
    }
    for p in [a, l] {
        net.stop(p, secs(30.0));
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
    let _g = serial();
    let mut net = Net::new(51);
    let uri = cyclone_uri(net.dir(), "");
    net.env("CYCLONEDDS_URI", uri);
    let sim = net.node(
        "sim",
        "sarcoach-simulator",
        &[
            "--ros-args",
            "-p",
            "graph.mode:=realtime",
            "-p",
            "graph.episodes:=0",
            "-p",
            "world.obstacle_density:=0.0",
        ],
    );
    let mut c = net.command(python());
    c.arg(root().join("tests/peers/cyclone_peer.py"))
        .args(["bad", "4", "50", "1.0"]);
    let st = net.run("peer", c, secs(60.0));
    assert!(st.success(), "peer {st}\n{}", net.logs());
    net.stop(sim, secs(30.0));
    let v: Value = serde_json::from_str(&net.read("peer.out"))
        .unwrap_or_else(|e| panic!("{e}: {}", net.logs()));
    let path = v["path"].as_f64().unwrap();
    assert!(
        path > 0.75 * 4.0,
        "the vehicle travelled {path} m in 4 s at 1 m/s: valid commands were displaced ({v})"
    );
    let log = net.read("sim.log");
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

const TEN_EPISODES: [&str; 8] = [
    "--task",
    "multi-goal",
    "--method",
    "advisor-only",
    "--episodes",
    "10",
    "--seed",
    "6",
];

/// The episodes of [`TEN_EPISODES`] flown alone (run dir `solo`).
fn alone(net: &mut Net) -> Vec<Value> {
    let solo = net.file("solo");
    net.mission(
        "solo",
        &[&TEN_EPISODES[..], &["--run-dir", solo.to_str().unwrap()]].concat(),
        secs(300.0),
    );
    let e = lines(&solo.join("episodes.jsonl"));
    assert_eq!(e.len(), 10);
    e
}

/// [`TEN_EPISODES`] started as `name` with run dir `name`.
fn ten(net: &mut Net, name: &str) -> Pid {
    let mut c = net.command(root().join("launch_scripts/mission.sh"));
    c.arg("--no-isolate")
        .args(TEN_EPISODES)
        .arg("--run-dir")
        .arg(net.file(name));
    net.start(name, c)
}

/// A second graph started on the same domain without its own namespace is refused (its first
/// node to find its name taken exits non-zero with a message naming `--ns` and
/// `ROS_DOMAIN_ID`), and the graph already running gives exactly the episodes it gives alone.
#[test]
fn a_second_graph_without_its_own_namespace_is_refused() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(61);
    let solo = alone(&mut net);
    let a = ten(&mut net, "a");
    // B starts once A's learner is up.
    net.wait_file("a/learner.log", " on /cmd_vel", secs(60.0));
    let b = ten(&mut net, "b");
    let st_b = net.exit(b, secs(60.0));
    let st_a = net.exit(a, secs(120.0));
    assert!(
        st_a.success(),
        "the graph beside a second graph failed: {st_a}\n{}",
        net.logs()
    );
    assert_eq!(
        lines(&net.file("a/episodes.jsonl")),
        solo,
        "a second graph changed the graph's episodes"
    );
    assert!(!st_b.success(), "graph B was not refused\n{}", net.logs());
    let b = net.log(b);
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
    let _g = serial();
    let mut net = Net::new(67);
    let solo = alone(&mut net);
    let a = ten(&mut net, "a");
    // The offset is the premise: within each node's start-up check of the other graph.
    std::thread::sleep(secs(0.3));
    let b = ten(&mut net, "b");
    let st_b = net.exit(b, secs(60.0));
    let st_a = net.exit(a, secs(120.0));
    assert!(
        st_a.success(),
        "the graph beside a graph started 0.3 s later failed: {st_a}\n{}",
        net.logs()
    );
    assert_eq!(
        lines(&net.file("a/episodes.jsonl")),
        solo,
        "a graph started 0.3 s later changed the graph's episodes"
    );
    let out = net.log(b);
    assert!(!st_b.success(), "graph B was not refused:\n{out}");
    assert!(
        out.contains("is already on ROS_DOMAIN_ID 67") && out.contains("of a graph started"),
        "{out}"
    );
    assert_eq!(
        net.read("b/episodes.jsonl").lines().count(),
        0,
        "graph B flew:\n{out}"
    );
    // The first graph's nodes saw the later one and went on.
    let a: String = ["simulator", "advisor", "learner"]
        .iter()
        .map(|n| net.read(&format!("a/{n}.log")))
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
    let _g = serial();
    let mut net = Net::new(62);
    let solo = alone(&mut net);
    let a = ten(&mut net, "a");
    let mut c = net.command(python());
    c.arg(root().join("tests/peers/cyclone_peer.py"))
        .args(["forge", "10"]);
    let forger = net.start("peer", c);
    let st_a = net.exit(a, secs(60.0));
    let st_f = net.exit(forger, secs(60.0));
    assert!(
        st_a.success(),
        "the graph beside forged steps failed or froze: {st_a}\n{}",
        net.logs()
    );
    assert!(st_f.success(), "the forger: {st_f}\n{}", net.logs());
    assert_eq!(
        lines(&net.file("a/episodes.jsonl")),
        solo,
        "forged steps changed the graph's episodes"
    );
    let peer: Value = serde_json::from_str(&net.read("peer.out"))
        .unwrap_or_else(|e| panic!("{e}: {}", net.logs()));
    assert_eq!(peer["sets"], 10, "the forger saw no complete step");
    let log = net.read("a/advisor.log");
    // The forged stamps are 1000000 s + i; the first set may go out before the advisor's reader
    // has matched the forger's writer (best effort, a loaded machine), so any of them will do.
    assert!(log.contains("dropped a message stamped 100000"), "{log}");
    assert!(
        log.contains("more than one publisher on /scan (2)"),
        "{log}"
    );
}
