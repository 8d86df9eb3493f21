//! The RViz config and the Foxglove layout in `launch_scripts/viz/` against the graph: every topic
//! they show is one the nodes publish, drawn by a display of its message type, read with a QoS
//! that matches the publisher's (a volatile reader of a latched topic would show the map only if
//! it joined before the simulator published it), and every message field a panel plots exists in
//! that message's definition. A renamed topic or field fails here, not silently in a viewer.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use sarcoach_ros::topics;
use serde_json::Value as Json;
use serde_yaml_ng::Value as Yaml;
use std::path::PathBuf;

fn viz(file: &str) -> String {
    let p = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../launch_scripts/viz"
    ))
    .join(file);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A topic of the graph at the root namespace (from its topic table): name, ROS type, its field
/// names, latched.
fn topic(name: &str) -> (String, String, Vec<String>, bool) {
    let t = name
        .strip_prefix('/')
        .and_then(topics::topic)
        .unwrap_or_else(|| panic!("{name} is not a topic the graph publishes"));
    let fields = t
        .definition
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty() && !l.contains('='))
        .filter_map(|l| l.split_whitespace().nth(1).map(str::to_string))
        .collect();
    (
        name.to_string(),
        t.type_name(),
        fields,
        t.offer == topics::Offer::Latched,
    )
}

#[test]
fn the_rviz_config_shows_the_graph() {
    let doc: Yaml = serde_yaml_ng::from_str(&viz("sarcoach.rviz")).unwrap();
    let vm = &doc["Visualization Manager"];
    assert_eq!(
        vm["Global Options"]["Fixed Frame"].as_str(),
        Some(sarcoach_ros::frames::MAP_FRAME)
    );
    // RViz display class → the message type it draws.
    let draws = [
        ("rviz_default_plugins/Map", "nav_msgs/msg/OccupancyGrid"),
        (
            "rviz_default_plugins/LaserScan",
            "sensor_msgs/msg/LaserScan",
        ),
        ("rviz_default_plugins/Odometry", "nav_msgs/msg/Odometry"),
        (
            "rviz_default_plugins/MarkerArray",
            "visualization_msgs/msg/MarkerArray",
        ),
    ];
    let mut shown = Vec::new();
    for d in vm["Displays"].as_sequence().unwrap() {
        let class = d["Class"].as_str().unwrap();
        let Some(&(_, ty)) = draws.iter().find(|(c, _)| *c == class) else {
            assert!(
                ["rviz_default_plugins/Grid", "rviz_default_plugins/TF"].contains(&class),
                "unexpected display {class}"
            );
            continue;
        };
        let t = &d["Topic"];
        let (name, want, _, latched) = topic(t["Value"].as_str().unwrap());
        assert_eq!(want, ty, "{class} on {name}");
        let durability = t["Durability Policy"].as_str().unwrap();
        assert_eq!(
            durability == "Transient Local",
            latched,
            "{name}: durability {durability}"
        );
        // A reliable reader of a best-effort writer never matches; best effort reads anything.
        if t["Reliability Policy"].as_str() == Some("Reliable") {
            assert!(
                latched || ["/mission", "/advice"].contains(&name.as_str()),
                "{name}: the publisher is best effort"
            );
        }
        shown.push(name);
    }
    shown.sort_unstable();
    assert_eq!(shown, ["/map", "/markers", "/odom", "/scan"]);
    assert!(
        vm["Displays"]
            .as_sequence()
            .unwrap()
            .iter()
            .any(|d| d["Class"] == "rviz_default_plugins/TF")
    );
}

#[test]
fn the_foxglove_layout_shows_the_graph() {
    let doc: Json = serde_json::from_str(&viz("foxglove.json")).unwrap();
    let panels = doc["configById"].as_object().unwrap();
    // The layout tree names exactly the configured panels.
    fn leaves(v: &Json, out: &mut Vec<String>) {
        match v {
            Json::String(s) => out.push(s.clone()),
            Json::Object(o) => ["first", "second"].iter().for_each(|k| leaves(&o[*k], out)),
            _ => panic!("layout node {v}"),
        }
    }
    let mut used = Vec::new();
    leaves(&doc["layout"], &mut used);
    used.sort();
    let mut ids: Vec<String> = panels.keys().cloned().collect();
    ids.sort();
    assert_eq!(used, ids);
    let three_d = &panels["3D!sarcoach"];
    assert_eq!(
        three_d["followTf"].as_str(),
        Some(sarcoach_ros::frames::MAP_FRAME)
    );
    for name in three_d["topics"].as_object().unwrap().keys() {
        topic(name);
    }
    for id in ["RawMessages!mission", "RawMessages!advice"] {
        topic(panels[id]["topicPath"].as_str().unwrap());
    }
    let paths = panels["Plot!mission"]["paths"].as_array().unwrap();
    assert!(!paths.is_empty());
    for p in paths {
        let path = p["value"].as_str().unwrap();
        let (name, field) = path.split_once('.').unwrap();
        let (_, ty, fields, _) = topic(name);
        assert!(
            fields.iter().any(|f| f == field),
            "{path}: {ty} has no field `{field}`"
        );
        // Every plotted message has a header, so the plot runs on the graph's own (simulation) time.
        assert!(
            fields.iter().any(|f| f == "header") && p["timestampMethod"] == "headerStamp",
            "{path}"
        );
    }
}
