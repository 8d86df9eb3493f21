//! DDS Security the SROS2 way (docs/design.md §G12). The environment decides, as in ROS 2's rcl,
//! except that a value rcl would ignore is refused:
//!
//! * `ROS_SECURITY_ENABLE=true` turns it on, `false` or unset leaves it off; any other value
//!   (`1`, `Yes`, `ON`, `y`, …) is an error naming it, never a silent off;
//! * `ROS_SECURITY_KEYSTORE` is the keystore (made by `launch_scripts/keystore.sh`);
//! * the node's enclave is `ROS_SECURITY_ENCLAVE_OVERRIDE`, else `--ros-args -e /name`, else `/`;
//!   its files are `KEYSTORE/enclaves/<enclave>/` with the names rmw_dds_common gives them
//!   (identity_ca.cert.pem, cert.pem, key.pem, permissions_ca.cert.pem, governance.p7s,
//!   permissions.p7s);
//! * `ROS_SECURITY_STRATEGY=Enforce` makes missing files an error; `Permissive` or unset makes
//!   the node warn and run without security; any other value (`enforce`, …) is an error.
//!
//! rustdds's builtin plugins then authenticate every participant against the identity CA, check
//! its signed permissions against the permissions CA, and sign/encrypt as the signed governance
//! says.

use crate::rosargs::RosArgs;
use anyhow::{Result, bail};
use std::path::{Path, PathBuf};

/// The files of one enclave, in rmw_dds_common's names.
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// A node's security: its enclave and the directory holding the enclave's files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Enclave {
    /// The enclave's name (`/sarcoach/learner`).
    pub name: String,
    /// `KEYSTORE/enclaves/<name>`.
    pub dir: PathBuf,
}

/// The node's enclave if security is on, from the environment (`var`) and the ROS arguments.
pub fn enclave(ros: &RosArgs, var: impl Fn(&str) -> Option<String>) -> Result<Option<Enclave>> {
    let enable = var("ROS_SECURITY_ENABLE").unwrap_or_default();
    match enable.trim() {
        "true" => {}
        "" | "false" => return Ok(None),
        v => bail!(
            "ROS_SECURITY_ENABLE={v}: ROS 2 turns security on only for `true` (and off for anything else); set it to true or false"
        ),
    }
    let enforce = match var("ROS_SECURITY_STRATEGY").unwrap_or_default().trim() {
        "Enforce" => true,
        "" | "Permissive" => false,
        v => bail!(
            "ROS_SECURITY_STRATEGY={v}: ROS 2 knows only `Enforce` and `Permissive` (case matters)"
        ),
    };
    let permissive = |problem: String| -> Result<Option<Enclave>> {
        if enforce {
            bail!("{problem} (ROS_SECURITY_STRATEGY=Enforce)");
        }
        tracing::warn!(
            "{problem}: running WITHOUT security (ROS_SECURITY_STRATEGY is not Enforce)"
        );
        Ok(None)
    };
    let keystore = match var("ROS_SECURITY_KEYSTORE").filter(|k| !k.trim().is_empty()) {
        Some(k) => PathBuf::from(k),
        None => {
            return permissive(
                "ROS_SECURITY_ENABLE=true but ROS_SECURITY_KEYSTORE is not set".into(),
            );
        }
    };
    let name = var("ROS_SECURITY_ENCLAVE_OVERRIDE")
        .filter(|e| !e.trim().is_empty())
        .or_else(|| ros.enclave.clone())
        .unwrap_or_else(|| "/".into());
    if !crate::rosargs::valid_namespace(&name) {
        bail!(
            "enclave `{name}` (ROS_SECURITY_ENCLAVE_OVERRIDE): must start with `/` and contain only letters, digits, `_` and `/`"
        );
    }
    let dir = keystore.join("enclaves").join(name.trim_start_matches('/'));
    let missing: Vec<&str> = ENCLAVE_FILES
        .iter()
        .copied()
        .filter(|f| !dir.join(f).is_file())
        .collect();
    if !missing.is_empty() {
        return permissive(format!(
            "enclave {name}: {} missing in {} (make the keystore with launch_scripts/keystore.sh)",
            missing.join(", "),
            dir.display()
        ));
    }
    Ok(Some(Enclave { name, dir }))
}

/// rustdds's configuration for `e` (the key files are not password-protected: rustdds 0.15
/// cannot read encrypted identity keys; the keystore keeps them mode 0600).
pub fn config(e: &Enclave) -> ros2_client::dds::rustdds::DomainParticipantSecurityConfigFiles {
    ros2_client::dds::rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(
        Path::new(&e.dir),
        String::new(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    fn keystore_with(enclave: &str, files: &[&str]) -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        let e = d.path().join("enclaves").join(enclave);
        std::fs::create_dir_all(&e).unwrap();
        for f in files {
            std::fs::write(e.join(f), "x").unwrap();
        }
        d
    }

    #[test]
    fn off_unless_exactly_true() {
        let ros = RosArgs::default();
        assert_eq!(enclave(&ros, env(&[])).unwrap(), None);
        assert_eq!(
            enclave(&ros, env(&[("ROS_SECURITY_ENABLE", "false")])).unwrap(),
            None
        );
        for v in ["1", "Yes", "ON", "y", "True", "enable", "tru"] {
            let e = enclave(&ros, env(&[("ROS_SECURITY_ENABLE", v)]))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("ROS_SECURITY_ENABLE={v}:")) && e.contains("`true`"),
                "{e}"
            );
        }
        // A strategy rcl would not recognise (it is case-sensitive) is refused, not run unsecured.
        for v in ["enforce", "ENFORCE", "strict"] {
            let e = enclave(
                &ros,
                env(&[
                    ("ROS_SECURITY_ENABLE", "true"),
                    ("ROS_SECURITY_STRATEGY", v),
                ]),
            )
            .unwrap_err()
            .to_string();
            assert!(
                e.contains(&format!("ROS_SECURITY_STRATEGY={v}:")) && e.contains("`Enforce`"),
                "{e}"
            );
        }
    }

    #[test]
    fn enclave_from_override_then_argument_then_root() {
        let ks = keystore_with("sarcoach/learner", &ENCLAVE_FILES);
        let k = ks.path().to_str().unwrap();
        let ros = RosArgs {
            enclave: Some("/sarcoach/learner".into()),
            ..RosArgs::default()
        };
        let got = enclave(
            &ros,
            env(&[
                ("ROS_SECURITY_ENABLE", "true"),
                ("ROS_SECURITY_KEYSTORE", k),
            ]),
        )
        .unwrap()
        .unwrap();
        assert_eq!(
            got,
            Enclave {
                name: "/sarcoach/learner".into(),
                dir: ks.path().join("enclaves/sarcoach/learner")
            }
        );
        let over = enclave(
            &RosArgs::default(),
            env(&[
                ("ROS_SECURITY_ENABLE", "true"),
                ("ROS_SECURITY_KEYSTORE", k),
                ("ROS_SECURITY_ENCLAVE_OVERRIDE", "/sarcoach/learner"),
            ]),
        );
        assert_eq!(over.unwrap().unwrap().name, "/sarcoach/learner");
        // The root enclave has no files here: permissive runs without, Enforce refuses.
        assert_eq!(
            enclave(
                &RosArgs::default(),
                env(&[
                    ("ROS_SECURITY_ENABLE", "true"),
                    ("ROS_SECURITY_KEYSTORE", k)
                ])
            )
            .unwrap(),
            None
        );
        let e = enclave(
            &RosArgs::default(),
            env(&[
                ("ROS_SECURITY_ENABLE", "true"),
                ("ROS_SECURITY_KEYSTORE", k),
                ("ROS_SECURITY_STRATEGY", "Enforce"),
            ]),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("enclave /: identity_ca.cert.pem, cert.pem") && e.contains("Enforce"),
            "{e}"
        );
    }

    #[test]
    fn enforce_names_each_missing_file_and_the_unset_keystore() {
        let ks = keystore_with(
            "sarcoach/advisor",
            &[
                "cert.pem",
                "key.pem",
                "identity_ca.cert.pem",
                "permissions_ca.cert.pem",
            ],
        );
        let ros = RosArgs {
            enclave: Some("/sarcoach/advisor".into()),
            ..RosArgs::default()
        };
        let vars = [
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_KEYSTORE", ks.path().to_str().unwrap()),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
        ];
        let e = enclave(&ros, env(&vars)).unwrap_err().to_string();
        assert!(e.contains("governance.p7s, permissions.p7s missing"), "{e}");
        let e = enclave(
            &ros,
            env(&[
                ("ROS_SECURITY_ENABLE", "true"),
                ("ROS_SECURITY_STRATEGY", "Enforce"),
            ]),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("ROS_SECURITY_KEYSTORE is not set"), "{e}");
    }
}
