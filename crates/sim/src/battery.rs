//! Battery dynamics, eqs. (2)–(3): `b_{t+1} = clip(b_t − Δt · C(s_t, a_t), 0, b_max)` with the
//! energy rate `C = c_hover + c_v · v² + c_ψ · |Δψ| / Δt` (per second). The rate grows with the
//! commanded speed (aerodynamic power rises steeply with airspeed) and with turning; hovering
//! costs a constant. Constants and the reasoning behind them: `params/simulator.yaml`, docs/design.md.

use crate::params::BatteryParams;
use sarcoach_core::Motion;

/// C(s_t, a_t), state of charge per second, for the motion commanded this step.
#[inline]
pub fn energy_rate(p: &BatteryParams, motion: &Motion, dt: f64) -> f64 {
    p.hover_rate_per_s
        + p.speed_coeff_per_s_per_mps2 * motion.speed * motion.speed
        + p.turn_cost_per_rad * motion.yaw_change.abs() / dt
}

/// Eq. (2) with the clip of eq. (3).
#[inline]
pub fn next_charge(p: &BatteryParams, charge: f64, motion: &Motion, dt: f64) -> f64 {
    (charge - dt * energy_rate(p, motion, dt)).clamp(0.0, p.capacity)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> BatteryParams {
        BatteryParams {
            capacity: 1.0,
            initial: 1.0,
            hover_rate_per_s: 0.002,
            speed_coeff_per_s_per_mps2: 0.00075,
            turn_cost_per_rad: 0.002,
        }
    }

    #[test]
    fn rate_by_hand() {
        // v = 4, quarter turn, Δt = 0.5: 0.002 + 0.00075·16 + 0.002·(π/2)/0.5
        let m = Motion {
            heading: 0.0,
            speed: 4.0,
            yaw_change: std::f64::consts::FRAC_PI_2,
        };
        let expect = 0.002 + 0.012 + 0.002 * std::f64::consts::PI;
        assert!((energy_rate(&p(), &m, 0.5) - expect).abs() < 1e-15);
        assert!((next_charge(&p(), 0.5, &m, 0.5) - (0.5 - 0.5 * expect)).abs() < 1e-15);
    }

    #[test]
    fn rate_grows_with_speed_and_turning() {
        let m = |s, y| Motion {
            heading: 0.0,
            speed: s,
            yaw_change: y,
        };
        assert!(energy_rate(&p(), &m(2.0, 0.0), 0.5) > energy_rate(&p(), &m(1.0, 0.0), 0.5));
        assert!(energy_rate(&p(), &m(1.0, 0.3), 0.5) > energy_rate(&p(), &m(1.0, 0.0), 0.5));
        assert!(energy_rate(&p(), &m(1.0, -0.3), 0.5) == energy_rate(&p(), &m(1.0, 0.3), 0.5));
    }

    #[test]
    fn clip_eq3_at_both_ends() {
        let m = Motion {
            heading: 0.0,
            speed: 4.0,
            yaw_change: 0.0,
        };
        assert_eq!(next_charge(&p(), 0.001, &m, 0.5), 0.0);
        let mut charging = p();
        charging.hover_rate_per_s = -1.0; // a (hypothetical) charging pad: the clip keeps b ≤ b_max
        let hover = Motion {
            heading: 0.0,
            speed: 0.0,
            yaw_change: 0.0,
        };
        assert_eq!(next_charge(&charging, 0.9, &hover, 0.5), 1.0);
    }
}
