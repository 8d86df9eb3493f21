//! The sweep engine `sarcoach run` and `sarcoach reproduce` share: a JSONL file of finished
//! units (one line each, flushed at once; a line cut short by a kill is dropped on the next
//! start, so a sweep resumes where it stopped without losing a finished unit), the provenance
//! written beside it, the progress bar with its ETA, and the worker pool.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

pub use sarcoach_episode::{git_commit, params_hash};

/// Reads the JSON lines already in `path` (empty if it does not exist); `what` names a line in
/// errors.
pub fn read_lines<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<Vec<T>> {
    Ok(read_numbered_lines(path, what)?
        .into_iter()
        .map(|(_, r)| r)
        .collect())
}

/// [`read_lines`] with each record's line number (from 1).
pub fn read_numbered_lines<T: serde::de::DeserializeOwned>(
    path: &Path,
    what: &str,
) -> Result<Vec<(usize, T)>> {
    let f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("opening {}", path.display())),
    };
    let mut out = Vec::new();
    for (n, line) in std::io::BufReader::new(f).lines().enumerate() {
        let line = line.with_context(|| format!("reading {}", path.display()))?;
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str(&line) {
            Ok(r) => out.push((n + 1, r)),
            Err(e) => bail!("{}:{}: not {what}: {e}", path.display(), n + 1),
        }
    }
    Ok(out)
}

/// Drops a last line cut short by a kill mid-write (no trailing newline), so that appending
/// resumes on a clean line boundary. Complete lines are never touched.
pub fn repair_tail(path: &Path) -> Result<()> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    if bytes.last().is_some_and(|&b| b != b'\n') {
        let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        eprintln!(
            "warning: {}: dropping a truncated last line ({} bytes)",
            path.display(),
            bytes.len() - keep
        );
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        f.set_len(keep as u64)
            .with_context(|| format!("truncating {}", path.display()))?;
    }
    Ok(())
}

/// The records already in a sweep's JSONL file (`what` names one in errors), after dropping a
/// last line a kill cut short.
pub fn resume<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<Vec<T>> {
    repair_tail(path)?;
    read_lines(path, what)
}

/// What every result directory records of the run that made it: the command line, the commit
/// the binary was built from, its version, the parameter files, their hash and resolved values;
/// `asked` adds what the command was asked (preset, filters), key by key.
pub fn provenance(
    files: &[PathBuf],
    hash: &str,
    params: &impl serde::Serialize,
    asked: serde_json::Value,
) -> Result<serde_json::Value> {
    let mut p = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>(),
        "git_commit": git_commit(),
        "sarcoach_version": env!("CARGO_PKG_VERSION"),
    });
    if let (Some(o), serde_json::Value::Object(extra)) = (p.as_object_mut(), asked) {
        o.extend(extra);
    }
    p["params_files"] = serde_json::to_value(files)?;
    p["params_hash"] = hash.into();
    p["params"] = serde_json::to_value(params)?;
    Ok(p)
}

/// Writes `value` as pretty JSON to `path`, naming the file in errors.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(value)? + "\n")
        .with_context(|| format!("writing {}", path.display()))
}

/// A progress bar with ETA over `total` episodes, `done` of them finished before this run.
pub fn progress(label: &str, message: String, total: u64, done: u64) -> Result<ProgressBar> {
    let bar = ProgressBar::new(total).with_position(done);
    bar.set_style(ProgressStyle::with_template(&format!("{label}{{msg}} [{{bar:30}}] {{pos}}/{{len}} episodes  {{elapsed_precise}} elapsed, ETA {{eta_precise}}"))?.progress_chars("=> "));
    bar.set_message(message);
    Ok(bar)
}

/// A sweep's JSONL file, appended one flushed line per finished unit from any worker.
pub struct Sink {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

impl Sink {
    /// Opens (creates) `path` for appending.
    pub fn open(path: &Path) -> Result<Self> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        Ok(Sink {
            path: path.to_path_buf(),
            file: Mutex::new(file),
        })
    }

    /// Appends `record` as one line and flushes it.
    pub fn append(&self, record: &impl serde::Serialize) -> Result<()> {
        let line = serde_json::to_string(record)? + "\n";
        let mut f = self
            .file
            .lock()
            .map_err(|_| anyhow::anyhow!("{}: writer poisoned", self.path.display()))?;
        f.write_all(line.as_bytes())
            .with_context(|| format!("writing {}", self.path.display()))?;
        f.flush()
            .with_context(|| format!("writing {}", self.path.display()))
    }
}

/// Runs `work` on every unit of `todo` on `jobs` worker threads (default: every core), one unit
/// at a time per thread; the first error ends the sweep. Returns the number of threads.
pub fn run_all<T: Sync>(
    jobs: Option<usize>,
    todo: &[T],
    work: impl Fn(&T) -> Result<()> + Sync + Send,
) -> Result<usize> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or_else(crate::cores))
        .build()?;
    pool.install(|| todo.par_iter().with_max_len(1).try_for_each(&work))?;
    Ok(pool.current_num_threads())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sweep killed mid-line resumes with every complete line and none of the cut one; lines
    /// appended from many workers are whole.
    #[test]
    fn a_killed_sweep_resumes_with_its_whole_lines() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.jsonl");
        std::fs::write(&path, "{\"k\":1}\n{\"k\":2}\n{\"k\":3").unwrap();
        let got: Vec<serde_json::Value> = resume(&path, "a record").unwrap();
        assert_eq!(
            got,
            vec![serde_json::json!({"k": 1}), serde_json::json!({"k": 2})]
        );
        let sink = Sink::open(&path).unwrap();
        let todo: Vec<u64> = (3..40).collect();
        let threads = run_all(Some(4), &todo, |k| {
            sink.append(&serde_json::json!({ "k": k }))
        })
        .unwrap();
        assert_eq!(threads, 4);
        let mut ks: Vec<u64> = read_lines::<serde_json::Value>(&path, "a record")
            .unwrap()
            .iter()
            .map(|v| v["k"].as_u64().unwrap())
            .collect();
        ks.sort_unstable();
        assert_eq!(ks, (1..40).collect::<Vec<_>>());
        // The first error ends the sweep and is returned.
        let e = run_all(Some(2), &todo, |k| {
            if *k == 7 {
                bail!("unit {k} failed")
            } else {
                Ok(())
            }
        })
        .unwrap_err();
        assert!(e.to_string().contains("unit 7 failed"), "{e}");
    }

    /// The provenance names the command's build and parameters, with what it was asked.
    #[test]
    fn provenance_holds_build_params_and_what_was_asked() {
        let p = provenance(
            &[PathBuf::from("params/common.yaml")],
            "abc",
            &serde_json::json!({"x": 1}),
            serde_json::json!({"preset": "quick"}),
        )
        .unwrap();
        assert_eq!(
            (
                p["git_commit"].as_str(),
                p["preset"].as_str(),
                p["params_hash"].as_str()
            ),
            (Some(git_commit().as_str()), Some("quick"), Some("abc"))
        );
        assert_eq!(
            (p["params"]["x"].as_u64(), p["params_files"][0].as_str()),
            (Some(1), Some("params/common.yaml"))
        );
        assert!(p["command"].is_array());
    }
}
