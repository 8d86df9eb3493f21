//! The one parameter engine under every way a parameter reaches a run: parameter files in the
//! ROS 2 layout read into node blocks ([`read_file`]), blocks merged ([`merge`]: the shipped
//! files, which may not set a key twice, then overlays such as `--params-file`, which may set only
//! keys that exist), and one override `key = value` applied to a block ([`set`]: the CLI's
//! `--set block.key=value` and a node's `-p key:=value` both end here; the value is YAML). The
//! merged tree is typed without going back to text ([`crate::blocks_from_tree`]). Each caller
//! says which override failed in its own grammar; the reasons are this module's.

use serde_yaml_ng::{Mapping, Value};
use std::path::{Path, PathBuf};

/// How a file's keys meet those already in the tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Merge {
    /// The shipped files: each key is set by exactly one of them.
    Shipped,
    /// An overlay (`--params-file`): sets only keys the shipped files have.
    Overlay,
}

/// A file, or a merge, that cannot be taken.
#[derive(Debug, thiserror::Error)]
pub enum TreeError {
    /// The file cannot be read.
    #[error("cannot read parameter file {}: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// The text is not a parameter file in the ROS 2 layout.
    #[error("{}: {reason}", path.display())]
    Layout {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A shipped file sets a key another shipped file sets.
    #[error("{}: `{key}` is already set by another shipped file", path.display())]
    Twice {
        /// The second file.
        path: PathBuf,
        /// The dotted key.
        key: String,
    },
    /// An overlay sets a key the shipped files do not have.
    #[error("{}: unknown parameter `{key}`", path.display())]
    Unknown {
        /// The overlay file.
        path: PathBuf,
        /// The dotted key.
        key: String,
    },
}

/// Why one override cannot be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetError {
    /// The value does not parse as YAML.
    #[error("not a YAML value: {0}")]
    NotYaml(String),
    /// No parameter of that name: `part` is missing under `at` (dotted; empty at the top).
    #[error("no parameter `{part}` under {} (known: {})", if at.is_empty() { "the top level".to_string() } else { format!("`{at}`") }, known.join(", "))]
    NoKey {
        /// The missing part of the key.
        part: String,
        /// The group it is missing from (empty: the top level).
        at: String,
        /// The keys that group has.
        known: Vec<String>,
    },
    /// A key that walks through a parameter as if it were a group.
    #[error("`{0}` is a parameter, not a group")]
    NotGroup(String),
    /// The key names a group, not one parameter.
    #[error("`{0}` is a group of parameters, not one")]
    Group(String),
}

/// The node blocks of a parameter file, in file order: `(node name, its ros__parameters)`.
pub fn read_file(path: &Path) -> Result<Vec<(String, Mapping)>, TreeError> {
    let text = std::fs::read_to_string(path).map_err(|cause| TreeError::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    parse_text(path, &text)
}

/// The node blocks of a parameter file's text (`path` names it in errors).
pub fn parse_text(path: &Path, text: &str) -> Result<Vec<(String, Mapping)>, TreeError> {
    let layout = |reason: String| TreeError::Layout {
        path: path.to_path_buf(),
        reason,
    };
    let doc: Mapping = serde_yaml_ng::from_str(text)
        .map_err(|e| layout(format!("not a ROS 2 parameter file: {e}")))?;
    let mut out = Vec::new();
    for (node, block) in doc {
        let Some(node) = node.as_str().map(str::to_string) else {
            return Err(layout("a node name that is not a string".into()));
        };
        let Value::Mapping(mut block) = block else {
            return Err(layout(format!("`{node}` is not a mapping")));
        };
        let params = block
            .remove("ros__parameters")
            .ok_or_else(|| layout(format!("`{node}` has no `ros__parameters`")))?;
        if let Some((k, _)) = block.into_iter().next() {
            return Err(layout(format!(
                "`{node}.{}`: only `ros__parameters` may appear under a node",
                k.as_str().unwrap_or("?")
            )));
        }
        let Value::Mapping(params) = params else {
            return Err(layout(format!("`{node}.ros__parameters` is not a mapping")));
        };
        out.push((node, params));
    }
    Ok(out)
}

/// Merges `src` (from file `origin`) into `dst`; `prefix` is the dotted key of both (empty at a
/// block's top), for the errors.
pub fn merge(
    dst: &mut Mapping,
    src: Mapping,
    how: Merge,
    origin: &Path,
    prefix: &str,
) -> Result<(), TreeError> {
    for (k, v) in src {
        let Some(name) = k.as_str() else {
            return Err(TreeError::Layout {
                path: origin.to_path_buf(),
                reason: format!("key {k:?} under `{prefix}` is not a string"),
            });
        };
        let key = if prefix.is_empty() {
            name.to_string()
        } else {
            format!("{prefix}.{name}")
        };
        match (dst.get_mut(&k), v) {
            (Some(Value::Mapping(d)), Value::Mapping(s)) => merge(d, s, how, origin, &key)?,
            (Some(_), _) if how == Merge::Shipped => {
                return Err(TreeError::Twice {
                    path: origin.to_path_buf(),
                    key,
                });
            }
            (None, _) if how == Merge::Overlay => {
                return Err(TreeError::Unknown {
                    path: origin.to_path_buf(),
                    key,
                });
            }
            (_, v) => {
                dst.insert(k, v);
            }
        }
    }
    Ok(())
}

/// Sets the one parameter `dotted` of `block` to `value` (YAML text: `true`, `0.5`, `[1, 2]`,
/// `lockstep`). The key must exist and name one parameter; its type and constraints are checked
/// when the tree is typed.
pub fn set(block: &mut Mapping, dotted: &str, value: &str) -> Result<(), SetError> {
    let parsed: Value =
        serde_yaml_ng::from_str(value).map_err(|e| SetError::NotYaml(e.to_string()))?;
    let slot = slot(block, dotted)?;
    if slot.is_mapping() {
        return Err(SetError::Group(dotted.to_string()));
    }
    *slot = parsed;
    Ok(())
}

/// The value at `dotted` under `block`.
fn slot<'a>(block: &'a mut Mapping, dotted: &str) -> Result<&'a mut Value, SetError> {
    let mut walked: Vec<&str> = Vec::new();
    let mut group = block;
    let mut parts = dotted.split('.').peekable();
    while let Some(part) = parts.next() {
        let known = || {
            group
                .keys()
                .filter_map(|k| k.as_str().map(String::from))
                .collect::<Vec<_>>()
        };
        if !group.contains_key(part) {
            return Err(SetError::NoKey {
                part: part.to_string(),
                at: walked.join("."),
                known: known(),
            });
        }
        walked.push(part);
        let Some(v) = group.get_mut(part) else {
            return Err(SetError::NoKey {
                part: part.to_string(),
                at: walked[..walked.len() - 1].join("."),
                known: Vec::new(),
            });
        };
        if parts.peek().is_none() {
            return Ok(v);
        }
        match v {
            Value::Mapping(m) => group = m,
            _ => return Err(SetError::NotGroup(walked.join("."))),
        }
    }
    Err(SetError::NoKey {
        part: String::new(),
        at: String::new(),
        known: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(text: &str) -> Mapping {
        serde_yaml_ng::from_str(text).unwrap()
    }

    /// Overrides set one leaf as YAML and name the missing part, the group and what it has.
    #[test]
    fn set_replaces_one_leaf_and_names_what_is_wrong() {
        let mut b = block("a:\n  x: 1.0\n  y: [1, 2]\nmode: lockstep\n");
        set(&mut b, "a.x", "2.5").unwrap();
        set(&mut b, "mode", "realtime").unwrap();
        set(&mut b, "a.y", "[3]").unwrap();
        assert_eq!(b, block("a:\n  x: 2.5\n  y: [3]\nmode: realtime\n"));
        assert_eq!(
            set(&mut b, "a.z", "1").unwrap_err().to_string(),
            "no parameter `z` under `a` (known: x, y)"
        );
        assert_eq!(
            set(&mut b, "b", "1").unwrap_err().to_string(),
            "no parameter `b` under the top level (known: a, mode)"
        );
        assert_eq!(set(&mut b, "a", "1"), Err(SetError::Group("a".into())));
        assert_eq!(
            set(&mut b, "mode.x", "1"),
            Err(SetError::NotGroup("mode".into()))
        );
        assert!(matches!(
            set(&mut b, "a.x", "[1"),
            Err(SetError::NotYaml(_))
        ));
    }

    /// Shipped files may not set a key twice; overlays may set only keys that exist; both merge
    /// groups key by key.
    #[test]
    fn merges_follow_the_shipped_and_overlay_rules() {
        let p = Path::new("f.yaml");
        let mut t = block("a:\n  x: 1\n");
        merge(&mut t, block("a:\n  y: 2\nb: 3\n"), Merge::Shipped, p, "").unwrap();
        assert_eq!(t, block("a:\n  x: 1\n  y: 2\nb: 3\n"));
        let e = merge(&mut t, block("a:\n  x: 5\n"), Merge::Shipped, p, "").unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.yaml: `a.x` is already set by another shipped file"
        );
        merge(&mut t, block("a:\n  x: 5\n"), Merge::Overlay, p, "").unwrap();
        assert_eq!(t, block("a:\n  x: 5\n  y: 2\nb: 3\n"));
        let e = merge(&mut t, block("a:\n  z: 5\n"), Merge::Overlay, p, "").unwrap_err();
        assert_eq!(e.to_string(), "f.yaml: unknown parameter `a.z`");
    }

    /// The ROS 2 layout: node blocks with `ros__parameters` and nothing else.
    #[test]
    fn files_are_read_in_the_ros2_layout() {
        let p = Path::new("f.yaml");
        let b = parse_text(
            p,
            "/**:\n  ros__parameters:\n    a: 1\nsim:\n  ros__parameters: {}\n",
        )
        .unwrap();
        assert_eq!(b.len(), 2);
        assert_eq!((b[0].0.as_str(), b[1].0.as_str()), ("/**", "sim"));
        for (text, says) in [
            ("a: 1\n", "`a` is not a mapping"),
            ("n:\n  x: 1\n", "`n` has no `ros__parameters`"),
            (
                "n:\n  ros__parameters: {}\n  x: 1\n",
                "only `ros__parameters` may appear",
            ),
            ("n:\n  ros__parameters: 3\n", "is not a mapping"),
            ("[1]\n", "not a ROS 2 parameter file"),
        ] {
            let e = parse_text(p, text).unwrap_err().to_string();
            assert!(
                e.starts_with("f.yaml: ") && e.contains(says),
                "{text:?}: {e}"
            );
        }
    }
}
