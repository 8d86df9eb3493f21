//! The process harness of the graph tests: a private network namespace with only loopback, the
//! processes a test starts in it, and waits on what they log, with deadlines.
//!
//! [`Net::new`] makes the namespace (`unshare -n`, root) and a directory for the test; every
//! process started with [`Net::start`] runs in that namespace (`nsenter --net`), on the test's
//! `ROS_DOMAIN_ID`, with its standard output in `DIR/NAME.out` and its standard error in
//! `DIR/NAME.log`. A test waits on events — a log line ([`Net::wait_for`]), any condition
//! ([`Net::wait_until`]), a process's exit ([`Net::exit`]) — each with a deadline; a missed
//! deadline, or a process that exits before the awaited line, fails the test with every log. When
//! a test fails, its directory is kept and named on the terminal, with the tail of each log;
//! every process still running in its namespace is killed either way.

// A panic is how a test fails: the harness panics, naming what it waited for, with every log.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use serde_json::Value;
use std::ffi::OsStr;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::{Duration, Instant};

/// How often a wait looks again.
const POLL: Duration = Duration::from_millis(20);

/// The repository's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The workspace's binaries ([`crate::workspace_bins`]).
pub fn bin(name: &str) -> PathBuf {
    crate::workspace_bins().join(name)
}

/// One graph at a time in a test binary: the machine has two cores and some tests measure time.
pub fn serial() -> MutexGuard<'static, ()> {
    static SERIAL: Mutex<()> = Mutex::new(());
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// A process the test started, by index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pid(usize);

struct Proc {
    name: String,
    child: Child,
    status: Option<ExitStatus>,
}

/// A private network namespace with only loopback, the test's directory, and the processes
/// started in them.
pub struct Net {
    holder: Child,
    netns: PathBuf,
    domain: u16,
    dir: Option<tempfile::TempDir>,
    path: PathBuf,
    procs: Vec<Proc>,
    env: Vec<(String, String)>,
}

impl Net {
    /// A fresh namespace with loopback up (a holder process keeps it), on `domain`.
    pub fn new(domain: u16) -> Net {
        let mut holder = Command::new("unshare")
            .args([
                "-n",
                "sh",
                "-c",
                "ip link set lo up && echo up && exec sleep 86400",
            ])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .spawn()
            .expect("unshare (util-linux) must be installed and the tests run as root");
        let mut line = String::new();
        if let Some(out) = holder.stdout.take() {
            let _ = BufReader::new(out).read_line(&mut line);
        }
        assert_eq!(
            line.trim(),
            "up",
            "no network namespace with loopback up (root, util-linux, iproute2?)"
        );
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().to_path_buf();
        Net {
            netns: PathBuf::from(format!("/proc/{}/ns/net", holder.id())),
            holder,
            domain,
            dir: Some(dir),
            path,
            procs: Vec::new(),
            env: Vec::new(),
        }
    }

    /// The test's directory.
    pub fn dir(&self) -> &Path {
        &self.path
    }

    /// The test's ROS_DOMAIN_ID.
    pub fn domain(&self) -> u16 {
        self.domain
    }

    /// `name` in the test's directory.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// The text of `name` in the test's directory, or "" if it is missing.
    pub fn read(&self, name: &str) -> String {
        std::fs::read_to_string(self.path.join(name)).unwrap_or_default()
    }

    /// Sets `key=value` in the environment of every process started after.
    pub fn env(&mut self, key: &str, value: impl AsRef<OsStr>) -> &mut Net {
        self.env
            .push((key.into(), value.as_ref().to_string_lossy().into_owned()));
        self
    }

    /// `program` to run in the namespace, from the repository's root, with the graph's
    /// environment: the domain, `ROS_DISTRO`, the nodes' `RUST_LOG` (`$SARCOACH_TEST_LOG`, for
    /// example `info,rustdds=info` to see discovery), the parameter and binary directories, and
    /// what [`Net::env`] set.
    pub fn command(&self, program: impl AsRef<OsStr>) -> Command {
        let mut c = Command::new("nsenter");
        c.arg(format!("--net={}", self.netns.display()))
            .arg("--")
            .arg(program)
            .current_dir(root())
            .env("ROS_DOMAIN_ID", self.domain.to_string())
            .env("ROS_DISTRO", "jazzy")
            .env(
                "RUST_LOG",
                std::env::var("SARCOACH_TEST_LOG")
                    .unwrap_or_else(|_| "info,rustdds=off,ros2_client=off".into()),
            )
            .env("SARCOACH_PARAMS_DIR", root().join("params"))
            .env("SARCOACH_BIN_DIR", crate::workspace_bins())
            .stdin(Stdio::null());
        for (k, v) in &self.env {
            c.env(k, v);
        }
        c
    }

    /// Starts `cmd` (from [`Net::command`]) as `name`: standard output to `NAME.out`, standard
    /// error to `NAME.log` in the test's directory.
    pub fn start(&mut self, name: &str, mut cmd: Command) -> Pid {
        let file = |ext: &str| {
            std::fs::File::create(self.path.join(format!("{name}.{ext}")))
                .unwrap_or_else(|e| panic!("{name}.{ext}: {e}"))
        };
        let child = cmd
            .stdout(file("out"))
            .stderr(file("log"))
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name} ({cmd:?}): {e}"));
        self.procs.push(Proc {
            name: name.into(),
            child,
            status: None,
        });
        Pid(self.procs.len() - 1)
    }

    /// Starts the workspace binary `program` with `args` as `name`.
    pub fn node(&mut self, name: &str, program: &str, args: &[&str]) -> Pid {
        let mut c = self.command(bin(program));
        c.args(args);
        self.start(name, c)
    }

    /// Starts `cmd` as `name` and waits for it to exit, at most `within`.
    pub fn run(&mut self, name: &str, cmd: Command, within: Duration) -> ExitStatus {
        let p = self.start(name, cmd);
        self.exit(p, within)
    }

    /// [`Net::run`] of `launch_scripts/mission.sh --no-isolate` with `args` (the test is the
    /// isolation); the run must succeed.
    pub fn mission(&mut self, name: &str, args: &[&str], within: Duration) {
        let mut c = self.command(root().join("launch_scripts/mission.sh"));
        c.arg("--no-isolate").args(args);
        let st = self.run(name, c, within);
        assert!(st.success(), "{name}: mission.sh {st}\n{}", self.logs());
    }

    /// The process's id.
    pub fn pid(&self, p: Pid) -> u32 {
        self.procs[p.0].child.id()
    }

    /// Standard output so far.
    pub fn out(&self, p: Pid) -> String {
        self.read(&format!("{}.out", self.procs[p.0].name))
    }

    /// Standard error (the log) so far.
    pub fn log(&self, p: Pid) -> String {
        self.read(&format!("{}.log", self.procs[p.0].name))
    }

    /// Whether the process still runs (its exit status is kept once it has ended).
    pub fn alive(&mut self, p: Pid) -> bool {
        let pr = &mut self.procs[p.0];
        if pr.status.is_none() {
            pr.status = pr.child.try_wait().ok().flatten();
        }
        pr.status.is_none()
    }

    /// Sends `signal` (a name: INT, TERM, KILL, …) to the process.
    pub fn signal(&mut self, p: Pid, signal: &str) {
        if !self.alive(p) {
            return;
        }
        let _ = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(self.pid(p).to_string())
            .status();
    }

    /// Waits for the process to exit, at most `within`; its status.
    pub fn exit(&mut self, p: Pid, within: Duration) -> ExitStatus {
        let end = Instant::now() + within;
        while self.alive(p) {
            if Instant::now() > end {
                panic!(
                    "{} still running after {within:?}\n{}",
                    self.procs[p.0].name,
                    self.logs()
                );
            }
            std::thread::sleep(POLL);
        }
        self.procs[p.0]
            .status
            .expect("an ended process has a status")
    }

    /// SIGINT, then [`Net::exit`].
    pub fn stop(&mut self, p: Pid, within: Duration) -> ExitStatus {
        self.signal(p, "INT");
        self.exit(p, within)
    }

    /// Waits until the process's log or output holds `needle`, at most `within`.
    pub fn wait_for(&mut self, p: Pid, needle: &str, within: Duration) {
        let end = Instant::now() + within;
        loop {
            // Read before asking whether it ended, so that a last line written before the exit
            // counts.
            let running = self.alive(p);
            if self.log(p).contains(needle) || self.out(p).contains(needle) {
                return;
            }
            if !running {
                panic!(
                    "{} ended ({:?}) without `{needle}`\n{}",
                    self.procs[p.0].name,
                    self.procs[p.0].status,
                    self.logs()
                );
            }
            if Instant::now() > end {
                panic!(
                    "{}: no `{needle}` within {within:?}\n{}",
                    self.procs[p.0].name,
                    self.logs()
                );
            }
            std::thread::sleep(POLL);
        }
    }

    /// Waits until `ready` holds, at most `within`; `what` names it in the failure.
    pub fn wait_until(
        &mut self,
        what: &str,
        within: Duration,
        mut ready: impl FnMut(&Net) -> bool,
    ) {
        let end = Instant::now() + within;
        while !ready(self) {
            if Instant::now() > end {
                panic!("no {what} within {within:?}\n{}", self.logs());
            }
            std::thread::sleep(POLL);
        }
    }

    /// Waits until `name` in the test's directory holds `needle`, at most `within` (a log a
    /// launcher writes).
    pub fn wait_file(&mut self, name: &str, needle: &str, within: Duration) {
        self.wait_until(&format!("`{needle}` in {name}"), within, |n| {
            n.read(name).contains(needle)
        });
    }

    /// The processes running in the namespace other than its holder, as (pid, command line):
    /// what a launcher left behind.
    pub fn members(&self) -> Vec<(u32, String)> {
        let Ok(ours) = std::fs::read_link(&self.netns) else {
            return Vec::new();
        };
        let mut found = Vec::new();
        for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
            let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
                continue;
            };
            if pid == self.holder.id() || pid == std::process::id() {
                continue;
            }
            if std::fs::read_link(e.path().join("ns/net")).is_ok_and(|n| n == ours) {
                let cmd = std::fs::read(e.path().join("cmdline")).unwrap_or_default();
                let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
                found.push((pid, cmd.trim().to_string()));
            }
        }
        found
    }

    /// Every process's log and output (the last 6,000 characters of each), for a failure.
    pub fn logs(&self) -> String {
        let mut t = String::new();
        for pr in &self.procs {
            for ext in ["log", "out"] {
                let s = self.read(&format!("{}.{ext}", pr.name));
                if s.is_empty() {
                    continue;
                }
                let cut = s.char_indices().rev().nth(6000).map_or(0, |(i, _)| i);
                t += &format!("--- {}.{ext}:\n{}\n", pr.name, &s[cut..]);
            }
        }
        t
    }
}

impl Drop for Net {
    fn drop(&mut self) {
        for (pid, _) in self.members() {
            let _ = Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status();
        }
        for pr in &mut self.procs {
            let _ = pr.child.kill();
            let _ = pr.child.wait();
        }
        let _ = self.holder.kill();
        let _ = self.holder.wait();
        if std::thread::panicking()
            && let Some(d) = self.dir.take()
        {
            let kept = d.keep();
            let _ = writeln!(
                std::io::stderr(),
                "the failed test's files are kept in {}",
                kept.display()
            );
        }
    }
}

/// The Python interpreter of the test's virtual environment with the independent peers' libraries
/// (`rosbags`, Eclipse Cyclone DDS), made once under the target directory, or `$SARCOACH_PYTHON`.
pub fn python() -> &'static Path {
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(|| {
        if let Some(p) = std::env::var_os("SARCOACH_PYTHON") {
            return PathBuf::from(p);
        }
        // Cargo's CARGO_TARGET_TMPDIR: target/tmp, beside the profiles' directories.
        let target = crate::workspace_bins().parent().expect("target/<profile>");
        let venv = target.join("tmp/pyenv");
        let py = venv.join("bin/python");
        let ready = venv.join(".installed");
        if !ready.exists() {
            let ok = |c: &mut Command| {
                let st = c.status();
                assert!(st.as_ref().is_ok_and(|s| s.success()), "{c:?}: {st:?}");
            };
            ok(Command::new("python3").args(["-m", "venv"]).arg(&venv));
            ok(Command::new(&py).args([
                "-m",
                "pip",
                "install",
                "-q",
                "rosbags==0.11.9",
                "cyclonedds==11.0.1",
            ]));
            std::fs::write(&ready, "").expect("marking the virtual environment made");
        }
        py
    })
}

/// A Cyclone DDS configuration for loopback without multicast, with `discovery` (more
/// `Discovery` elements) added, written to `dir/cyclone.xml`; its `CYCLONEDDS_URI`.
pub fn cyclone_uri(dir: &Path, discovery: &str) -> String {
    let cfg = dir.join("cyclone.xml");
    std::fs::write(
        &cfg,
        format!(
            "<CycloneDDS><Domain Id=\"any\"><General><AllowMulticast>false</AllowMulticast></General>\
             <Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer Address=\"127.0.0.1\"/></Peers>\
             {discovery}</Discovery></Domain></CycloneDDS>"
        ),
    )
    .expect("writing the Cyclone DDS configuration");
    format!("file://{}", cfg.display())
}

/// A finished process's exit code and both outputs, for a failure.
pub fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `sarcoach train --task T --method M --episodes N --seed S` plus `extra`, single-threaded; it
/// must succeed.
pub fn train(task: &str, method: &str, episodes: u64, seed: u64, extra: &[&OsStr]) -> Output {
    let t = Command::new(bin("sarcoach"))
        .args(["train", "--task", task, "--method", method])
        .args([
            "--episodes",
            &episodes.to_string(),
            "--seed",
            &seed.to_string(),
        ])
        .args(extra)
        .env("RAYON_NUM_THREADS", "1")
        .env("SARCOACH_PARAMS_DIR", root().join("params"))
        .output()
        .expect("running sarcoach train");
    assert!(t.status.success(), "{}", text(&t));
    t
}

/// The JSON lines of `p` (an episodes file).
pub fn lines(p: &Path) -> Vec<Value> {
    std::fs::read_to_string(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{}: {e}: {l}", p.display())))
        .collect()
}

/// The resident memory of process `pid`, kB.
pub fn rss_kb(pid: u32) -> f64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap_or_else(|e| panic!("process {pid}: {e}"));
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("process {pid} has no VmRSS"))
}

/// Shorthand for a duration in seconds.
pub fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Need, can_run};

    /// A process runs in the namespace (only loopback), a logged line is awaited, a launcher's
    /// leftover is found by namespace; a wait on a process that ends without the line fails
    /// naming it with its log, and the failed test's directory is kept.
    #[test]
    fn events_are_awaited_and_a_failed_wait_keeps_the_logs() {
        if !can_run(&[Need::Netns]) {
            return;
        }
        let mut net = Net::new(99);
        let mut c = net.command("sh");
        c.args(["-c", "ip -o link >&2; echo ready >&2; sleep 30 & wait"]);
        let p = net.start("shell", c);
        net.wait_for(p, "ready", secs(10.0));
        let links = net.log(p);
        assert!(
            links.contains(": lo:") && links.lines().count() == 2,
            "{links}"
        );
        let members = net.members();
        assert!(members.iter().any(|(_, c)| c == "sleep 30"), "{members:?}");
        net.signal(p, "KILL");
        net.exit(p, secs(10.0));

        let kept = Mutex::new(PathBuf::new());
        let failed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let mut net = Net::new(98);
            *kept.lock().unwrap() = net.dir().to_path_buf();
            let mut c = net.command("sh");
            c.args(["-c", "echo bye >&2"]);
            let p = net.start("quitter", c);
            net.wait_for(p, "never", secs(10.0));
        }));
        let message = failed.expect_err("the wait must fail");
        let message = message
            .downcast_ref::<String>()
            .cloned()
            .unwrap_or_default();
        assert!(
            message.contains("quitter ended") && message.contains("--- quitter.log:\nbye"),
            "{message}"
        );
        let dir = kept.into_inner().unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.join("quitter.log")).unwrap(),
            "bye\n"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }
}
