//! The one exponential backoff: the wait before a retry doubles from a first delay up to a cap
//! (the alert outbox's resends, a live camera's reopens).

/// The wait before retry `attempt` (1-based; 0 is read as 1): `first_s · 2^(attempt−1)`, at most
/// `max_s`, seconds.
///
/// ```
/// use approx::assert_relative_eq;
/// use omobot_core::doubling_delay_s;
/// assert_relative_eq!(doubling_delay_s(0.5, 8.0, 1), 0.5);
/// assert_relative_eq!(doubling_delay_s(0.5, 8.0, 3), 2.0);
/// assert_relative_eq!(doubling_delay_s(0.5, 8.0, 40), 8.0);
/// ```
pub fn doubling_delay_s(first_s: f64, max_s: f64, attempt: u32) -> f64 {
    (first_s * f64::from(1u32 << attempt.saturating_sub(1).min(30))).min(max_s)
}
