//! The dock as a physical object: the box on the floor that carries the charging contacts and
//! the board with the dock's marker, in the dock frame (origin at the docked robot's
//! `base_link`, x along the docked heading towards the board, y left). The simulator's LiDAR sees
//! it and the simulated body collides with it ([`crate::SimBackend::set_dock_body`]); the safety
//! stop's default dock region ([`crate::SafetyConfig::dock_ahead_m`]) is its centre.
//!
//! The box is axis-aligned in the dock frame: from `near_m` (the contacts' face, which the
//! LiDAR sees) to `far_m` (the board's back) ahead of the docked `base_link`, `width_m` wide,
//! centred on the docking axis. The camera looks over the contacts at the board's marker, so the
//! box does not hide the marker from it.

use omobot_drive::Pose2;

use crate::footprint::{Footprint, OMOBOT_FOOTPRINT_SIDE_M};

/// Why a dock body is refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DockBodyError {
    /// A length is not finite (or, for the width, not positive).
    #[error("dock body: `{field}` = {value} m must be {must}")]
    BadLength {
        /// The field.
        field: &'static str,
        /// Its value, metres.
        value: f64,
        /// What it must be.
        must: &'static str,
    },
    /// The far face is not beyond the near face.
    #[error("dock body: the far face ({far_m} m ahead) must be beyond the near face ({near_m} m ahead)")]
    Inverted {
        /// The near face, metres ahead of the docked `base_link`.
        near_m: f64,
        /// The far face, metres ahead of the docked `base_link`.
        far_m: f64,
    },
}

/// The dock's box in the dock frame (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockBody {
    near_m: f64,
    far_m: f64,
    width_m: f64,
}

/// `a`–`b` and `c`–`d` cross (proper intersection or touching).
fn segments_cross(a: (f64, f64), b: (f64, f64), c: (f64, f64), d: (f64, f64)) -> bool {
    let orient = |p: (f64, f64), q: (f64, f64), r: (f64, f64)| (q.0 - p.0) * (r.1 - p.1) - (q.1 - p.1) * (r.0 - p.0);
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

impl DockBody {
    /// A box from `near_m` to `far_m` ahead of the docked `base_link`, `width_m` wide.
    pub fn new(near_m: f64, far_m: f64, width_m: f64) -> Result<Self, DockBodyError> {
        for (field, value) in [("near_m", near_m), ("far_m", far_m)] {
            if !value.is_finite() {
                return Err(DockBodyError::BadLength { field, value, must: "finite" });
            }
        }
        if !(width_m.is_finite() && width_m > 0.0) {
            return Err(DockBodyError::BadLength { field: "width_m", value: width_m, must: "finite and positive" });
        }
        if far_m <= near_m {
            return Err(DockBodyError::Inverted { near_m, far_m });
        }
        Ok(Self { near_m, far_m, width_m })
    }

    /// The Omobot dock (our choice, as `omobot-dock`'s `DockMarker::default` is): the contacts
    /// 1 cm in front of the docked robot's 0.30 m square (0.16 m ahead of `base_link`), the board
    /// 2 cm thick with the marker on its face 0.358 m ahead (0.25 m in front of the docked
    /// camera), so the box ends 0.378 m ahead; 0.14 m wide, the marker's printed sheet. Sized
    /// for the footprint body: the 0.274 m disc of `footprint: None` reaches into it when docked.
    pub fn omobot() -> Self {
        Self { near_m: OMOBOT_FOOTPRINT_SIDE_M / 2.0 + 0.01, far_m: 0.358 + 0.02, width_m: 0.14 }
    }

    /// The near face (the contacts), metres ahead of the docked `base_link`.
    pub fn near_m(&self) -> f64 {
        self.near_m
    }

    /// The far face (the board's back), metres ahead of the docked `base_link`.
    pub fn far_m(&self) -> f64 {
        self.far_m
    }

    /// Width across the docking axis, metres.
    pub fn width_m(&self) -> f64 {
        self.width_m
    }

    /// The box's centre, metres ahead of the docked `base_link`.
    pub fn centre_ahead_m(&self) -> f64 {
        0.5 * (self.near_m + self.far_m)
    }

    /// Distance from the box's centre to its corners (every point of it is within), metres.
    pub fn half_diagonal_m(&self) -> f64 {
        (0.5 * (self.far_m - self.near_m)).hypot(0.5 * self.width_m)
    }

    fn holds(&self, q: (f64, f64)) -> bool {
        q.0 > self.near_m && q.0 < self.far_m && q.1.abs() < 0.5 * self.width_m
    }

    /// The box's corners on the map for a dock at `t_map_dock` (counter-clockwise), metres.
    pub fn corners_map_m(&self, t_map_dock: &Pose2) -> [(f64, f64); 4] {
        let h = 0.5 * self.width_m;
        [(self.near_m, -h), (self.far_m, -h), (self.far_m, h), (self.near_m, h)].map(|p| t_map_dock.to_world(p))
    }

    /// Distance along the ray from `origin_m` (map) at `angle_rad` (map) to the box of a dock at
    /// `t_map_dock` (0 from inside it), or `None` when the ray misses it; metres.
    pub fn ray_m(&self, t_map_dock: &Pose2, origin_m: (f64, f64), angle_rad: f64) -> Option<f64> {
        let o = t_map_dock.to_local(origin_m);
        let a = angle_rad - t_map_dock.theta_rad;
        let d = (a.cos(), a.sin());
        let h = 0.5 * self.width_m;
        let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
        for (lo, hi, o, d) in [(self.near_m, self.far_m, o.0, d.0), (-h, h, o.1, d.1)] {
            if d.abs() < 1e-12 {
                if o < lo || o > hi {
                    return None;
                }
            } else {
                let (ta, tb) = ((lo - o) / d, (hi - o) / d);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
            }
        }
        (t0 <= t1).then_some(t0)
    }

    /// Whether `footprint` at `t_map_robot` overlaps the box of a dock at `t_map_dock`.
    pub fn overlaps_footprint(&self, t_map_dock: &Pose2, footprint: &Footprint, t_map_robot: &Pose2) -> bool {
        let body = footprint.at_pose(t_map_robot.x_m, t_map_robot.y_m, t_map_robot.theta_rad);
        if body.iter().any(|&v| self.holds(t_map_dock.to_local(v))) {
            return true;
        }
        let corners = self.corners_map_m(t_map_dock);
        let (x, y, yaw) = (t_map_robot.x_m, t_map_robot.y_m, t_map_robot.theta_rad);
        if corners.iter().any(|&c| footprint.signed_distance_at_pose_m(x, y, yaw, c) < 0.0) {
            return true;
        }
        (0..body.len()).any(|i| {
            let (a, b) = (body[i], body[(i + 1) % body.len()]);
            (0..4).any(|k| segments_cross(a, b, corners[k], corners[(k + 1) % 4]))
        })
    }

    /// Whether the disc of `radius_m` about `centre_m` (map) overlaps the box of a dock at
    /// `t_map_dock`.
    pub fn overlaps_disc(&self, t_map_dock: &Pose2, centre_m: (f64, f64), radius_m: f64) -> bool {
        let q = t_map_dock.to_local(centre_m);
        let h = 0.5 * self.width_m;
        let (nx, ny) = (q.0.clamp(self.near_m, self.far_m), q.1.clamp(-h, h));
        (q.0 - nx).hypot(q.1 - ny) < radius_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PI: f64 = std::f64::consts::PI;

    #[test]
    fn the_omobot_dock_sits_in_front_of_the_docked_square() {
        let b = DockBody::omobot();
        assert!((b.near_m() - 0.16).abs() < 1e-12 && (b.far_m() - 0.378).abs() < 1e-12 && b.width_m() == 0.14);
        assert!((b.centre_ahead_m() - 0.269).abs() < 1e-12);
        assert!((b.half_diagonal_m() - 0.109f64.hypot(0.07)).abs() < 1e-12);
        // Docked, the square does not touch it; 2 cm further forward it does.
        let dock = Pose2::new(0.6, 0.6, PI);
        let f = Footprint::omobot();
        assert!(!b.overlaps_footprint(&dock, &f, &dock));
        assert!(b.overlaps_footprint(&dock, &f, &Pose2::new(0.58, 0.6, PI)));
        // Turned 1° on the dock, still clear; the disc of 0.274 m reaches into it.
        assert!(!b.overlaps_footprint(&dock, &f, &Pose2::new(0.6, 0.6, PI + 1f64.to_radians())));
        assert!(b.overlaps_disc(&dock, (0.6, 0.6), 0.274) && !b.overlaps_disc(&dock, (0.6, 0.6), 0.155));
    }

    #[test]
    fn rays_hit_its_faces_and_miss_beside_it() {
        let b = DockBody::omobot();
        let dock = Pose2::new(0.6, 0.6, PI);
        // From the docked LiDAR (0.108 m ahead: x 0.492) straight ahead (−x): the contacts, 0.052 m.
        let t = b.ray_m(&dock, (0.492, 0.6), PI).unwrap();
        assert!((t - 0.052).abs() < 1e-9, "{t}");
        // Away from it, or 0.1 m beside its axis, nothing.
        assert_eq!(b.ray_m(&dock, (0.492, 0.6), 0.0), None);
        assert_eq!(b.ray_m(&dock, (0.492, 0.7), PI), None);
        // From the side (+y): its left face at y 0.67.
        let t = b.ray_m(&dock, (0.3, 1.0), -PI / 2.0).unwrap();
        assert!((t - 0.33).abs() < 1e-9, "{t}");
        // From inside: 0.
        assert_eq!(b.ray_m(&dock, (0.3, 0.6), 1.0), Some(0.0));
        let corners = b.corners_map_m(&dock);
        assert!((corners[0].0 - 0.44).abs() < 1e-12 && (corners[0].1 - 0.67).abs() < 1e-12, "{corners:?}");
    }

    #[test]
    fn bad_boxes_are_refused() {
        assert_eq!(DockBody::new(0.2, 0.1, 0.1), Err(DockBodyError::Inverted { near_m: 0.2, far_m: 0.1 }));
        assert!(matches!(DockBody::new(f64::NAN, 0.1, 0.1), Err(DockBodyError::BadLength { field: "near_m", .. })));
        let e = DockBody::new(0.1, 0.2, 0.0).unwrap_err();
        assert_eq!(e.to_string(), "dock body: `width_m` = 0 m must be finite and positive");
        assert_eq!(DockBody::new(0.16, 0.378, 0.14), Ok(DockBody::omobot()));
    }
}
