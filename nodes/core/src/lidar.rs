//! The LiDAR bearing layout shared by the simulator, the advisor and (later) the LaserScan
//! messages: ray `i` of `n` points at body-frame bearing `i·2π/n`, bearing 0 along the body
//! heading, counter-clockwise positive — `angle_min = 0`, `angle_increment = 2π/n` in
//! sensor_msgs/LaserScan terms.

use std::f64::consts::TAU;

/// Angle between neighbouring rays.
#[inline]
pub fn increment(num_rays: usize) -> f64 {
    TAU / num_rays as f64
}

/// Body-frame bearing of ray `index`.
#[inline]
pub fn bearing(index: usize, num_rays: usize) -> f64 {
    index as f64 * increment(num_rays)
}

/// World-frame direction of ray `index` for a vehicle with yaw `heading`.
#[inline]
pub fn world_bearing(index: usize, num_rays: usize, heading: f64) -> f64 {
    crate::angle::wrap(heading + bearing(index, num_rays))
}

/// `i mod n` for `i < 2n` without a division (ray indices around the ring).
#[inline]
pub fn ring_index(i: usize, n: usize) -> usize {
    if i >= n { i - n } else { i }
}

/// Minimum range over the rays whose body-frame bearing lies within `half_width` of the
/// body-frame direction `rel_bearing`; the two rays that bracket it are always included, so a
/// direction that falls between rays is never judged by one side only.
pub fn clearance_along(ranges: &[f64], rel_bearing: f64, half_width: f64) -> f64 {
    let n = ranges.len();
    if n == 0 {
        return 0.0;
    }
    let inc = increment(n);
    let f = crate::angle::rem_euclid_tau(rel_bearing) / inc;
    // Every index below stays under 2n.
    let ring = |i: usize| ring_index(i, n);
    // A direction on a ray (to rounding) is bracketed by that ray alone, keeping the window
    // symmetric.
    let nearest = f.round();
    let (below, above) = if (f - nearest).abs() < 1e-9 {
        let i = ring(nearest as usize);
        (i, i)
    } else {
        let below = ring(f.floor() as usize);
        (below, ring(below + 1))
    };
    let mut best = ranges[below].min(ranges[above]);
    let extra = (half_width / inc).floor() as usize;
    for k in 1..=extra.min(n / 2) {
        best = best.min(ranges[ring(below + n - k)]).min(ranges[ring(above + k)]);
    }
    best
}

/// Unit vectors `(cos, sin)` of the body-frame bearings of `num_rays` rays (a table for
/// [`free_travel`]).
pub fn ray_directions(num_rays: usize) -> Vec<(f64, f64)> {
    (0..num_rays).map(|i| {
        let (s, c) = bearing(i, num_rays).sin_cos();
        (c, s)
    }).collect()
}

/// How far the vehicle can travel along body-frame direction `rel_bearing` before a disk of
/// radius `radius` around it touches one of the scanned obstacle points (the ray endpoints
/// closer than `max_range`; `directions` from [`ray_directions`]). Points behind the motion, or
/// already inside the disk while the motion does not approach them, do not limit it. `+∞` when
/// nothing is in the way.
pub fn free_travel(ranges: &[f64], directions: &[(f64, f64)], rel_bearing: f64, radius: f64, max_range: f64) -> f64 {
    let (hs, hc) = rel_bearing.sin_cos();
    // The loop compiled for the widest vector unit this CPU has (IEEE operations, no
    // contraction: the same result bit for bit on every path).
    pulp::Arch::new().dispatch(|| free_travel_along(ranges, directions, (hc, hs), radius, max_range))
}

#[inline(always)]
fn free_travel_along(ranges: &[f64], directions: &[(f64, f64)], (hc, hs): (f64, f64), radius: f64, max_range: f64) -> f64 {
    let r2 = radius * radius;
    // Branch-free over the rays (the compiler vectorises it): a ray that cannot limit the travel
    // contributes +∞, and min is exact, so the result is that of the obvious loop.
    ranges.iter().zip(directions).fold(f64::INFINITY, |best, (&r, &(c, s))| {
        let (px, py) = (r * c, r * s);
        let along = px * hc + py * hs;
        let lateral = (py * hc - px * hs).abs();
        let limit = (along - (r2 - lateral * lateral).sqrt()).max(0.0);
        let counts = r < max_range && along > 0.0 && lateral < radius;
        best.min(if counts { limit } else { f64::INFINITY })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bearings_follow_laserscan_layout() {
        assert_eq!(bearing(0, 36), 0.0);
        assert!((bearing(9, 36) - TAU / 4.0).abs() < 1e-12);
        assert!((world_bearing(18, 36, 0.0).abs() - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn clearance_brackets_and_window() {
        let mut r = vec![10.0; 36];
        r[1] = 3.0; // 10°
        // 5° lies between rays 0 and 1: both bracket it.
        assert_eq!(clearance_along(&r, 5f64.to_radians(), 0.0), 3.0);
        // 25° lies between rays 2 and 3; ray 1 is only included with a window of ≥ 10°.
        assert_eq!(clearance_along(&r, 25f64.to_radians(), 0.0), 10.0);
        assert_eq!(clearance_along(&r, 25f64.to_radians(), 10f64.to_radians()), 3.0);
        // On a ray, the window is symmetric: 10° ± 10° covers rays 0, 1, 2 only.
        let mut s = vec![10.0; 36];
        s[3] = 1.0;
        assert_eq!(clearance_along(&s, 10f64.to_radians(), 10f64.to_radians()), 10.0);
        s[35] = 1.0;
        assert_eq!(clearance_along(&s, 0.0, 10f64.to_radians()), 1.0);
        // Wrap-around: −5° is between rays 35 and 0.
        r[35] = 2.0;
        assert_eq!(clearance_along(&r, -5f64.to_radians(), 0.0), 2.0);
    }

    #[test]
    fn free_travel_of_a_swept_disk_by_hand() {
        let d = ray_directions(36);
        let mut r = vec![10.0; 36];
        // A point 2 m dead ahead: a 0.5 m disk touches it after 1.5 m straight on; moving at
        // 20° the point sits 2·sin 20° = 0.684 m off the path — clear.
        r[0] = 2.0;
        assert!((free_travel(&r, &d, 0.0, 0.5, 10.0) - 1.5).abs() < 1e-12);
        assert_eq!(free_travel(&r, &d, 20f64.to_radians(), 0.5, 10.0), f64::INFINITY);
        // At 10°: lateral 2·sin 10° = 0.347, along 2·cos 10° = 1.970; hit at 1.970 − √(0.25 − 0.347²).
        let lat = 2.0 * 10f64.to_radians().sin();
        let want = 2.0 * 10f64.to_radians().cos() - (0.25 - lat * lat).sqrt();
        assert!((free_travel(&r, &d, 10f64.to_radians(), 0.5, 10.0) - want).abs() < 1e-12);
        // Moving away from it, or sideways past it at 90°, is not limited.
        assert_eq!(free_travel(&r, &d, std::f64::consts::PI, 0.5, 10.0), f64::INFINITY);
        assert_eq!(free_travel(&r, &d, std::f64::consts::FRAC_PI_2, 0.5, 10.0), f64::INFINITY);
        // A point already inside the disk, 0.3 m off at 60°: moving ahead approaches it → 0.
        let mut q = vec![10.0; 36];
        q[6] = 0.3;
        assert_eq!(free_travel(&q, &d, 0.0, 0.5, 10.0), 0.0);
        assert_eq!(free_travel(&q, &d, std::f64::consts::PI, 0.5, 10.0), f64::INFINITY);
    }

    proptest::proptest! {
        #[test]
        fn free_travel_is_the_same_on_every_instruction_set(
            ranges in proptest::collection::vec(proptest::prop_oneof![0.05f64..10.0, proptest::strategy::Just(10.0)], 36),
            rel in -7.0f64..7.0,
            radius in 0.1f64..1.5,
        ) {
            // The dispatched loop (AVX2 where present) against the same loop compiled for the
            // baseline instruction set.
            let d = ray_directions(36);
            let (hs, hc) = rel.sin_cos();
            let baseline = free_travel_along(&ranges, &d, (hc, hs), radius, 10.0);
            proptest::prop_assert_eq!(free_travel(&ranges, &d, rel, radius, 10.0).to_bits(), baseline.to_bits());
        }
    }
}
