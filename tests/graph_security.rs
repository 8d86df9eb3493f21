//! DDS Security on the graph (SROS2 keystores from `launch_scripts/keystore.sh`): a secured graph
//! flies as an unsecured one, permissions bind, an unenrolled participant is shut out, and
//! `mission.sh --secure` makes or reuses its keystore. Real processes over real DDS on loopback,
//! each run in its own network namespace (`sarcoach_tests::harness`).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use sarcoach_tests::harness::{Net, bin, cyclone_uri, lines, python, root, secs, serial, text};
use sarcoach_tests::{Need, can_run};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A keystore made by `launch_scripts/keystore.sh` in `dir/ks` (with `args`); its path.
fn keystore(dir: &Path, args: &[&str]) -> PathBuf {
    let ks = dir.join("ks");
    let o = Command::new("bash")
        .arg(root().join("launch_scripts/keystore.sh"))
        .arg(&ks)
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    ks
}

/// Turns DDS Security on with keystore `ks` for every process `net` starts after (missing files
/// are errors).
fn secure(net: &mut Net, ks: &Path) {
    net.env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_KEYSTORE", ks)
        .env("ROS_SECURITY_STRATEGY", "Enforce");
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
    let _g = serial();
    let mut net = Net::new(63);
    let ks = keystore(net.dir(), &[]);
    let m = [
        "--task",
        "moving-target",
        "--method",
        "hsac",
        "--episodes",
        "2",
        "--seed",
        "4",
        "--run-dir",
    ];
    let (plain, secured) = (net.file("plain"), net.file("secure"));
    net.mission(
        "plain",
        &[&m[..], &[plain.to_str().unwrap()]].concat(),
        secs(300.0),
    );
    secure(&mut net, &ks);
    net.mission(
        "secure",
        &[&m[..], &[secured.to_str().unwrap()]].concat(),
        secs(300.0),
    );
    let wrong = net.node(
        "wrong",
        "sarcoach-learner",
        &["--no-save", "--ros-args", "-e", "/sarcoach/advisor"],
    );
    let st = net.exit(wrong, secs(30.0));
    let plain = lines(&plain.join("episodes.jsonl"));
    assert_eq!(plain.len(), 2);
    assert_eq!(
        lines(&secured.join("episodes.jsonl")),
        plain,
        "DDS Security changed the episodes"
    );
    for node in ["simulator", "advisor", "learner"] {
        let log = net.read(&format!("secure/{node}.log"));
        assert!(
            log.contains(&format!("DDS Security on: enclave /sarcoach/{node}")),
            "{node}: {log}"
        );
    }
    assert_eq!(st.code(), Some(1), "{}", net.logs());
    let wrong = net.log(wrong);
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
    let _g = serial();
    let mut net = Net::new(64);
    let ks = keystore(net.dir(), &[]);
    let uri = cyclone_uri(net.dir(), "");
    net.env("CYCLONEDDS_URI", uri);
    let mut c = net.command(bin("sarcoach-simulator"));
    c.args([
        "--ros-args",
        "-e",
        "/sarcoach/simulator",
        "-p",
        "graph.startup_timeout_s:=8",
    ])
    .env("ROS_SECURITY_ENABLE", "true")
    .env("ROS_SECURITY_KEYSTORE", &ks)
    .env("ROS_SECURITY_STRATEGY", "Enforce");
    let sim = net.start("sim", c);
    let mut c = net.command(python());
    c.arg(root().join("tests/peers/cyclone_peer.py"))
        .args(["5", "1.0", "6"]);
    let st = net.run("peer", c, secs(60.0));
    assert!(st.success(), "peer {st}\n{}", net.logs());
    let sim_st = net.exit(sim, secs(60.0));
    let peer: Value = serde_json::from_str(&net.read("peer.out"))
        .unwrap_or_else(|e| panic!("{e}: {}", net.logs()));
    assert_eq!(
        peer["steps"].as_array().map(Vec::len),
        Some(0),
        "the unenrolled peer read the secured graph: {peer}"
    );
    assert_eq!(peer["answered"], 0);
    let log = net.read("sim.log");
    assert_eq!(sim_st.code(), Some(1), "{log}");
    assert!(
        log.contains("DDS Security on") && log.contains("no publisher on /cmd_vel"),
        "{log}"
    );
}

/// `mission.sh --secure` makes the keystore when it is missing and reuses it after, and every
/// node runs enrolled (DDS Security on, Enforce); a directory that is not a keystore is refused.
#[test]
fn mission_secure_makes_or_reuses_a_keystore_and_enrols_every_node() {
    if !can_run(&[Need::Netns]) {
        return;
    }
    let _g = serial();
    let mut net = Net::new(71);
    let ks = net.file("ks");
    for n in 1..=2 {
        let run = net.file(&format!("run{n}"));
        net.mission(
            &format!("m{n}"),
            &[
                "--secure",
                "--keystore",
                ks.to_str().unwrap(),
                "--task",
                "multi-goal",
                "--method",
                "advisor-only",
            ]
            .into_iter()
            .chain([
                "--episodes",
                "1",
                "--seed",
                "3",
                "--run-dir",
                run.to_str().unwrap(),
            ])
            .collect::<Vec<_>>(),
            secs(300.0),
        );
    }
    let notks = net.file("notks");
    std::fs::create_dir(&notks).unwrap();
    let mut c = net.command(root().join("launch_scripts/mission.sh"));
    c.args(["--no-isolate", "--secure", "--keystore"])
        .arg(&notks)
        .args(["--episodes", "1"]);
    let st = net.run("m3", c, secs(60.0));
    assert_eq!(st.code(), Some(2), "{}", net.logs());
    assert!(
        net.read("m1.log").contains("making the keystore"),
        "{}",
        net.logs()
    );
    assert!(
        net.read("m2.log")
            .contains("DDS Security with the keystore"),
        "{}",
        net.logs()
    );
    assert!(
        net.read("m3.log").contains("is not a keystore"),
        "{}",
        net.logs()
    );
    for n in [1, 2] {
        for node in ["simulator", "advisor", "learner"] {
            let log = net.read(&format!("run{n}/{node}.log"));
            assert!(
                log.contains("DDS Security on: enclave /sarcoach/"),
                "run {n}, {node}:\n{log}"
            );
        }
    }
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
    let _g = serial();
    let mut net = Net::new(65);
    let dir = net.dir().to_path_buf();
    let src = root().join("tests/peers/secure_peer");
    let ok = |c: &mut Command| {
        let o = c.output().unwrap();
        assert!(o.status.success(), "{c:?}: {}", text(&o));
    };
    ok(Command::new("idlc")
        .current_dir(&dir)
        .arg(src.join("peer_types.idl")));
    ok(Command::new("gcc")
        .current_dir(&dir)
        .args(["-O2", "-o", "peer"])
        .arg(src.join("peer.c"))
        .args(["peer_types.c", "-I.", "-lddsc"]));
    let ks = keystore(&dir, &["--enclave", "peer/learner:learner"]);
    let (e, lib) = (
        ks.join("enclaves/peer/learner"),
        "/usr/lib/x86_64-linux-gnu/libddsc0debian",
    );
    let f = |name: &str| format!("file:{}", e.join(name).display());
    let cfg = dir.join("cyclone-secure.xml");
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
    net.env("CYCLONEDDS_URI", format!("file://{}", cfg.display()));
    secure(&mut net, &ks);
    let sim = net.node(
        "sim",
        "sarcoach-simulator",
        &["--ros-args", "-e", "/sarcoach/simulator"],
    );
    let mut c = net.command(dir.join("peer"));
    c.args(["20", "1.0", "30"]);
    let st = net.run("peer", c, secs(120.0));
    assert!(st.success(), "peer {st}\n{}", net.logs());
    net.stop(sim, secs(30.0));
    let peer: Value = serde_json::from_str(&net.read("peer.out"))
        .unwrap_or_else(|e| panic!("{e}: {}", net.logs()));
    assert_eq!(peer["steps"], 20, "{peer}\n{}", net.logs());
    assert_eq!(peer["rays"], 36);
    assert_eq!(peer["answered"], 20);
}
