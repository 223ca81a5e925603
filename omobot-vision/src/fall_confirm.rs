//! Fall confirmation over time for tracked persons: a track is confirmed fallen when it has been
//! judged fallen without a "not fallen" verdict in between for at least
//! [`FallConfirmConfig::min_fallen_s`] seconds, or in at least K of its last M judged frames
//! ([`FallConfirmConfig::k_of_m`]). Once confirmed, the same track is not confirmed again for
//! [`FallConfirmConfig::track_cooldown_s`], and no track is for [`FallConfirmConfig::global_cooldown_s`]
//! (one fall seen as several lying people is one event). The patrol's confirmation
//! (`omobot-patrol`) counts views the robot moves to take; this one counts frames of a fixed
//! camera, so the two share nothing but the idea.

use std::collections::{BTreeMap, VecDeque};

use crate::error::VisionError;

/// The longest K-of-M window a [`FallConfirmer`] keeps per track.
pub const MAX_CONFIRM_WINDOW: usize = 1024;

/// When a tracked person's fall is confirmed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FallConfirmConfig {
    /// Fallen without a "not fallen" verdict between for at least this long, seconds (`None`: no
    /// time rule).
    pub min_fallen_s: Option<f64>,
    /// `(K, M)`: fallen in at least K of the track's last M judged frames (`None`: no count rule).
    pub k_of_m: Option<(usize, usize)>,
    /// After a confirmation, the same track is not confirmed again for this long, seconds.
    pub track_cooldown_s: f64,
    /// After a confirmation, no track is confirmed for this long, seconds.
    pub global_cooldown_s: f64,
}

impl Default for FallConfirmConfig {
    fn default() -> Self {
        Self { min_fallen_s: Some(2.0), k_of_m: None, track_cooldown_s: 300.0, global_cooldown_s: 60.0 }
    }
}

impl FallConfirmConfig {
    /// Checks at least one rule is set, times are finite and non-negative, and 1 ≤ K ≤ M ≤
    /// [`MAX_CONFIRM_WINDOW`].
    pub fn validate(&self) -> Result<(), VisionError> {
        let bad = |m: &str| Err(VisionError::InvalidParameter(format!("fall confirmation: {m}")));
        if self.min_fallen_s.is_none() && self.k_of_m.is_none() {
            return bad("set a minimum fallen time or K of M frames");
        }
        let time_ok = |t: f64| t.is_finite() && t >= 0.0;
        if !self.min_fallen_s.is_none_or(time_ok) || !time_ok(self.track_cooldown_s) || !time_ok(self.global_cooldown_s) {
            return bad("times must be finite and non-negative");
        }
        if let Some((k, m)) = self.k_of_m
            && !(1 <= k && k <= m && m <= MAX_CONFIRM_WINDOW)
        {
            return bad(&format!("K of M needs 1 <= K <= M <= {MAX_CONFIRM_WINDOW}"));
        }
        Ok(())
    }
}

/// A confirmed fall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfirmedFall {
    /// The track.
    pub track_id: u64,
    /// Time of the frame that confirmed it, seconds.
    pub time_s: f64,
    /// Since when the track has been judged fallen without interruption, seconds.
    pub fallen_since_s: f64,
    /// Fallen frames among the track's last M (or all its judged frames kept, without K of M).
    pub fallen_frames: usize,
    /// Judged frames those were counted over.
    pub judged_frames: usize,
}

#[derive(Debug, Clone, Default)]
struct TrackState {
    fallen_since_s: Option<f64>,
    window: VecDeque<bool>,
    last_confirmed_s: Option<f64>,
}

/// Confirms falls of tracked persons from their per-frame verdicts.
#[derive(Debug, Clone)]
pub struct FallConfirmer {
    config: FallConfirmConfig,
    tracks: BTreeMap<u64, TrackState>,
    last_confirmed_s: Option<f64>,
}

impl FallConfirmer {
    /// A confirmer without history; `config` is checked.
    pub fn new(config: FallConfirmConfig) -> Result<Self, VisionError> {
        config.validate()?;
        Ok(Self { config, tracks: BTreeMap::new(), last_confirmed_s: None })
    }

    /// The configuration.
    pub fn config(&self) -> &FallConfirmConfig {
        &self.config
    }

    /// Forgets a track (dropped by the tracker), bounding the state to the live tracks.
    pub fn forget(&mut self, track_id: u64) {
        self.tracks.remove(&track_id);
    }

    /// Adds one frame at `time_s`: each tracked person seen in it with its verdict (`Some(true)`
    /// fallen, `Some(false)` not fallen, `None` not judged, which neither breaks nor extends a
    /// streak). Returns the falls this frame confirms, at most one while the global cooldown is
    /// longer than zero.
    pub fn update(&mut self, time_s: f64, seen: &[(u64, Option<bool>)]) -> Vec<ConfirmedFall> {
        let window_len = self.config.k_of_m.map_or(1, |(_, m)| m);
        let mut out = Vec::new();
        for &(id, verdict) in seen {
            let state = self.tracks.entry(id).or_default();
            let Some(fallen) = verdict else { continue };
            state.window.push_back(fallen);
            while state.window.len() > window_len {
                state.window.pop_front();
            }
            if !fallen {
                state.fallen_since_s = None;
                continue;
            }
            let since = *state.fallen_since_s.get_or_insert(time_s);
            let fallen_frames = state.window.iter().filter(|f| **f).count();
            let by_time = self.config.min_fallen_s.is_some_and(|t| time_s - since >= t);
            let by_count = self.config.k_of_m.is_some_and(|(k, _)| fallen_frames >= k);
            let cooled = |last: Option<f64>, cooldown_s: f64| last.is_none_or(|l| time_s - l >= cooldown_s);
            if (by_time || by_count)
                && cooled(state.last_confirmed_s, self.config.track_cooldown_s)
                && cooled(self.last_confirmed_s, self.config.global_cooldown_s)
            {
                state.last_confirmed_s = Some(time_s);
                self.last_confirmed_s = Some(time_s);
                out.push(ConfirmedFall { track_id: id, time_s, fallen_since_s: since, fallen_frames, judged_frames: state.window.len() });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type Seen<'a> = &'a [(u64, Option<bool>)];

    fn feed(c: &mut FallConfirmer, frames: &[(f64, Seen<'_>)]) -> Vec<ConfirmedFall> {
        frames.iter().flat_map(|(t, seen)| c.update(*t, seen)).collect()
    }

    #[test]
    fn a_fall_is_confirmed_after_the_minimum_time_and_once_per_cooldown() {
        let config = FallConfirmConfig { min_fallen_s: Some(1.0), track_cooldown_s: 5.0, global_cooldown_s: 0.0, k_of_m: None };
        let mut c = FallConfirmer::new(config).unwrap();
        let mut falls = Vec::new();
        for k in 0..=40 {
            let t = f64::from(k) * 0.25;
            falls.extend(c.update(t, &[(1, Some(t >= 2.0))]));
        }
        let times: Vec<f64> = falls.iter().map(|f| f.time_s).collect();
        assert_eq!(times, vec![3.0, 8.0], "1 s after the fall at 2 s, then again after the 5 s cooldown");
        assert_eq!(falls[0].fallen_since_s, 2.0);
    }

    #[test]
    fn an_upright_verdict_breaks_the_streak_and_an_unjudged_frame_does_not() {
        let config = FallConfirmConfig { min_fallen_s: Some(1.0), ..FallConfirmConfig::default() };
        let mut c = FallConfirmer::new(config).unwrap();
        let t = Some(true);
        let f = Some(false);
        assert!(feed(&mut c, &[(0.0, &[(1, t)]), (0.6, &[(1, f)]), (1.2, &[(1, t)]), (2.0, &[(1, t)])]).is_empty());
        let falls = feed(&mut c, &[(2.1, &[(1, None)]), (2.2, &[(1, t)])]);
        assert_eq!(falls.len(), 1);
        assert_eq!(falls[0].fallen_since_s, 1.2);
    }

    #[test]
    fn k_of_m_counts_the_last_frames_and_the_global_cooldown_merges_people() {
        let config = FallConfirmConfig { min_fallen_s: None, k_of_m: Some((3, 4)), track_cooldown_s: 100.0, global_cooldown_s: 10.0 };
        let mut c = FallConfirmer::new(config).unwrap();
        let (t, f) = (Some(true), Some(false));
        assert!(feed(&mut c, &[(0.0, &[(1, t), (2, t)]), (0.1, &[(1, f), (2, t)])]).is_empty());
        let falls = feed(&mut c, &[(0.2, &[(1, t), (2, t)])]);
        assert_eq!(falls.iter().map(|f| f.track_id).collect::<Vec<_>>(), vec![2], "track 2: 3 of 3; track 1 waits");
        assert!(feed(&mut c, &[(0.3, &[(1, t)])]).is_empty(), "track 1 has 3 of 4 but the global cooldown holds it");
        let later = feed(&mut c, &[(10.3, &[(1, t), (2, t)])]);
        assert_eq!(later.iter().map(|f| f.track_id).collect::<Vec<_>>(), vec![1], "track 2 is in its own cooldown");
        c.forget(1);
        assert!(!c.tracks.contains_key(&1));
    }

    #[test]
    fn bad_configurations_are_refused() {
        let d = FallConfirmConfig::default();
        assert!(FallConfirmConfig { min_fallen_s: None, k_of_m: None, ..d }.validate().is_err());
        assert!(FallConfirmConfig { k_of_m: Some((3, 2)), ..d }.validate().is_err());
        assert!(FallConfirmConfig { k_of_m: Some((0, 2)), ..d }.validate().is_err());
        assert!(FallConfirmConfig { min_fallen_s: Some(f64::NAN), ..d }.validate().is_err());
        assert!(FallConfirmConfig { global_cooldown_s: -1.0, ..d }.validate().is_err());
        assert!(d.validate().is_ok());
    }
}
