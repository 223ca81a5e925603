//! Angles: the one wrapping helper of the workspace.

use std::f64::consts::{PI, TAU};

/// Wraps an angle in radians to the half-open interval (−π, π]. Non-finite input gives 0 (a
/// heading that is not a number is treated as "straight ahead" rather than poisoning a pose).
///
/// ```
/// use approx::assert_relative_eq;
/// use omobot_core::wrap_to_pi;
/// assert_relative_eq!(wrap_to_pi(3.0 * std::f64::consts::PI), std::f64::consts::PI, epsilon = 1e-12);
/// assert_relative_eq!(wrap_to_pi(-std::f64::consts::PI), std::f64::consts::PI, epsilon = 1e-12);
/// assert_relative_eq!(wrap_to_pi(-0.5), -0.5);
/// ```
pub fn wrap_to_pi(angle_rad: f64) -> f64 {
    if !angle_rad.is_finite() {
        return 0.0;
    }
    let w = angle_rad.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_is_minus_pi_exclusive_to_pi_inclusive() {
        for k in -2000..2000 {
            let a = f64::from(k) * 0.01;
            let w = wrap_to_pi(a);
            assert!(w > -PI && w <= PI, "{a} → {w}");
            assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-9, "{a} → {w} is not a whole number of turns away");
        }
        assert_eq!(wrap_to_pi(f64::NAN), 0.0);
        assert_eq!(wrap_to_pi(f64::INFINITY), 0.0);
    }
}
