//! The advice and the mission of one step drawn as `visualization_msgs/MarkerArray` (topic
//! `markers`, for RViz and Foxglove), in the map frame:
//!
//! | ns            | shape           | what                                                           |
//! |---------------|-----------------|----------------------------------------------------------------|
//! | `goals`       | SPHERE_LIST     | delivery goals, capture-disk sized: blue unvisited, grey visited |
//! | `terminal`    | CYLINDER        | the terminal destination (multi-goal)                          |
//! | `target`      | SPHERE          | the moving target as the mission last saw it                   |
//! | `active_goal` | LINE_LIST       | vehicle → the goal the advisor steers to (eq. 5)               |
//! | `advice`      | ARROW           | the advised heading ψ_adv (eq. 6), coloured by regime          |
//! | `sector`      | TRIANGLE_LIST   | the tolerated sector ψ_adv ± half-width, translucent           |
//! | `recommended` | SPHERE_LIST     | where each moving action of A_rec takes the vehicle in one step |
//! | `avoided`     | SPHERE_LIST     | the same for A_avoid                                           |
//! | `regime`      | TEXT_VIEW_FACING| regime, d_min and the speed cap above the vehicle              |
//!
//! Regime colours: emergency red, avoidance amber, nominal green. Every array starts with a
//! DELETEALL, so it is the whole picture of its step: a viewer that joins late (the topic is
//! latched) or a marker absent this step (the target of a multi-goal episode) leaves nothing stale.
//! Sizes that mean something physical come from the parameters (the capture radius, the one-step
//! displacement of an action, the LiDAR's sector width); the rest from the `graph.marker_*` keys.

use crate::frames::MAP_FRAME;
use sarcoach_core::{CommonParams, DiscreteAction};
use sarcoach_msgs as msg;

/// Display sizes (the advisor's `graph.marker_*` keys).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerStyle {
    /// Length of the advised-heading arrow and radius of the sector fan, m.
    pub arrow_m: f64,
    /// Line width, and the diameter of the action points, m.
    pub line_m: f64,
    /// Height of the regime text, m.
    pub text_m: f64,
}

/// The palette (RGBA in [0, 1]).
mod palette {
    use sarcoach_msgs::ColorRGBA;
    const fn rgba(r: f32, g: f32, b: f32, a: f32) -> ColorRGBA {
        ColorRGBA { r, g, b, a }
    }
    pub const EMERGENCY: ColorRGBA = rgba(0.90, 0.10, 0.10, 1.0);
    pub const AVOIDANCE: ColorRGBA = rgba(1.00, 0.65, 0.00, 1.0);
    pub const NOMINAL: ColorRGBA = rgba(0.10, 0.75, 0.25, 1.0);
    pub const GOAL: ColorRGBA = rgba(0.20, 0.45, 1.00, 0.8);
    pub const VISITED: ColorRGBA = rgba(0.60, 0.60, 0.60, 0.5);
    pub const TERMINAL: ColorRGBA = rgba(0.60, 0.20, 0.80, 0.8);
    pub const TARGET: ColorRGBA = rgba(0.90, 0.00, 0.60, 0.9);
    pub const LINK: ColorRGBA = rgba(0.80, 0.80, 0.80, 0.8);
    pub const RECOMMENDED: ColorRGBA = rgba(0.10, 0.85, 0.30, 1.0);
    pub const AVOIDED: ColorRGBA = rgba(0.95, 0.15, 0.15, 1.0);
    /// Opacity of the sector fan.
    pub const SECTOR_ALPHA: f32 = 0.25;
}

/// Arrow proportions relative to the line width (shaft diameter): head diameter and length.
const ARROW_HEAD: (f64, f64) = (2.5, 4.0);

/// The colour of an `Advice.regime` code (unknown codes draw as emergency).
pub fn regime_colour(regime: u8) -> msg::ColorRGBA {
    match regime {
        msg::Advice::NOMINAL => palette::NOMINAL,
        msg::Advice::AVOIDANCE => palette::AVOIDANCE,
        _ => palette::EMERGENCY,
    }
}

fn regime_name(regime: u8) -> &'static str {
    match regime {
        msg::Advice::NOMINAL => "NOMINAL",
        msg::Advice::AVOIDANCE => "AVOIDANCE",
        msg::Advice::EMERGENCY => "EMERGENCY",
        _ => "UNKNOWN",
    }
}

fn pt(x: f64, y: f64) -> msg::Point {
    msg::Point { x, y, z: 0.0 }
}

fn along(from: (f64, f64), heading: f64, length: f64) -> msg::Point {
    pt(
        from.0 + length * heading.cos(),
        from.1 + length * heading.sin(),
    )
}

fn uniform(d: f64) -> msg::Vector3 {
    msg::Vector3 { x: d, y: d, z: d }
}

/// The markers of one step: `a` the advice, `m` the mission state of the same step, `vehicle`
/// the vehicle's position in the map frame (the advisor's measurement), m.
pub fn markers_msg(
    a: &msg::Advice,
    m: &msg::MissionState,
    vehicle: (f64, f64),
    common: &CommonParams,
    style: &MarkerStyle,
) -> msg::MarkerArray {
    let header = msg::Header {
        stamp: a.header.stamp,
        frame_id: MAP_FRAME.into(),
    };
    let marker = |ns: &str, kind: i32, color: msg::ColorRGBA| msg::Marker {
        header: header.clone(),
        ns: ns.into(),
        kind,
        action: msg::Marker::ADD,
        color,
        ..Default::default()
    };
    let capture = uniform(2.0 * common.mission.capture_radius_m);
    let colour = regime_colour(a.regime);
    let mut out = vec![msg::Marker {
        header: header.clone(),
        action: msg::Marker::DELETEALL,
        ..Default::default()
    }];

    if !m.goals.is_empty() {
        let colors = (0..m.goals.len())
            .map(|k| {
                if m.visited.get(k).copied().unwrap_or(false) {
                    palette::VISITED
                } else {
                    palette::GOAL
                }
            })
            .collect();
        out.push(msg::Marker {
            scale: capture,
            points: m.goals.iter().map(|g| pt(g.x, g.y)).collect(),
            colors,
            ..marker("goals", msg::Marker::SPHERE_LIST, palette::GOAL)
        });
    }
    if m.has_target {
        let pose = msg::Pose {
            position: pt(m.target.x, m.target.y),
            ..Default::default()
        };
        out.push(msg::Marker {
            pose,
            scale: capture,
            ..marker("target", msg::Marker::SPHERE, palette::TARGET)
        });
    } else {
        let pose = msg::Pose {
            position: pt(m.terminal.x, m.terminal.y),
            ..Default::default()
        };
        let scale = msg::Vector3 {
            z: style.line_m,
            ..capture
        };
        out.push(msg::Marker {
            pose,
            scale,
            ..marker("terminal", msg::Marker::CYLINDER, palette::TERMINAL)
        });
    }
    let v = pt(vehicle.0, vehicle.1);
    out.push(msg::Marker {
        scale: msg::Vector3 {
            x: 0.5 * style.line_m,
            ..Default::default()
        },
        points: vec![v, pt(a.active_goal.x, a.active_goal.y)],
        ..marker("active_goal", msg::Marker::LINE_LIST, palette::LINK)
    });
    let (head_d, head_l) = ARROW_HEAD;
    out.push(msg::Marker {
        scale: msg::Vector3 {
            x: style.line_m,
            y: head_d * style.line_m,
            z: head_l * style.line_m,
        },
        points: vec![v, along(vehicle, a.advised_heading, style.arrow_m)],
        ..marker("advice", msg::Marker::ARROW, colour)
    });
    // The fan in steps no wider than one LiDAR sector.
    let width = 2.0 * a.sector_half_width.max(0.0);
    let sector = std::f64::consts::TAU / common.lidar.num_rays.max(1) as f64;
    let n = ((width / sector).ceil() as usize).max(1);
    let from = a.advised_heading - a.sector_half_width.max(0.0);
    let fan: Vec<msg::Point> = (0..n)
        .flat_map(|i| {
            let (t0, t1) = (
                from + width * i as f64 / n as f64,
                from + width * (i + 1) as f64 / n as f64,
            );
            [
                v,
                along(vehicle, t0, style.arrow_m),
                along(vehicle, t1, style.arrow_m),
            ]
        })
        .collect();
    out.push(msg::Marker {
        scale: uniform(1.0),
        points: fan,
        ..marker(
            "sector",
            msg::Marker::TRIANGLE_LIST,
            msg::ColorRGBA {
                a: palette::SECTOR_ALPHA,
                ..colour
            },
        )
    });
    // One-step endpoints of the moving actions of each set (hovering would sit on the vehicle).
    let levels = common.uav.discrete_speed_levels;
    let ends = |ids: &[u8]| -> Vec<msg::Point> {
        ids.iter()
            .filter_map(|&id| DiscreteAction::from_id(usize::from(id), levels))
            .filter(|d| d.level > 0)
            .map(|d| {
                along(
                    vehicle,
                    d.direction.heading(),
                    d.speed(&common.uav) * common.uav.time_step_s,
                )
            })
            .collect()
    };
    for (ns, ids, c) in [
        ("recommended", &a.recommended, palette::RECOMMENDED),
        ("avoided", &a.avoided, palette::AVOIDED),
    ] {
        let points = ends(ids);
        if !points.is_empty() {
            out.push(msg::Marker {
                scale: uniform(2.0 * style.line_m),
                points,
                ..marker(ns, msg::Marker::SPHERE_LIST, c)
            });
        }
    }
    let above = msg::Pose {
        position: msg::Point {
            x: vehicle.0,
            y: vehicle.1,
            z: 2.0 * style.text_m,
        },
        ..Default::default()
    };
    out.push(msg::Marker {
        pose: above,
        scale: msg::Vector3 {
            z: style.text_m,
            ..Default::default()
        },
        text: format!(
            "{} d_min {:.1} m, cap {:.1} m/s",
            regime_name(a.regime),
            a.d_min,
            a.speed_cap
        ),
        ..marker("regime", msg::Marker::TEXT_VIEW_FACING, colour)
    });
    msg::MarkerArray { markers: out }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn common() -> CommonParams {
        sarcoach_config::load(&sarcoach_config::default_files(
            &sarcoach_config::source_dir(),
        ))
        .unwrap()
        .common
    }

    fn find<'a>(a: &'a msg::MarkerArray, ns: &str) -> Option<&'a msg::Marker> {
        a.markers.iter().find(|m| m.ns == ns)
    }

    const STYLE: MarkerStyle = MarkerStyle {
        arrow_m: 4.0,
        line_m: 0.2,
        text_m: 1.0,
    };

    #[test]
    fn the_advice_and_the_mission_of_a_step_as_markers() {
        let c = common();
        // Hand-made advice at (10, 20): nominal, heading 90°, tolerated ±30°; A_rec = {up at
        // level 2}, A_avoid = {right at 4, down at 0 (hovering)}; L = 5 levels, v_max 4, Δt 0.5.
        let a = msg::Advice {
            header: msg::Header {
                stamp: msg::Time {
                    sec: 3,
                    nanosec: 500_000_000,
                },
                frame_id: "map".into(),
            },
            regime: msg::Advice::NOMINAL,
            d_min: 6.34,
            advised_heading: std::f64::consts::FRAC_PI_2,
            speed_cap: 3.0,
            sector_half_width: 30f64.to_radians(),
            active_goal: msg::Point {
                x: 10.0,
                y: 40.0,
                z: 0.0,
            },
            recommended: vec![2],
            avoided: vec![19, 5],
            ..Default::default()
        };
        let m = msg::MissionState {
            goals: vec![
                msg::Point {
                    x: 10.0,
                    y: 40.0,
                    z: 0.0,
                },
                msg::Point {
                    x: 60.0,
                    y: 5.0,
                    z: 0.0,
                },
            ],
            visited: vec![false, true],
            terminal: msg::Point {
                x: 90.0,
                y: 90.0,
                z: 0.0,
            },
            ..Default::default()
        };
        let out = markers_msg(&a, &m, (10.0, 20.0), &c, &STYLE);
        assert_eq!(
            out.markers[0].action,
            msg::Marker::DELETEALL,
            "each array replaces the last picture whole"
        );
        assert!(
            out.markers
                .iter()
                .all(|k| k.header.frame_id == "map" && k.header.stamp == a.header.stamp)
        );
        let goals = find(&out, "goals").unwrap();
        assert_eq!(goals.points.len(), 2);
        assert_eq!(goals.colors, vec![palette::GOAL, palette::VISITED]);
        assert_eq!(goals.scale.x, 2.0 * c.mission.capture_radius_m);
        assert_eq!(
            find(&out, "terminal").unwrap().pose.position,
            msg::Point {
                x: 90.0,
                y: 90.0,
                z: 0.0
            }
        );
        assert!(
            find(&out, "target").is_none(),
            "no target in a multi-goal episode"
        );
        let arrow = find(&out, "advice").unwrap();
        assert!(
            (arrow.points[1].x - 10.0).abs() < 1e-12 && (arrow.points[1].y - 24.0).abs() < 1e-12,
            "4 m north of the vehicle"
        );
        assert_eq!(arrow.color, palette::NOMINAL);
        // 60° in 10° LiDAR sectors: 6 triangles, spanning 60° to 120° at 4 m.
        let fan = &find(&out, "sector").unwrap().points;
        assert_eq!(fan.len(), 18);
        let angle = |p: &msg::Point| (p.y - 20.0).atan2(p.x - 10.0).to_degrees();
        assert!((angle(&fan[1]) - 60.0).abs() < 1e-9 && (angle(&fan[17]) - 120.0).abs() < 1e-9);
        // Up at level 2: 2 m/s for 0.5 s → 1 m north; right at level 4: 4 m/s → 2 m east; the
        // hovering action is not drawn.
        assert_eq!(
            find(&out, "recommended").unwrap().points,
            vec![msg::Point {
                x: 10.0,
                y: 21.0,
                z: 0.0
            }]
        );
        let avoided = &find(&out, "avoided").unwrap().points;
        assert_eq!(avoided.len(), 1);
        assert!((avoided[0].x - 12.0).abs() < 1e-12 && (avoided[0].y - 20.0).abs() < 1e-12);
        assert_eq!(
            find(&out, "regime").unwrap().text,
            "NOMINAL d_min 6.3 m, cap 3.0 m/s"
        );
    }

    #[test]
    fn a_moving_target_step_in_emergency() {
        let c = common();
        let a = msg::Advice {
            regime: msg::Advice::EMERGENCY,
            sector_half_width: 0.0,
            ..Default::default()
        };
        let m = msg::MissionState {
            has_target: true,
            target: msg::Point {
                x: 5.0,
                y: 6.0,
                z: 0.0,
            },
            ..Default::default()
        };
        let out = markers_msg(&a, &m, (0.0, 0.0), &c, &STYLE);
        assert_eq!(
            find(&out, "target").unwrap().pose.position,
            msg::Point {
                x: 5.0,
                y: 6.0,
                z: 0.0
            }
        );
        assert!(find(&out, "terminal").is_none() && find(&out, "goals").is_none());
        assert!(
            find(&out, "recommended").is_none() && find(&out, "avoided").is_none(),
            "empty sets draw nothing"
        );
        assert_eq!(find(&out, "advice").unwrap().color, palette::EMERGENCY);
        assert_eq!(
            find(&out, "sector").unwrap().points.len(),
            3,
            "a zero-width sector is one degenerate triangle"
        );
        assert!(find(&out, "regime").unwrap().text.starts_with("EMERGENCY"));
    }
}
