//! Captures the git commit of the source tree at build time (`SARCOACH_GIT_COMMIT`, with
//! `-dirty` when tracked files differ from it), so that a binary records the commit it was built
//! from wherever it runs — not that of whatever directory it is started in.

use std::path::{Path, PathBuf};
use std::process::Command;

fn git(root: &Path, args: &[&str]) -> Option<String> {
    let o = Command::new("git")
        .arg("-C")
        .arg(root)
        .args(args)
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    let root =
        PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default()).join("../..");
    // Build again when HEAD moves, the index changes (a commit, an add) or a tracked source does.
    if let Some(dir) = git(&root, &["rev-parse", "--absolute-git-dir"]) {
        for p in ["HEAD", "index", "refs"] {
            println!(
                "cargo:rerun-if-changed={}",
                Path::new(&dir).join(p).display()
            );
        }
    }
    for p in [
        "nodes",
        "msgs",
        "params",
        "tests",
        "launch_scripts",
        "Cargo.toml",
        "Cargo.lock",
    ] {
        println!("cargo:rerun-if-changed={}", root.join(p).display());
    }
    let commit = match git(&root, &["rev-parse", "HEAD"]) {
        Some(c) if !c.is_empty() => {
            let dirty = git(&root, &["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty { format!("{c}-dirty") } else { c }
        }
        _ => "unknown".to_string(),
    };
    println!("cargo:rustc-env=SARCOACH_GIT_COMMIT={commit}");
}
