//! The goal-conditioned observation (§III-E), built in one place for the in-process harness and
//! the learner node alike.
//!
//! Layout (length `N_θ + 6`, all `f32`):
//!
//! | index        | value                                                        |
//! |--------------|--------------------------------------------------------------|
//! | `0..N_θ`     | LiDAR ranges `ℓ_i / R_max` ∈ [0, 1], ray order of the scan     |
//! | `N_θ`        | goal displacement along the body x axis / `displacement_scale_m` |
//! | `N_θ + 1`    | goal displacement along the body y axis (left) / scale        |
//! | `N_θ + 2`    | speed `v / v_max`                                              |
//! | `N_θ + 3`    | `sin ψ`                                                        |
//! | `N_θ + 4`    | `cos ψ`                                                        |
//! | `N_θ + 5`    | battery state of charge `b`                                    |

use sarcoach_core::{CommonParams, Measurement, Point2};

use crate::params::ObservationParams;

/// Number of entries after the ranges.
pub const EXTRA_FEATURES: usize = 6;

/// Length of the observation vector for `common`.
pub fn observation_len(common: &CommonParams) -> usize {
    common.lidar.num_rays + EXTRA_FEATURES
}

/// Writes the observation of state `m` with active goal `goal` into `out` (cleared first).
pub fn build_observation(
    m: &Measurement,
    goal: &Point2<f64>,
    common: &CommonParams,
    p: &ObservationParams,
    out: &mut Vec<f32>,
) {
    out.clear();
    let r_max = common.lidar.max_range_m;
    out.extend(m.ranges.iter().map(|&r| (r.min(r_max) / r_max) as f32));
    let (s, c) = m.heading.sin_cos();
    let d = goal - m.position;
    let forward = c * d.x + s * d.y;
    let left = -s * d.x + c * d.y;
    let scale = p.displacement_scale_m;
    out.extend_from_slice(&[
        (forward / scale) as f32,
        (left / scale) as f32,
        (m.speed / common.uav.v_max_mps) as f32,
        s as f32,
        c as f32,
        m.battery as f32,
    ]);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped `/**` block, with a 4-ray LiDAR for a hand-sized example.
    fn common() -> CommonParams {
        let v: serde_yaml_ng::Value =
            serde_yaml_ng::from_str(include_str!("../../../params/common.yaml")).unwrap();
        let mut c: CommonParams =
            serde_yaml_ng::from_value(v["/**"]["ros__parameters"].clone()).unwrap();
        c.lidar.num_rays = 4;
        c
    }

    #[test]
    fn body_frame_displacement_by_hand() {
        // Heading north (ψ = π/2), goal 3 m east and 4 m north: 4 m ahead, 3 m to the right.
        let m = Measurement {
            position: Point2::new(10.0, 20.0),
            heading: std::f64::consts::FRAC_PI_2,
            speed: 2.0,
            battery: 0.75,
            ranges: vec![10.0, 5.0, 2.5, 12.0],
        };
        let mut o = Vec::new();
        build_observation(
            &m,
            &Point2::new(13.0, 24.0),
            &common(),
            &ObservationParams {
                displacement_scale_m: 100.0,
            },
            &mut o,
        );
        let want = [1.0, 0.5, 0.25, 1.0, 0.04, -0.03, 0.5, 1.0, 0.0, 0.75];
        assert_eq!(o.len(), observation_len(&common()));
        for (i, (a, b)) in o.iter().zip(want).enumerate() {
            assert!((a - b).abs() < 1e-6, "entry {i}: {a} vs {b}");
        }
    }
}
