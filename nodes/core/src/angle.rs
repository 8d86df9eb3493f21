//! Angle arithmetic. All angles are radians, measured counter-clockwise from the world +x axis
//! (east), as REP 103 prescribes for ENU frames.

use std::f64::consts::{PI, TAU};

/// Wraps an angle into (−π, π].
#[inline]
pub fn wrap(angle: f64) -> f64 {
    let mut a = angle % TAU;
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
        fn wrap_is_in_range_and_same_direction(a in -100.0f64..100.0) {
            let w = wrap(a);
            prop_assert!(w > -PI - 1e-12 && w <= PI + 1e-12);
            prop_assert!((w.cos() - a.cos()).abs() < 1e-9 && (w.sin() - a.sin()).abs() < 1e-9);
        }
    }
}
