//! Person tracking across frames: ByteTrack-style two-stage association of person boxes by IoU
//! (confident detections first against every live track, then the weak ones against the tracks
//! still unmatched), each box predicted one frame ahead by its track's velocity. A track keeps
//! its id through up to [`TrackerConfig::max_missed_frames`] frames without a match; the number
//! of tracks is bounded by [`TrackerConfig::max_tracks`].

use omobot_core::{BoxXyxy, greedy_matches};

use crate::error::VisionError;

/// The most tracks a [`Tracker`] may be configured to keep.
pub const MAX_TRACKS: usize = 256;

/// How detections are associated with tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// Detections scoring at least this are matched first and may start tracks.
    pub high_score: f32,
    /// Detections scoring below this are ignored; between it and `high_score` they only extend
    /// tracks (the second stage).
    pub low_score: f32,
    /// Least IoU of a match between a track's predicted box and a confident detection.
    pub match_iou: f32,
    /// Least IoU of a match in the second (weak detection) stage.
    pub low_match_iou: f32,
    /// A track unmatched for more frames than this is dropped (its id is never reused).
    pub max_missed_frames: u32,
    /// Most tracks kept at once; a new person beyond it is not tracked until one is dropped.
    pub max_tracks: usize,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self { high_score: 0.5, low_score: 0.1, match_iou: 0.3, low_match_iou: 0.5, max_missed_frames: 15, max_tracks: 32 }
    }
}

impl TrackerConfig {
    /// Checks the thresholds are in [0, 1], ordered, and the track bound is 1..=[`MAX_TRACKS`].
    pub fn validate(&self) -> Result<(), VisionError> {
        let unit = |v: f32| (0.0..=1.0).contains(&v);
        if !(unit(self.high_score) && unit(self.low_score) && unit(self.match_iou) && unit(self.low_match_iou)) {
            return Err(VisionError::InvalidParameter("tracker scores and IoUs must be in [0, 1]".into()));
        }
        if self.low_score > self.high_score {
            return Err(VisionError::InvalidParameter("tracker low_score must not exceed high_score".into()));
        }
        if self.max_tracks == 0 || self.max_tracks > MAX_TRACKS {
            return Err(VisionError::InvalidParameter(format!("tracker max_tracks must be 1..={MAX_TRACKS}")));
        }
        Ok(())
    }
}

/// One tracked person.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Id, unique for the tracker's life (starting at 1).
    pub id: u64,
    /// Last matched box, pixels.
    pub bbox: BoxXyxy,
    /// Velocity of the box's corners, pixels per frame (smoothed).
    pub velocity: [f32; 4],
    /// Score of the last matched detection.
    pub score: f32,
    /// Frames matched since the track started.
    pub hits: u64,
    /// Frames since the last match (0 when matched in the latest frame).
    pub missed: u32,
}

impl Track {
    /// The box expected in the next frame: the last box moved by the velocity for every frame
    /// since the match.
    pub fn predicted(&self) -> BoxXyxy {
        let k = (self.missed + 1) as f32;
        let [a, b, c, d] = self.bbox.to_array();
        let v = self.velocity;
        BoxXyxy { x1: a + k * v[0], y1: b + k * v[1], x2: c + k * v[2], y2: d + k * v[3] }
    }
}

/// What one [`Tracker::update`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrackUpdate {
    /// Track id of each detection (same order as the detections; `None` when not tracked).
    pub assigned: Vec<Option<u64>>,
    /// Ids of the tracks started by this update.
    pub started: Vec<u64>,
    /// Ids of the tracks dropped by this update (missed too long).
    pub dropped: Vec<u64>,
}

/// Associates person boxes across frames.
#[derive(Debug, Clone)]
pub struct Tracker {
    config: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u64,
}

/// Greedy association by IoU, best pair first: `(track index, detection index)` pairs.
fn associate(tracks: &[Track], free_tracks: &[usize], boxes: &[(usize, BoxXyxy)], min_iou: f32) -> Vec<(usize, usize)> {
    let mut pairs: Vec<(f32, usize, usize)> = Vec::new();
    for &t in free_tracks {
        let predicted = tracks[t].predicted();
        for &(d, b) in boxes {
            let iou = predicted.iou(&b).max(tracks[t].bbox.iou(&b));
            if iou >= min_iou && iou > 0.0 {
                pairs.push((iou, t, d));
            }
        }
    }
    greedy_matches(pairs)
}

impl Tracker {
    /// A tracker without tracks; `config` is checked.
    pub fn new(config: TrackerConfig) -> Result<Self, VisionError> {
        config.validate()?;
        Ok(Self { config, tracks: Vec::new(), next_id: 1 })
    }

    /// The live tracks (matched in the latest frame or missed for at most `max_missed_frames`).
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The tracks matched in the latest frame.
    pub fn matched(&self) -> impl Iterator<Item = &Track> {
        self.tracks.iter().filter(|t| t.missed == 0)
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// Associates one frame's detections `(box, score)` with the tracks.
    pub fn update(&mut self, detections: &[(BoxXyxy, f32)]) -> TrackUpdate {
        let c = self.config;
        let mut assigned = vec![None; detections.len()];
        let valid = |b: &BoxXyxy| b.area().is_finite() && b.area() > 0.0;
        let high: Vec<(usize, BoxXyxy)> =
            detections.iter().enumerate().filter(|(_, (b, s))| *s >= c.high_score && valid(b)).map(|(i, (b, _))| (i, *b)).collect();
        let low: Vec<(usize, BoxXyxy)> = detections
            .iter()
            .enumerate()
            .filter(|(_, (b, s))| *s >= c.low_score && *s < c.high_score && valid(b))
            .map(|(i, (b, _))| (i, *b))
            .collect();
        let all: Vec<usize> = (0..self.tracks.len()).collect();
        let mut matches = associate(&self.tracks, &all, &high, c.match_iou);
        let free: Vec<usize> = all.iter().copied().filter(|t| !matches.iter().any(|m| m.0 == *t)).collect();
        matches.extend(associate(&self.tracks, &free, &low, c.low_match_iou));
        for &(t, d) in &matches {
            let (b, score) = detections[d];
            let track = &mut self.tracks[t];
            let frames = (track.missed + 1) as f32;
            let (old, new) = (track.bbox.to_array(), b.to_array());
            for k in 0..4 {
                track.velocity[k] = 0.5 * track.velocity[k] + 0.5 * (new[k] - old[k]) / frames;
            }
            track.bbox = b;
            track.score = score;
            track.hits += 1;
            track.missed = 0;
            assigned[d] = Some(track.id);
        }
        for (t, track) in self.tracks.iter_mut().enumerate() {
            if !matches.iter().any(|m| m.0 == t) {
                track.missed = track.missed.saturating_add(1);
            }
        }
        let mut dropped = Vec::new();
        self.tracks.retain(|t| {
            let keep = t.missed <= c.max_missed_frames;
            if !keep {
                dropped.push(t.id);
            }
            keep
        });
        let mut started = Vec::new();
        for &(d, b) in &high {
            if assigned[d].is_some() || self.tracks.len() >= c.max_tracks {
                continue;
            }
            let id = self.next_id;
            self.next_id += 1;
            self.tracks.push(Track { id, bbox: b, velocity: [0.0; 4], score: detections[d].1, hits: 1, missed: 0 });
            assigned[d] = Some(id);
            started.push(id);
        }
        TrackUpdate { assigned, started, dropped }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(x1: f32, y1: f32, x2: f32, y2: f32) -> BoxXyxy {
        BoxXyxy { x1, y1, x2, y2 }
    }

    #[test]
    fn a_moving_person_keeps_one_id_and_a_second_gets_another() {
        let mut t = Tracker::new(TrackerConfig::default()).unwrap();
        let mut ids = Vec::new();
        for k in 0..10 {
            let x = 10.0 * k as f32;
            let u = t.update(&[(b(x, 0.0, x + 50.0, 150.0), 0.9), (b(400.0, 0.0, 450.0, 150.0), 0.8)]);
            ids.push((u.assigned[0].unwrap(), u.assigned[1].unwrap()));
        }
        assert!(ids.iter().all(|&p| p == (1, 2)), "{ids:?}");
        assert_eq!(t.tracks().len(), 2);
        assert!(t.tracks()[0].velocity[0] > 5.0, "the velocity follows the motion");
    }

    #[test]
    fn ids_survive_a_short_miss_and_not_a_long_one() {
        let config = TrackerConfig { max_missed_frames: 3, ..TrackerConfig::default() };
        let mut t = Tracker::new(config).unwrap();
        let person = [(b(0.0, 0.0, 50.0, 150.0), 0.9)];
        assert_eq!(t.update(&person).started, vec![1]);
        for _ in 0..3 {
            assert!(t.update(&[]).dropped.is_empty());
        }
        assert_eq!(t.update(&person).assigned, vec![Some(1)], "back within 3 missed frames: same id");
        for _ in 0..4 {
            t.update(&[]);
        }
        assert!(t.tracks().is_empty(), "dropped after 4 missed frames");
        assert_eq!(t.update(&person).assigned, vec![Some(2)], "a new id, never the old one");
    }

    #[test]
    fn weak_detections_extend_tracks_but_never_start_them() {
        let mut t = Tracker::new(TrackerConfig::default()).unwrap();
        assert_eq!(t.update(&[(b(0.0, 0.0, 50.0, 150.0), 0.3)]).assigned, vec![None]);
        t.update(&[(b(0.0, 0.0, 50.0, 150.0), 0.9)]);
        let u = t.update(&[(b(2.0, 0.0, 52.0, 150.0), 0.3), (b(300.0, 0.0, 350.0, 150.0), 0.3)]);
        assert_eq!(u.assigned, vec![Some(1), None]);
        assert_eq!(t.update(&[(b(0.0, 0.0, 50.0, 150.0), 0.05)]).assigned, vec![None], "below low_score: ignored");
    }

    #[test]
    fn the_best_overlap_wins_and_tracks_are_bounded() {
        let config = TrackerConfig { max_tracks: 2, ..TrackerConfig::default() };
        let mut t = Tracker::new(config).unwrap();
        t.update(&[(b(0.0, 0.0, 100.0, 100.0), 0.9)]);
        let u = t.update(&[(b(40.0, 0.0, 140.0, 100.0), 0.9), (b(5.0, 0.0, 105.0, 100.0), 0.9)]);
        assert_eq!(u.assigned, vec![Some(2), Some(1)]);
        let u = t.update(&[(b(5.0, 0.0, 105.0, 100.0), 0.9), (b(40.0, 0.0, 140.0, 100.0), 0.9), (b(500.0, 0.0, 600.0, 100.0), 0.9)]);
        assert_eq!(u.assigned[2], None, "a third person is not tracked beyond max_tracks = 2");
        assert!(TrackerConfig { max_tracks: 0, ..config }.validate().is_err());
        assert!(TrackerConfig { low_score: 0.9, high_score: 0.5, ..config }.validate().is_err());
    }
}
