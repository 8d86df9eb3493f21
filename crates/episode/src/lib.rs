//! `sarcoach-episode`: what the in-process harness (`sarcoach-cli`) and the DDS nodes
//! (`sarcoach-ros`) share above the core — the compared methods and their learners, the seeding
//! of worlds, learners and evaluations, the in-process episode loop, checkpoints and episode
//! lines, the parameters' fingerprint and the build's commit, and the process helpers (stop on
//! signal, single-threaded candle). Both depend on it; neither on the other.

pub mod checkpoint;
pub mod controller;
pub mod episode;
pub mod jump_start;
pub mod threaded;

use anyhow::{Context, Result};

/// FNV-1a (64 bits) of `bytes`: the fingerprint of the resolved parameters, of a trajectory and
/// of a unit's key — stable across builds and platforms, unlike `std`'s hasher.
pub fn fnv1a(bytes: impl IntoIterator<Item = u8>) -> u64 {
    use std::hash::Hasher as _;
    let mut h = fnv::FnvHasher::default();
    for b in bytes {
        h.write_u8(b);
    }
    h.finish()
}

/// FNV-1a over the canonical JSON of the resolved parameters: a run's fingerprint (of a whole
/// [`sarcoach_config::Params`], or of the part a node loads).
pub fn params_hash(params: &impl serde::Serialize) -> Result<String> {
    let json = serde_json::to_string(params)?;
    Ok(format!("{:016x}", fnv1a(json.bytes())))
}

/// The commit this binary was built from (`-dirty` when tracked files differed from it), captured
/// at build time by `build.rs`; `unknown` when built outside a git checkout.
pub fn git_commit() -> String {
    env!("SARCOACH_GIT_COMMIT").to_string()
}

/// A flag that SIGINT/SIGTERM (Ctrl-C, a batch system's time limit) sets, for work that stops
/// at its next safe point. One handler per process: a second call is an error.
pub fn stop_on_signal() -> Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let f = flag.clone();
    ctrlc::set_handler(move || f.store(true, std::sync::atomic::Ordering::SeqCst))
        .context("installing the SIGINT/SIGTERM handler")?;
    Ok(flag)
}

/// Cores of this machine: the default number of parallel units.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// candle's matrix products read `RAYON_NUM_THREADS` on every call and get slower with more than
/// one thread on these shapes (docs/platform-facts.md); the sweeps run one unit per core
/// instead. Without the variable the process replaces itself (`exec`: same PID, so signals reach
/// it and nothing is orphaned) with a copy that has `RAYON_NUM_THREADS=1` (setting it in-process
/// would need `unsafe`). Returns only if that is impossible (`None`: go on here), or elsewhere
/// than on Unix with the child's exit code.
pub fn reexec_single_threaded() -> Option<std::process::ExitCode> {
    if std::env::var_os("RAYON_NUM_THREADS").is_some() {
        return None;
    }
    let exe = std::env::current_exe().ok()?;
    let mut cmd = std::process::Command::new(exe);
    cmd.args(std::env::args_os().skip(1))
        .env("RAYON_NUM_THREADS", "1");
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        let e = cmd.exec();
        eprintln!(
            "warning: could not re-run with RAYON_NUM_THREADS=1 ({e}); going on multi-threaded"
        );
        None
    }
    #[cfg(not(unix))]
    {
        let status = cmd.status().ok()?;
        Some(std::process::ExitCode::from(
            status.code().map_or(1, |c| u8::try_from(c).unwrap_or(1)),
        ))
    }
}
