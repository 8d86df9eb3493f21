//! Cross-crate tests live in tests/*.rs. The library is what the tests share: the check of what a
//! test needs from the machine beyond Rust (root for a private network namespace, Python, Fast
//! DDS, Slurm), and the workspace's binaries for the tests that start nodes ([`workspace_bins`]).
//!
//! A test that lacks a prerequisite is skipped with a one-line reason on the terminal (written to
//! the process's standard error, past libtest's output capture, so plain `cargo test` shows it),
//! and passes. With `SARCOACH_TEST_STRICT=1` — set by `scripts/test.sh`, which CI runs — a missing
//! prerequisite fails the test instead, so nothing is skipped silently where it matters.

pub mod harness;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// What a test needs from the machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Need {
    /// A private network namespace with only loopback: root, `unshare` and `nsenter`
    /// (util-linux) and `ip` (iproute2).
    Netns,
    /// Python 3 with `venv` and `ensurepip` (python3-venv), for the Python DDS peers and bag
    /// reader the test installs into a virtual environment (or `$SARCOACH_PYTHON`).
    Python,
    /// Debian's Fast DDS 2.9 with fastddsgen and a C++ compiler, for the Fast DDS peer.
    FastDds,
    /// A one-node Slurm cluster: slurm-wlm and munge.
    Slurm,
}

impl Need {
    /// What to do to have it, in one line.
    pub fn reason(self) -> &'static str {
        match self {
            Need::Netns => {
                "needs root for a private network namespace (unshare -n and nsenter from util-linux, ip from iproute2)"
            }
            Need::Python => {
                "needs python3 with venv (apt-get install python3-venv) or $SARCOACH_PYTHON"
            }
            Need::FastDds => "needs Fast DDS (apt-get install fastddsgen libfastrtps-dev g++)",
            Need::Slurm => "needs Slurm (apt-get install slurm-wlm munge)",
        }
    }

    fn check(self) -> bool {
        match self {
            Need::Netns => {
                succeeds("unshare", &["-n", "sh", "-c", "ip link set lo up"])
                    && succeeds("sh", &["-c", "command -v nsenter"])
            }
            Need::Python => {
                std::env::var_os("SARCOACH_PYTHON").is_some()
                    || succeeds("python3", &["-c", "import venv, ensurepip"])
            }
            Need::FastDds => succeeds(
                "sh",
                &[
                    "-c",
                    "command -v fastddsgen && command -v g++ && test -f /usr/include/fastdds/dds/domain/DomainParticipant.hpp",
                ],
            ),
            Need::Slurm => succeeds(
                "sh",
                &[
                    "-c",
                    "command -v slurmctld && command -v slurmd && command -v sbatch && command -v munged",
                ],
            ),
        }
    }

    fn cached(self) -> bool {
        static CELLS: [OnceLock<bool>; 4] = [
            OnceLock::new(),
            OnceLock::new(),
            OnceLock::new(),
            OnceLock::new(),
        ];
        let i = match self {
            Need::Netns => 0,
            Need::Python => 1,
            Need::FastDds => 2,
            Need::Slurm => 3,
        };
        *CELLS[i].get_or_init(|| self.check())
    }
}

fn succeeds(program: &str, args: &[&str]) -> bool {
    Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Whether missing prerequisites fail tests (`SARCOACH_TEST_STRICT=1`) rather than skip them.
pub fn strict() -> bool {
    std::env::var("SARCOACH_TEST_STRICT").is_ok_and(|v| v == "1")
}

/// The first of `needs` this machine lacks, if any.
pub fn missing(needs: &[Need]) -> Option<Need> {
    needs.iter().copied().find(|n| !n.cached())
}

/// Whether the calling test can run: true when the machine has every one of `needs`. Otherwise
/// it prints `test NAME: skipped: REASON` to the terminal and returns false (the test returns
/// early and passes), or, under `SARCOACH_TEST_STRICT=1`, panics with that reason.
pub fn can_run(needs: &[Need]) -> bool {
    let Some(need) = missing(needs) else {
        return true;
    };
    let name = std::thread::current()
        .name()
        .unwrap_or("a test")
        .to_string();
    assert!(
        !strict(),
        "{name} {} (SARCOACH_TEST_STRICT=1: a missing prerequisite is a failure)",
        need.reason()
    );
    // Straight to the process's stderr: libtest captures only the print macros.
    let _ = writeln!(std::io::stderr(), "test {name}: skipped: {}", need.reason());
    false
}

/// The directory holding the workspace's binaries — the nodes (`nodes/*`), `sarcoach` and, under
/// `examples/`, the examples — built first, once per test process, with the profile and target
/// directory the calling test was built with (`cargo build --workspace --bins --examples`, quick
/// when they are current). Cargo builds a
/// package's binaries for its own integration tests only; the nodes are other packages. Panics,
/// naming the command, when the build fails.
pub fn workspace_bins() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        // A test runs from target/<profile>/deps/.
        let exe = std::env::current_exe()
            .unwrap_or_else(|e| panic!("cannot find the test's own executable: {e}"));
        let Some(profile_dir) = exe.parent().and_then(Path::parent) else {
            panic!(
                "the test executable {} is not in target/<profile>/deps/",
                exe.display()
            );
        };
        let (Some(profile), Some(target_dir)) = (
            profile_dir.file_name().and_then(|p| p.to_str()),
            profile_dir.parent(),
        ) else {
            panic!("cannot tell the profile of {}", profile_dir.display());
        };
        let profile = if profile == "debug" { "dev" } else { profile };
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let mut build = Command::new(cargo);
        build
            .args([
                "build",
                "--workspace",
                "--bins",
                "--locked",
                "--profile",
                profile,
            ])
            .arg("--target-dir")
            .arg(target_dir)
            .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
        match build.status() {
            Ok(s) if s.success() => profile_dir.to_path_buf(),
            other => panic!("{build:?} failed: {other:?}"),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reason names the package to install for every prerequisite, and a need a machine has
    /// (a program that exists and succeeds) is found present.
    #[test]
    fn every_need_names_what_to_install_and_present_programs_are_found() {
        for n in [Need::Netns, Need::Python, Need::FastDds, Need::Slurm] {
            assert!(n.reason().starts_with("needs "), "{n:?}");
        }
        assert!(succeeds("sh", &["-c", "true"]));
        assert!(!succeeds("sh", &["-c", "exit 3"]));
        assert!(!succeeds("sarcoach-no-such-program", &[]));
        assert_eq!(missing(&[]), None);
    }
}
