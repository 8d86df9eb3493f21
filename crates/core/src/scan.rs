//! Any planar LaserScan (REP 117) to the paper's N_θ bearings (docs/design.md §G17).
//!
//! Ray `i` of a scan points at body-frame bearing `mount_yaw + angle_min + i·angle_increment`
//! from the laser's origin `(mount_x, mount_y)` on the body. A laser at the body origin reads
//! body ranges directly; one mounted off it has each reading placed as a point on the body and
//! read back as the bearing and distance of that point from the body origin (what the paper's
//! rays, cast from the vehicle's centre, would measure).
//! Sector `j` of the paper's layout is the half-open arc `[j·Δ − Δ/2, j·Δ + Δ/2)` around bearing
//! `j·Δ`, Δ = 2π/N_θ, and its range is the minimum over the rays that fall in it of:
//! a finite reading within `[range_min, range_max]` — that distance; `+∞` (no return within
//! `range_max`) — `range_max`; `−∞` (an object closer than `range_min`) — 0, since all the sensor
//! says is that something is nearer than it can measure. NaN and finite readings outside
//! `[range_min, range_max]` are invalid (REP 117) and say nothing. Everything is capped at R_max.
//! A sector that no valid ray falls in — outside the field of view, or only invalid readings —
//! is unobserved: it gets the caller's `unobserved` range and is flagged.
//!
//! A scan already in our layout (N_θ rays from bearing 0, our range limits) maps ray `j` to
//! sector `j` and passes through unchanged.

use std::f64::consts::TAU;

/// Where a scan's rays point and what its readings may be (sensor_msgs/LaserScan's fields, with
/// the laser's yaw on the body).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanGeometry {
    /// Bearing of the first ray in the laser frame, rad.
    pub angle_min: f64,
    /// Angle between rays, rad (negative: clockwise).
    pub angle_increment: f64,
    /// Shortest valid reading, m.
    pub range_min: f64,
    /// Longest valid reading, m.
    pub range_max: f64,
    /// Yaw of the laser frame in the body frame, rad.
    pub mount_yaw: f64,
    /// x of the laser's origin in the body frame, m.
    pub mount_x: f64,
    /// y of the laser's origin in the body frame, m.
    pub mount_y: f64,
}

/// A scan that cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScanError {
    /// A geometry field that is not usable.
    #[error("scan {field} = {value}: {why}")]
    Geometry {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is wrong.
        why: &'static str,
    },
    /// No rays.
    #[error("scan has no rays")]
    Empty,
}

/// The paper's bearings of one scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Sectors {
    /// Range of each sector, m (the unobserved ones at the caller's value).
    pub ranges: Vec<f64>,
    /// Whether a valid reading fell in each sector.
    pub observed: Vec<bool>,
}

fn check(field: &'static str, value: f64, ok: bool, why: &'static str) -> Result<(), ScanError> {
    if ok {
        Ok(())
    } else {
        Err(ScanError::Geometry { field, value, why })
    }
}

/// The `n` sector ranges of `readings` (module docs), capped at `r_max`; sectors no valid ray
/// falls in get `unobserved`.
pub fn to_sectors(
    g: &ScanGeometry,
    readings: &[f32],
    n: usize,
    r_max: f64,
    unobserved: f64,
) -> Result<Sectors, ScanError> {
    check(
        "angle_min",
        g.angle_min,
        g.angle_min.is_finite(),
        "must be finite",
    )?;
    check(
        "angle_increment",
        g.angle_increment,
        g.angle_increment.is_finite() && g.angle_increment != 0.0,
        "must be finite and not 0",
    )?;
    check(
        "range_min",
        g.range_min,
        g.range_min.is_finite() && g.range_min >= 0.0,
        "must be finite and >= 0",
    )?;
    check(
        "range_max",
        g.range_max,
        g.range_max.is_finite() && g.range_max > g.range_min,
        "must be finite and above range_min",
    )?;
    check(
        "mount yaw",
        g.mount_yaw,
        g.mount_yaw.is_finite(),
        "must be finite",
    )?;
    check(
        "mount x",
        g.mount_x,
        g.mount_x.is_finite(),
        "must be finite",
    )?;
    check(
        "mount y",
        g.mount_y,
        g.mount_y.is_finite(),
        "must be finite",
    )?;
    let offset = g.mount_x != 0.0 || g.mount_y != 0.0;
    if readings.is_empty() || n == 0 {
        return Err(ScanError::Empty);
    }
    let width = TAU / n as f64;
    let mut ranges = vec![f64::INFINITY; n];
    let mut observed = vec![false; n];
    for (i, &r) in readings.iter().enumerate() {
        let r = f64::from(r);
        let value = if r == f64::INFINITY {
            g.range_max
        } else if r == f64::NEG_INFINITY {
            0.0
        } else if r.is_finite() && (g.range_min..=g.range_max).contains(&r) {
            r
        } else {
            continue;
        };
        let mut bearing = g.mount_yaw + g.angle_min + i as f64 * g.angle_increment;
        let mut value = value;
        if offset {
            let (x, y) = (
                g.mount_x + value * bearing.cos(),
                g.mount_y + value * bearing.sin(),
            );
            (bearing, value) = (y.atan2(x), x.hypot(y));
        }
        let j = (crate::angle::rem_euclid_tau(bearing + width / 2.0) / width) as usize % n;
        ranges[j] = ranges[j].min(value.min(r_max));
        observed[j] = true;
    }
    for (r, &seen) in ranges.iter_mut().zip(&observed) {
        if !seen {
            *r = unobserved;
        }
    }
    Ok(Sectors { ranges, observed })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    const DEG: f64 = PI / 180.0;

    fn full(n_rays: usize) -> ScanGeometry {
        ScanGeometry {
            angle_min: 0.0,
            angle_increment: (TAU / n_rays as f64) as f32 as f64,
            range_min: 0.0,
            range_max: 10.0,
            mount_yaw: 0.0,
            mount_x: 0.0,
            mount_y: 0.0,
        }
    }

    /// Rays every `step_deg` from `from_deg` seeing a wall: range `near` within 14.5° either side
    /// of bearing 90° (clear of the sector edges at 75° and 105°, which rounding may put a ray on
    /// either side of), `far` elsewhere.
    fn wall(from_deg: f64, step_deg: f64, count: usize, near: f32, far: f32) -> Vec<f32> {
        (0..count)
            .map(|i| {
                let b = (from_deg + i as f64 * step_deg).rem_euclid(360.0);
                if (b - 90.0).abs() <= 14.5 { near } else { far }
            })
            .collect()
    }

    #[test]
    fn dense_full_scans_give_the_minimum_of_each_ten_degree_sector() {
        // 360, 720 and 1081 rays over the full circle: sector 9 (85°..95°) and its neighbours
        // within the wall (75°..105°) read `near`; a sector is the minimum of its rays.
        for n_rays in [360usize, 720, 1081] {
            let step = 360.0 / n_rays as f64;
            let mut readings = wall(0.0, step, n_rays, 2.5, 8.0);
            // One short reading in sector 20 (195°..205°), and NaN over sector 30 (295°..305°) and
            // a degree beyond each edge.
            readings[(200.0 / step) as usize] = 1.25;
            for (i, r) in readings.iter_mut().enumerate() {
                let b = i as f64 * step;
                if (294.0..=306.0).contains(&b) {
                    *r = f32::NAN;
                }
            }
            let s = to_sectors(&full(n_rays), &readings, 36, 10.0, 2.0).unwrap();
            for j in 0..36 {
                let want = match j {
                    8..=10 => 2.5,
                    20 => 1.25,
                    30 => 2.0,
                    _ => 8.0,
                };
                assert_eq!(
                    s.ranges[j],
                    f64::from(want as f32),
                    "{n_rays} rays, sector {j}"
                );
                assert_eq!(s.observed[j], j != 30, "{n_rays} rays, sector {j}");
            }
        }
    }

    #[test]
    fn a_270_degree_scan_leaves_the_rear_unobserved() {
        // Hokuyo-style: 1081 rays from −135° to +135°, ¼° apart, no return anywhere.
        let g = ScanGeometry {
            angle_min: -135.0 * DEG,
            angle_increment: 0.25 * DEG,
            range_min: 0.02,
            range_max: 30.0,
            ..full(1)
        };
        let s = to_sectors(&g, &vec![f32::INFINITY; 1081], 36, 10.0, 2.0).unwrap();
        // Sector j covers [10j − 5°, 10j + 5°) and the rays [−135°, 135°] = [225°, 360°) ∪ [0°, 135°]:
        // sectors 0..=13 and 24..=35 are seen, 15..=22 (the rear) are not; 14 and 23 hold one edge
        // ray each, which rounding may put on either side of their boundary, so they are not judged.
        for j in (0..36).filter(|j| ![14, 23].contains(j)) {
            let seen = !(15..=22).contains(&j);
            assert_eq!(s.observed[j], seen, "sector {j}");
            assert_eq!(
                s.ranges[j],
                if seen { 10.0 } else { 2.0 },
                "sector {j}: +∞ is free up to min(range_max, R_max)"
            );
        }
    }

    #[test]
    fn rep_117_special_values_and_out_of_range_readings() {
        let g = ScanGeometry {
            range_min: 0.5,
            range_max: 8.0,
            ..full(36)
        };
        let mut readings = vec![5.0f32; 36];
        readings[1] = f32::NEG_INFINITY; // closer than range_min: 0
        readings[2] = 0.2; // below range_min: invalid
        readings[3] = 9.0; // above range_max: invalid
        readings[4] = f32::INFINITY; // no return within range_max: range_max
        readings[5] = f32::NAN;
        readings[6] = 0.5; // range_min itself is valid
        let s = to_sectors(&g, &readings, 36, 10.0, 1.5).unwrap();
        assert_eq!(&s.ranges[..7], &[5.0, 0.0, 1.5, 1.5, 8.0, 1.5, 0.5]);
        assert_eq!(
            &s.observed[..7],
            &[true, true, false, false, true, false, true]
        );
    }

    /// By hand: a laser 0.5 m ahead of the body origin. Its ray to the left (90°) reading 2 m
    /// hits the point (0.5, 2) of the body: bearing atan2(2, 0.5) = 75.96° (sector 8, which spans
    /// [75°, 85°)), distance √4.25 = 2.0616 m. Its ray straight ahead reading 3 m hits (3.5, 0).
    #[test]
    fn a_laser_mounted_off_the_body_origin_reads_from_the_body_origin() {
        let g = ScanGeometry {
            mount_x: 0.5,
            ..full(360)
        };
        let mut readings = vec![9.0f32; 360];
        readings[90] = 2.0;
        readings[0] = 3.0;
        let s = to_sectors(&g, &readings, 36, 10.0, 2.0).unwrap();
        assert!(
            (s.ranges[8] - 4.25f64.sqrt()).abs() < 1e-6,
            "{}",
            s.ranges[8]
        );
        assert!((s.ranges[0] - 3.5).abs() < 1e-6, "{}", s.ranges[0]);
        // Everywhere else the 9 m readings, seen from 0.5 m behind the laser: 8.5 to 9.5 m.
        assert!(
            s.ranges
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != 0 && j != 8)
                .all(|(_, &r)| (8.5 - 1e-6..=9.5 + 1e-6).contains(&r)),
            "{:?}",
            s.ranges
        );
        assert!(s.observed.iter().all(|&o| o));
    }

    #[test]
    fn a_mounting_yaw_and_a_clockwise_scan_land_on_the_body_bearings() {
        // A laser yawed +90° on the body whose ray 0 sees a wall: the wall is at body bearing 90°.
        let g = ScanGeometry {
            mount_yaw: 90.0 * DEG,
            ..full(360)
        };
        let mut readings = vec![9.0f32; 360];
        readings[0] = 1.0;
        let s = to_sectors(&g, &readings, 36, 10.0, 2.0).unwrap();
        assert_eq!((s.ranges[9], s.ranges[0]), (1.0, 9.0));
        // Clockwise: ray i at −i°; ray 90 is at −90° = 270°, sector 27.
        let g = ScanGeometry {
            angle_increment: -DEG,
            ..full(360)
        };
        let mut readings = vec![9.0f32; 360];
        readings[90] = 1.0;
        let s = to_sectors(&g, &readings, 36, 10.0, 2.0).unwrap();
        assert_eq!((s.ranges[27], s.ranges[9]), (1.0, 9.0));
    }

    #[test]
    fn unusable_geometry_is_named() {
        let bad = [
            (
                ScanGeometry {
                    angle_increment: 0.0,
                    ..full(36)
                },
                "angle_increment",
            ),
            (
                ScanGeometry {
                    angle_min: f64::NAN,
                    ..full(36)
                },
                "angle_min",
            ),
            (
                ScanGeometry {
                    range_max: 0.0,
                    ..full(36)
                },
                "range_max",
            ),
            (
                ScanGeometry {
                    range_min: -1.0,
                    ..full(36)
                },
                "range_min",
            ),
        ];
        for (g, field) in bad {
            let e = to_sectors(&g, &[1.0; 36], 36, 10.0, 2.0)
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(&format!("scan {field} = ")), "{e}");
        }
        assert_eq!(
            to_sectors(&full(36), &[], 36, 10.0, 2.0),
            Err(ScanError::Empty)
        );
    }

    proptest! {
        /// A scan in our own layout (36 rays from bearing 0 at the float32 increment the messages
        /// carry, ranges below R_max or +∞ for none) passes through bit for bit.
        #[test]
        fn our_own_scans_pass_through_unchanged(ranges in proptest::collection::vec(prop_oneof![0.0f32..10.0, Just(f32::INFINITY)], 36)) {
            let s = to_sectors(&full(36), &ranges, 36, 10.0, 2.0).unwrap();
            let want: Vec<f64> = ranges.iter().map(|&r| if r == f32::INFINITY { 10.0 } else { f64::from(r) }).collect();
            prop_assert_eq!(s.ranges, want);
            prop_assert!(s.observed.iter().all(|&o| o));
        }
    }
}
