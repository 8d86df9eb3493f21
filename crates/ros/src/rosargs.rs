//! The ROS 2 command-line arguments every node accepts (ros2-client parses none of them):
//! `--ros-args [-p name:=value] [--params-file FILE] [-r from:=to] [-r __ns:=/ns] [-r __node:=name]
//! [-e /enclave] [--log-level LEVEL] [--]`. Everything outside the `--ros-args … --` span is the node's own arguments.

use std::path::PathBuf;

/// A command-line problem, naming the argument.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RosArgsError {
    /// A flag without its value.
    #[error("--ros-args: `{0}` needs a value")]
    MissingValue(String),
    /// `name:=value` expected.
    #[error("--ros-args: `{flag} {value}`: expected NAME:=VALUE")]
    NotAnAssignment {
        /// `-p` or `-r`.
        flag: String,
        /// What was given.
        value: String,
    },
    /// A flag this implementation does not know.
    #[error(
        "--ros-args: unknown argument `{0}` (known: -p, --param, --params-file, -r, --remap, -e, --enclave, --log-level)"
    )]
    Unknown(String),
    /// A namespace must be absolute.
    #[error(
        "--ros-args: namespace `{0}` must start with `/` and contain only letters, digits, `_` and `/`"
    )]
    BadNamespace(String),
    /// An enclave must be an absolute path of ROS 2 name tokens.
    #[error(
        "--ros-args: enclave `{0}` must start with `/` and contain only letters, digits, `_` and `/` (like /sarcoach/learner)"
    )]
    BadEnclave(String),
    /// A node or topic name with characters ROS 2 does not allow.
    #[error("--ros-args: `{0}` is not a valid ROS 2 name")]
    BadName(String),
}

/// The parsed `--ros-args` span.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-p name:=value`, in order (later ones win).
    pub params: Vec<(String, String)>,
    /// `--params-file FILE`, in order (later ones win).
    pub params_files: Vec<PathBuf>,
    /// `-r __ns:=/ns`.
    pub namespace: Option<String>,
    /// `-r __node:=name`.
    pub node_name: Option<String>,
    /// `-r from:=to` topic remappings.
    pub remaps: Vec<(String, String)>,
    /// `--log-level LEVEL`.
    pub log_level: Option<String>,
    /// `-e /enclave`: the node's security enclave in the keystore (SROS2).
    pub enclave: Option<String>,
}

fn valid_token(s: &str) -> bool {
    !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && !s.contains("__")
}

/// Whether `name` is a valid (relative or absolute) ROS 2 topic name.
pub fn valid_topic_name(name: &str) -> bool {
    let rel = name.strip_prefix('/').unwrap_or(name);
    !rel.is_empty() && rel.split('/').all(valid_token)
}

/// Whether `ns` is a valid absolute namespace (`/` alone included).
pub fn valid_namespace(ns: &str) -> bool {
    ns == "/" || (ns.starts_with('/') && valid_topic_name(ns))
}

fn assignment(flag: &str, value: &str) -> Result<(String, String), RosArgsError> {
    match value.split_once(":=") {
        Some((k, v)) if !k.is_empty() => Ok((k.to_string(), v.to_string())),
        _ => Err(RosArgsError::NotAnAssignment {
            flag: flag.to_string(),
            value: value.to_string(),
        }),
    }
}

/// Splits `args` (without the program name) into the node's own arguments and the ROS arguments.
pub fn split(
    args: impl IntoIterator<Item = String>,
) -> Result<(Vec<String>, RosArgs), RosArgsError> {
    let mut own = Vec::new();
    let mut ros = RosArgs::default();
    let mut it = args.into_iter();
    let mut in_ros = false;
    while let Some(a) = it.next() {
        if !in_ros {
            if a == "--ros-args" {
                in_ros = true;
            } else {
                own.push(a);
            }
            continue;
        }
        let mut value = |flag: &str| {
            it.next()
                .ok_or_else(|| RosArgsError::MissingValue(flag.to_string()))
        };
        match a.as_str() {
            "--" => in_ros = false,
            "--ros-args" => {}
            "-p" | "--param" => {
                let v = value(&a)?;
                ros.params.push(assignment(&a, &v)?);
            }
            "--params-file" => ros.params_files.push(PathBuf::from(value(&a)?)),
            "--log-level" => ros.log_level = Some(value(&a)?),
            "-e" | "--enclave" => {
                let v = value(&a)?;
                if !valid_namespace(&v) {
                    return Err(RosArgsError::BadEnclave(v));
                }
                ros.enclave = Some(v);
            }
            "-r" | "--remap" => {
                let v = value(&a)?;
                let (from, to) = assignment(&a, &v)?;
                match from.as_str() {
                    "__ns" => {
                        if !valid_namespace(&to) {
                            return Err(RosArgsError::BadNamespace(to));
                        }
                        ros.namespace = Some(to);
                    }
                    "__node" | "__name" => {
                        if !valid_token(&to) {
                            return Err(RosArgsError::BadName(to));
                        }
                        ros.node_name = Some(to);
                    }
                    _ => {
                        for n in [&from, &to] {
                            if !valid_topic_name(n) {
                                return Err(RosArgsError::BadName(n.clone()));
                            }
                        }
                        ros.remaps.push((from, to));
                    }
                }
            }
            other => return Err(RosArgsError::Unknown(other.to_string())),
        }
    }
    Ok((own, ros))
}

impl RosArgs {
    /// The absolute topic name of `topic` (relative to the node namespace unless it starts with
    /// `/`), after remapping. Remap rules match the name as written in the code, or its absolute
    /// form.
    pub fn resolve_topic(&self, topic: &str) -> String {
        let ns = self.namespace.as_deref().unwrap_or("/");
        let absolute = |t: &str| {
            if t.starts_with('/') {
                t.to_string()
            } else if ns == "/" {
                format!("/{t}")
            } else {
                format!("{ns}/{t}")
            }
        };
        let full = absolute(topic);
        for (from, to) in self.remaps.iter().rev() {
            if from == topic || absolute(from) == full {
                return absolute(to);
            }
        }
        full
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn splits_own_and_ros_arguments() {
        let (own, ros) = split(args("--episodes 3 --ros-args -p scenario.obstacle_density:=0.3 --params-file a.yaml -r __ns:=/uav1 -r __node:=sim -r scan:=laser -- --verbose")).unwrap();
        assert_eq!(own, args("--episodes 3 --verbose"));
        assert_eq!(
            ros.params,
            vec![("scenario.obstacle_density".to_string(), "0.3".to_string())]
        );
        assert_eq!(ros.params_files, vec![PathBuf::from("a.yaml")]);
        assert_eq!(ros.namespace.as_deref(), Some("/uav1"));
        assert_eq!(ros.node_name.as_deref(), Some("sim"));
        assert_eq!(ros.resolve_topic("scan"), "/uav1/laser");
        assert_eq!(ros.resolve_topic("odom"), "/uav1/odom");
        assert_eq!(ros.resolve_topic("/clock"), "/clock");
    }

    #[test]
    fn root_namespace_gives_single_slash() {
        let (_, ros) = split(args("--ros-args -r /odom:=/uav/odom")).unwrap();
        assert_eq!(ros.resolve_topic("scan"), "/scan");
        assert_eq!(ros.resolve_topic("odom"), "/uav/odom");
    }

    #[test]
    fn bad_arguments_are_named() {
        assert_eq!(
            split(args("--ros-args -p")).unwrap_err(),
            RosArgsError::MissingValue("-p".into())
        );
        assert!(matches!(
            split(args("--ros-args -p x=1")).unwrap_err(),
            RosArgsError::NotAnAssignment { .. }
        ));
        assert_eq!(
            split(args("--ros-args -x")).unwrap_err(),
            RosArgsError::Unknown("-x".into())
        );
        assert_eq!(
            split(args("--ros-args -r __ns:=uav")).unwrap_err(),
            RosArgsError::BadNamespace("uav".into())
        );
        assert_eq!(
            split(args("--ros-args -r __ns:=/a//b")).unwrap_err(),
            RosArgsError::BadNamespace("/a//b".into())
        );
        assert_eq!(
            split(args("--ros-args -r scan:=la-ser")).unwrap_err(),
            RosArgsError::BadName("la-ser".into())
        );
        assert!(split(args("--ros-args -r __node:=9x")).is_err());
        assert_eq!(
            split(args("--ros-args -e sarcoach")).unwrap_err(),
            RosArgsError::BadEnclave("sarcoach".into())
        );
        assert_eq!(
            split(args("--ros-args -e /a/../b")).unwrap_err(),
            RosArgsError::BadEnclave("/a/../b".into())
        );
        assert_eq!(
            split(args("--ros-args --enclave /sarcoach/learner"))
                .unwrap()
                .1
                .enclave
                .as_deref(),
            Some("/sarcoach/learner")
        );
    }
}
