//! The `.msg` definitions against the serde structs: field names, kinds and order, for the
//! custom `sarcoach_msgs` files on disk and for the embedded standard definitions.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use sarcoach_msgs::*;
use serde_yaml_ng::Value;

/// (type, name) of each field of a `.msg` text; comments and constants skipped.
fn parse(def: &str) -> Vec<(String, String)> {
    def.lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty())
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            let (t, rest) = (it.next()?, it.collect::<Vec<_>>().join(" "));
            let name = rest.split_whitespace().next()?.to_string();
            // Constants: NAME=value or NAME = value, in capitals.
            if rest.contains('=')
                || name
                    .chars()
                    .all(|c| c.is_ascii_uppercase() || c == '_' || c.is_ascii_digit())
            {
                return None;
            }
            Some((t.to_string(), name))
        })
        .collect()
}

fn kind_matches(msg_type: &str, v: &Value) -> bool {
    if msg_type.ends_with(']') {
        return v.is_sequence();
    }
    match msg_type {
        "float32" | "float64" => {
            v.as_f64().is_some() && v.as_i64().is_none() && v.as_u64().is_none()
        }
        "int8" | "int16" | "int32" | "int64" => v.as_i64().is_some(),
        "uint8" | "uint16" | "uint32" | "uint64" => v.as_u64().is_some(),
        "bool" => v.is_bool(),
        "string" => v.is_string(),
        _ => v.is_mapping(),
    }
}

fn check<M: Message>() {
    let fields = parse(M::DEFINITION);
    let v = serde_yaml_ng::to_value(M::default()).unwrap();
    let map = v
        .as_mapping()
        .unwrap_or_else(|| panic!("{} is not a struct", M::type_name()));
    let names: Vec<String> = map
        .keys()
        .map(|k| k.as_str().unwrap().to_string())
        .collect();
    let want: Vec<String> = fields.iter().map(|f| f.1.clone()).collect();
    assert_eq!(
        names,
        want,
        "{}: field names/order differ from the .msg",
        M::type_name()
    );
    for (t, n) in &fields {
        assert!(
            kind_matches(t, &map[n.as_str()]),
            "{}.{n}: struct value {:?} does not fit .msg type {t}",
            M::type_name(),
            map[n.as_str()]
        );
        // Every nested type is listed as a dependency (the bag schema needs it).
        let base = t.split('[').next().unwrap_or(t);
        if !kind_matches(base, &Value::Null)
            && base
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_uppercase() || base.contains('/'))
        {
            let full = if base.contains('/') {
                base.to_string()
            } else {
                format!("{}/{base}", M::PACKAGE)
            };
            assert!(
                M::DEPENDENCIES.contains(&full.as_str()),
                "{}: {full} missing from DEPENDENCIES",
                M::type_name()
            );
            assert!(definition(&full).is_some(), "{full} has no definition");
        }
    }
}

#[test]
fn every_struct_matches_its_definition() {
    check::<Time>();
    check::<Header>();
    check::<Point>();
    check::<Quaternion>();
    check::<Pose>();
    check::<PoseWithCovariance>();
    check::<Vector3>();
    check::<Twist>();
    check::<TwistWithCovariance>();
    check::<TwistStamped>();
    check::<PointStamped>();
    check::<LaserScan>();
    check::<BatteryState>();
    check::<Odometry>();
    check::<MapMetaData>();
    check::<OccupancyGrid>();
    check::<Advice>();
    check::<MissionState>();
    check::<Transform>();
    check::<TransformStamped>();
    check::<TFMessage>();
    check::<Duration>();
    check::<ColorRGBA>();
    check::<CompressedImage>();
    check::<UVCoordinate>();
    check::<MeshFile>();
    check::<Marker>();
    check::<MarkerArray>();
}

#[test]
fn custom_definitions_are_the_interface_package_files_with_their_constants() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sarcoach_msgs/msg");
    assert_eq!(
        std::fs::read_to_string(dir.join("Advice.msg")).unwrap(),
        Advice::DEFINITION
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("MissionState.msg")).unwrap(),
        MissionState::DEFINITION
    );
    for (c, v) in [
        ("EMERGENCY", Advice::EMERGENCY),
        ("AVOIDANCE", Advice::AVOIDANCE),
        ("NOMINAL", Advice::NOMINAL),
    ] {
        assert!(
            Advice::DEFINITION.contains(&format!("uint8 {c}={v}")),
            "{c}"
        );
    }
    for (c, v) in [
        ("RUNNING", 0),
        ("SUCCESS", 1),
        ("COLLISION", 2),
        ("BATTERY_DEPLETED", 3),
        ("TIMEOUT", 4),
    ] {
        assert!(
            MissionState::DEFINITION.contains(&format!("uint8 {c}={v}")),
            "{c}"
        );
    }
    assert_eq!(MissionState::TIMEOUT, 4);
    let pkg = std::fs::read_to_string(dir.join("../package.xml")).unwrap();
    assert!(
        pkg.contains("<name>sarcoach_msgs</name>") && pkg.contains("rosidl_interface_packages")
    );
    let cmake = std::fs::read_to_string(dir.join("../CMakeLists.txt")).unwrap();
    assert!(cmake.contains("\"msg/Advice.msg\"") && cmake.contains("\"msg/MissionState.msg\""));
}

#[test]
fn names_schema_and_conversions() {
    assert_eq!(
        LaserScan::dds_type_name(),
        "sensor_msgs::msg::dds_::LaserScan_"
    );
    assert_eq!(Odometry::type_name(), "nav_msgs/msg/Odometry");
    let schema = bag_schema::<Odometry>();
    assert!(schema.starts_with(Odometry::DEFINITION));
    assert!(schema.contains(&format!(
        "{}\nMSG: geometry_msgs/PoseWithCovariance\n",
        "=".repeat(80)
    )));
    assert_eq!(
        schema.matches("\nMSG: ").count(),
        Odometry::DEPENDENCIES.len()
    );
    for yaw in [-3.0, -1.0, 0.0, 0.5, 3.1] {
        assert!((Quaternion::from_yaw(yaw).yaw() - yaw).abs() < 1e-12);
    }
    let t = Time::from_secs_f64(12.25);
    assert_eq!((t.sec, t.nanosec), (12, 250_000_000));
    assert!((t.as_secs_f64() - 12.25).abs() < 1e-12);
}
