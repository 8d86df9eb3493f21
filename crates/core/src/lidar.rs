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

/// Angular tolerance of [`clearance_along`]'s window, in ray spacings: a ray that lies on the
/// window's edge to rounding is inside it.
const WINDOW_EPS: f64 = 1e-9;

/// Minimum range over the rays whose body-frame bearing lies within `half_width` of the
/// body-frame direction `rel_bearing` (edges included), and always over the two rays that bracket
/// it, so that a direction between rays is never judged by one side only (this matters only for
/// windows narrower than the ray spacing). With the shipped 10° window and 36 rays, a direction on
/// a ray is judged by that ray and its two neighbours, one between rays by its two neighbours.
pub fn clearance_along(ranges: &[f64], rel_bearing: f64, half_width: f64) -> f64 {
    let n = ranges.len();
    if n == 0 {
        return 0.0;
    }
    let inc = increment(n);
    let mut f = crate::angle::rem_euclid_tau(rel_bearing) / inc;
    // A direction on a ray (to rounding) is that ray, keeping the window symmetric.
    if (f - f.round()).abs() < WINDOW_EPS {
        f = f.round();
    }
    // Rays j (counted around the ring, possibly below 0 or from n on) with |j − f| ≤ h.
    let h = (half_width.max(0.0) / inc).min(n as f64);
    let lo = (f - h - WINDOW_EPS).ceil().min(f.floor()) as i64;
    let hi = (f + h + WINDOW_EPS).floor().max(f.ceil()) as i64;
    if hi - lo + 1 >= n as i64 {
        return ranges.iter().copied().fold(f64::INFINITY, f64::min);
    }
    let n = n as i64;
    (lo..=hi).fold(f64::INFINITY, |best, j| {
        best.min(ranges[j.rem_euclid(n) as usize])
    })
}

/// Unit vectors `(cos, sin)` of the body-frame bearings of `num_rays` rays (a table for
/// [`free_travel`]).
pub fn ray_directions(num_rays: usize) -> Vec<(f64, f64)> {
    (0..num_rays)
        .map(|i| {
            let (s, c) = bearing(i, num_rays).sin_cos();
            (c, s)
        })
        .collect()
}

/// How far the vehicle can travel along body-frame direction `rel_bearing` before a disk of
/// radius `radius` around it touches one of the scanned obstacle points (the ray endpoints
/// closer than `max_range`; `directions` from [`ray_directions`]). Points behind the motion, or
/// already inside the disk while the motion does not approach them, do not limit it. `+∞` when
/// nothing is in the way.
pub fn free_travel(
    ranges: &[f64],
    directions: &[(f64, f64)],
    rel_bearing: f64,
    radius: f64,
    max_range: f64,
) -> f64 {
    let (hs, hc) = rel_bearing.sin_cos();
    // The loop compiled for the widest vector unit this CPU has (IEEE operations, no
    // contraction: the same result bit for bit on every path).
    pulp::Arch::new()
        .dispatch(|| free_travel_along(ranges, directions, (hc, hs), radius, max_range))
}

#[inline(always)]
fn free_travel_along(
    ranges: &[f64],
    directions: &[(f64, f64)],
    (hc, hs): (f64, f64),
    radius: f64,
    max_range: f64,
) -> f64 {
    let r2 = radius * radius;
    // Branch-free over the rays (the compiler vectorises it): a ray that cannot limit the travel
    // contributes +∞, and min is exact, so the result is that of the obvious loop.
    ranges
        .iter()
        .zip(directions)
        .fold(f64::INFINITY, |best, (&r, &(c, s))| {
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
        // 5° lies between rays 0 and 1: both bracket it, whatever the window.
        assert_eq!(clearance_along(&r, 5f64.to_radians(), 0.0), 3.0);
        // 25° lies between rays 2 and 3 (5° from each); ray 1 is 15° away: outside a ±10°
        // window, inside a ±15° one (edge included).
        assert_eq!(clearance_along(&r, 25f64.to_radians(), 0.0), 10.0);
        assert_eq!(
            clearance_along(&r, 25f64.to_radians(), 10f64.to_radians()),
            10.0
        );
        assert_eq!(
            clearance_along(&r, 25f64.to_radians(), 15f64.to_radians()),
            3.0
        );
        // 19.5°: ray 1 is 9.5° away, inside ±10°; at 20.5° it is 10.5° away, outside.
        assert_eq!(
            clearance_along(&r, 19.5f64.to_radians(), 10f64.to_radians()),
            3.0
        );
        assert_eq!(
            clearance_along(&r, 20.5f64.to_radians(), 10f64.to_radians()),
            10.0
        );
        // On a ray, the window is symmetric and its edges count: 10° ± 10° covers rays 0, 1, 2 only.
        let mut s = vec![10.0; 36];
        s[3] = 1.0;
        assert_eq!(
            clearance_along(&s, 10f64.to_radians(), 10f64.to_radians()),
            10.0
        );
        s[35] = 1.0;
        assert_eq!(clearance_along(&s, 0.0, 10f64.to_radians()), 1.0);
        // Wrap-around: −5° is between rays 35 and 0.
        r[35] = 2.0;
        assert_eq!(clearance_along(&r, -5f64.to_radians(), 0.0), 2.0);
        // A window of half the circle or more covers every ray.
        assert_eq!(
            clearance_along(&s, 90f64.to_radians(), std::f64::consts::PI),
            1.0
        );
    }

    proptest::proptest! {
        #[test]
        fn clearance_is_the_minimum_over_the_window_by_brute_force(
            ranges in proptest::collection::vec(0.1f64..10.0, 36),
            deg in -400.0f64..400.0,
            half in 0.0f64..60.0,
        ) {
            // Second method: every ray's angular distance to the direction in degrees; a ray is in
            // the window when that is at most `half`, or when it is one of the two nearest rays on
            // either side (the bracket). Cases within 1e-6° of a window edge are skipped.
            let dir = deg.rem_euclid(360.0);
            let dist = |i: usize| { let d = (i as f64 * 10.0 - dir).rem_euclid(360.0); d.min(360.0 - d) };
            proptest::prop_assume!((0..36).all(|i| (dist(i) - half).abs() > 1e-6 && dist(i) > 1e-6));
            let below = (dir / 10.0).floor() as usize % 36;
            let above = (below + 1) % 36;
            let want = (0..36)
                .filter(|&i| dist(i) <= half || i == below || i == above)
                .map(|i| ranges[i])
                .fold(f64::INFINITY, f64::min);
            proptest::prop_assert_eq!(clearance_along(&ranges, deg.to_radians(), half.to_radians()), want);
        }
    }

    #[test]
    fn free_travel_of_a_swept_disk_by_hand() {
        let d = ray_directions(36);
        let mut r = vec![10.0; 36];
        // A point 2 m dead ahead: a 0.5 m disk touches it after 1.5 m straight on; moving at
        // 20° the point sits 2·sin 20° = 0.684 m off the path — clear.
        r[0] = 2.0;
        assert!((free_travel(&r, &d, 0.0, 0.5, 10.0) - 1.5).abs() < 1e-12);
        assert_eq!(
            free_travel(&r, &d, 20f64.to_radians(), 0.5, 10.0),
            f64::INFINITY
        );
        // At 10°: lateral 2·sin 10° = 0.347, along 2·cos 10° = 1.970; hit at 1.970 − √(0.25 − 0.347²).
        let lat = 2.0 * 10f64.to_radians().sin();
        let want = 2.0 * 10f64.to_radians().cos() - (0.25 - lat * lat).sqrt();
        assert!((free_travel(&r, &d, 10f64.to_radians(), 0.5, 10.0) - want).abs() < 1e-12);
        // Moving away from it, or sideways past it at 90°, is not limited.
        assert_eq!(
            free_travel(&r, &d, std::f64::consts::PI, 0.5, 10.0),
            f64::INFINITY
        );
        assert_eq!(
            free_travel(&r, &d, std::f64::consts::FRAC_PI_2, 0.5, 10.0),
            f64::INFINITY
        );
        // A point already inside the disk, 0.3 m off at 60°: moving ahead approaches it → 0.
        let mut q = vec![10.0; 36];
        q[6] = 0.3;
        assert_eq!(free_travel(&q, &d, 0.0, 0.5, 10.0), 0.0);
        assert_eq!(
            free_travel(&q, &d, std::f64::consts::PI, 0.5, 10.0),
            f64::INFINITY
        );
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
