//! Angle arithmetic. All angles are radians, measured counter-clockwise from the world +x axis
//! (east), as REP 103 prescribes for ENU frames.

use std::f64::consts::{PI, TAU};

/// `x % 2π` (C's fmod). fmod is exact and returns `x` itself when |x| < 2π, so that case —
/// nearly every call — skips the libm call; the result is the same bit for bit.
#[inline]
pub fn rem_tau(x: f64) -> f64 {
    if x.abs() < TAU { x } else { x % TAU }
}

/// `x.rem_euclid(2π)`, bit for bit, through [`rem_tau`].
#[inline]
pub fn rem_euclid_tau(x: f64) -> f64 {
    let r = rem_tau(x);
    if r < 0.0 { r + TAU } else { r }
}

/// Wraps an angle into (−π, π].
#[inline]
pub fn wrap(angle: f64) -> f64 {
    let mut a = rem_tau(angle);
    if a <= -PI {
        a += TAU;
    } else if a > PI {
        a -= TAU;
    }
    a
}

/// Signed smallest rotation from `from` to `to`, in (−π, π].
#[inline]
pub fn diff(to: f64, from: f64) -> f64 {
    wrap(to - from)
}

/// Unsigned angular distance between two directions, in [0, π].
#[inline]
pub fn distance(a: f64, b: f64) -> f64 {
    diff(a, b).abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn wraps_known_values() {
        assert!((wrap(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap(-PI) - PI).abs() < 1e-12);
        assert!((wrap(-0.5) + 0.5).abs() < 1e-15);
        assert!((diff(0.1, TAU - 0.1) - 0.2).abs() < 1e-12);
        assert!((distance(PI - 0.1, -PI + 0.1) - 0.2).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn remainders_equal_the_std_ones_bit_for_bit(a in prop_oneof![-20.0f64..20.0, -1e6f64..1e6, Just(TAU), Just(-TAU), Just(-0.0), Just(0.0)]) {
            prop_assert_eq!(rem_tau(a).to_bits(), (a % TAU).to_bits());
            prop_assert_eq!(rem_euclid_tau(a).to_bits(), a.rem_euclid(TAU).to_bits());
        }

        #[test]
        fn wrap_is_in_range_and_same_direction(a in -100.0f64..100.0) {
            let w = wrap(a);
            prop_assert!(w > -PI - 1e-12 && w <= PI + 1e-12);
            prop_assert!((w.cos() - a.cos()).abs() < 1e-9 && (w.sin() - a.sin()).abs() < 1e-9);
        }
    }
}
