//! The robot's footprint as ROS costmap_2d and Nav2 describe it: a polygon in the robot frame
//! (x forward, y left, metres), here the Omobot robot's 0.30 m × 0.30 m square of its move_base
//! parameters (`nav_param/costmap_common_params.yaml`, `footprint`). Its inscribed radius (the
//! largest circle about the centre inside it) and circumscribed radius (the smallest circle about
//! the centre holding it) split obstacles as costmap_2d does: nearer than the inscribed radius an
//! obstacle is a collision at every yaw, beyond the circumscribed radius it is none, and in
//! between the polygon at the actual yaw decides. Obstacles are the obstacle cells' centres of a
//! [`Costmap`] (its distance field is 0 on them; a centre outside the grid is a collision).

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use crate::costmap::Costmap;

/// Most vertices a footprint may have (costmap_2d footprints have a handful).
pub const MAX_FOOTPRINT_VERTICES: usize = 16;

/// Side of the Omobot robot's square footprint, metres (its move_base `footprint`).
pub const OMOBOT_FOOTPRINT_SIDE_M: f64 = 0.30;

/// Why a footprint is refused.
#[derive(Debug, thiserror::Error)]
pub enum FootprintError {
    /// Fewer than 3 or more than [`MAX_FOOTPRINT_VERTICES`] vertices.
    #[error("a footprint needs 3 to {MAX_FOOTPRINT_VERTICES} vertices, got {0}")]
    VertexCount(usize),
    /// A vertex coordinate is NaN or infinite.
    #[error("footprint vertex {0} is not finite")]
    NotFinite(usize),
    /// The robot's centre (0, 0) is not strictly inside the polygon (or the polygon is degenerate).
    #[error("the footprint does not hold the robot's centre (0, 0) strictly inside")]
    CentreOutside,
    /// The costmap parameters are not YAML.
    #[error("costmap parameters are not valid YAML")]
    Yaml(#[source] serde_norway::Error),
    /// The costmap parameters have no `footprint` key.
    #[error("the costmap parameters have no `footprint`")]
    Missing,
    /// `footprint` is not a list of `[x, y]` points (nor a string holding one).
    #[error("`footprint` is not a list of [x, y] points")]
    Malformed,
}

/// A robot footprint: a simple polygon in the robot frame, holding the centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    vertices: [(f64, f64); MAX_FOOTPRINT_VERTICES],
    len: usize,
    inscribed_m: f64,
    circumscribed_m: f64,
}

/// Distance from `p` to the segment `a`–`b`.
fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 { (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
}

impl Footprint {
    /// A footprint from its vertices in order (either winding), robot frame, metres.
    pub fn new(vertices: &[(f64, f64)]) -> Result<Self, FootprintError> {
        if !(3..=MAX_FOOTPRINT_VERTICES).contains(&vertices.len()) {
            return Err(FootprintError::VertexCount(vertices.len()));
        }
        if let Some(k) = vertices.iter().position(|v| !(v.0.is_finite() && v.1.is_finite())) {
            return Err(FootprintError::NotFinite(k));
        }
        let f = Self::with_radii(vertices);
        if !(f.inscribed_m > 1e-9 && f.contains((0.0, 0.0))) {
            return Err(FootprintError::CentreOutside);
        }
        Ok(f)
    }

    /// The polygon of `vertices` (3 to [`MAX_FOOTPRINT_VERTICES`], finite) with its radii.
    fn with_radii(vertices: &[(f64, f64)]) -> Self {
        let len = vertices.len().min(MAX_FOOTPRINT_VERTICES);
        let mut stored = [(0.0, 0.0); MAX_FOOTPRINT_VERTICES];
        stored[..len].copy_from_slice(&vertices[..len]);
        let mut f = Self { vertices: stored, len, inscribed_m: 0.0, circumscribed_m: 0.0 };
        // costmap_2d's calculateMinAndMaxDistances: nearest edge and farthest vertex.
        f.inscribed_m = f.edges().map(|(a, b)| segment_distance((0.0, 0.0), a, b)).fold(f64::INFINITY, f64::min);
        f.circumscribed_m = f.vertices().iter().map(|v| v.0.hypot(v.1)).fold(0.0, f64::max);
        f
    }

    /// A rectangle centred on the robot: `length_m` along x, `width_m` along y.
    pub fn rectangle(length_m: f64, width_m: f64) -> Result<Self, FootprintError> {
        let (hx, hy) = (length_m / 2.0, width_m / 2.0);
        Self::new(&[(-hx, -hy), (-hx, hy), (hx, hy), (hx, -hy)])
    }

    /// The Omobot robot's footprint: the 0.30 m square of its move_base parameters,
    /// `[[-0.15, -0.15], [-0.15, 0.15], [0.15, 0.15], [0.15, -0.15]]`.
    pub fn omobot() -> Self {
        let h = OMOBOT_FOOTPRINT_SIDE_M / 2.0;
        Self::with_radii(&[(-h, -h), (-h, h), (h, h), (h, -h)])
    }

    /// The `footprint` of a costmap_2d parameter file (`costmap_common_params.yaml`): a list of
    /// `[x, y]` points, or a string holding one (both forms are ROS's).
    pub fn from_costmap_yaml(text: &str) -> Result<Self, FootprintError> {
        let doc: serde_norway::Value = serde_norway::from_str(text).map_err(FootprintError::Yaml)?;
        let value = doc.get("footprint").ok_or(FootprintError::Missing)?;
        let points: Vec<Vec<f64>> = match value {
            serde_norway::Value::String(s) => serde_json::from_str(s).map_err(|_| FootprintError::Malformed)?,
            v => serde_norway::from_value(v.clone()).map_err(|_| FootprintError::Malformed)?,
        };
        let vertices: Vec<(f64, f64)> = points
            .iter()
            .map(|p| if p.len() == 2 { Ok((p[0], p[1])) } else { Err(FootprintError::Malformed) })
            .collect::<Result<_, _>>()?;
        Self::new(&vertices)
    }

    /// The vertices, robot frame, metres.
    pub fn vertices(&self) -> &[(f64, f64)] {
        &self.vertices[..self.len]
    }

    fn edges(&self) -> impl Iterator<Item = ((f64, f64), (f64, f64))> + '_ {
        let v = self.vertices();
        (0..v.len()).map(move |k| (v[k], v[(k + 1) % v.len()]))
    }

    /// Radius of the largest circle about the centre inside the footprint, metres.
    pub fn inscribed_radius_m(&self) -> f64 {
        self.inscribed_m
    }

    /// Radius of the smallest circle about the centre holding the footprint (what turning in
    /// place sweeps), metres.
    pub fn circumscribed_radius_m(&self) -> f64 {
        self.circumscribed_m
    }

    /// Whether a robot-frame point is inside the polygon (crossing number; the boundary may go
    /// either way).
    pub fn contains(&self, p: (f64, f64)) -> bool {
        let mut inside = false;
        for (a, b) in self.edges() {
            if (a.1 > p.1) != (b.1 > p.1) && p.0 < a.0 + (p.1 - a.1) / (b.1 - a.1) * (b.0 - a.0) {
                inside = !inside;
            }
        }
        inside
    }

    /// Signed distance of a robot-frame point to the footprint's boundary: positive outside,
    /// negative inside, metres.
    pub fn signed_distance_m(&self, p: (f64, f64)) -> f64 {
        let d = self.edges().map(|(a, b)| segment_distance(p, a, b)).fold(f64::INFINITY, f64::min);
        if self.contains(p) { -d } else { d }
    }

    /// The smallest turn that maps the footprint onto itself: π/2 for a square, π for a
    /// rectangle, 2π otherwise (so yaws need sampling over this period only), radians.
    pub fn symmetry_period_rad(&self) -> f64 {
        let maps_onto_itself = |angle: f64| {
            let (s, c) = angle.sin_cos();
            self.vertices().iter().all(|v| {
                let r = (c * v.0 - s * v.1, s * v.0 + c * v.1);
                self.vertices().iter().any(|w| (w.0 - r.0).hypot(w.1 - r.1) < 1e-9)
            })
        };
        if maps_onto_itself(FRAC_PI_2) {
            FRAC_PI_2
        } else if maps_onto_itself(PI) {
            PI
        } else {
            TAU
        }
    }

    /// Yaws that cover every orientation of the footprint: `0, step, 2·step, …` below its
    /// symmetry period (at least one), radians.
    pub fn yaw_samples_rad(&self, step_rad: f64) -> Vec<f64> {
        let period = self.symmetry_period_rad();
        let n = if step_rad > 0.0 { (period / step_rad).round().max(1.0) as usize } else { 1 };
        (0..n).map(|k| k as f64 * period / n as f64).collect()
    }

    /// The vertices at a pose (`T_map_robot` = x, y, yaw), map frame.
    pub fn at_pose(&self, x_m: f64, y_m: f64, yaw_rad: f64) -> Vec<(f64, f64)> {
        let (s, c) = yaw_rad.sin_cos();
        self.vertices().iter().map(|v| (x_m + c * v.0 - s * v.1, y_m + s * v.0 + c * v.1)).collect()
    }

    /// Signed distance from the footprint at a pose to a map-frame point, metres.
    pub fn signed_distance_at_pose_m(&self, x_m: f64, y_m: f64, yaw_rad: f64, point: (f64, f64)) -> f64 {
        let (s, c) = yaw_rad.sin_cos();
        let (dx, dy) = (point.0 - x_m, point.1 - y_m);
        self.signed_distance_m((c * dx + s * dy, -s * dx + c * dy))
    }

    /// Whether the footprint at a pose comes nearer than `margin_m` to an obstacle cell of
    /// `field` (touching or overlapping it when `margin_m` is 0). Nearer than the inscribed radius
    /// (+ margin) an obstacle collides at every yaw and beyond the circumscribed radius (+ margin)
    /// none does, both read off the distance field; in between the polygon at `yaw_rad` decides.
    pub fn collides(&self, field: &Costmap, x_m: f64, y_m: f64, yaw_rad: f64, margin_m: f64) -> bool {
        let (d, off) = field.distance_near(x_m, y_m);
        if d - off >= self.circumscribed_m + margin_m {
            return false;
        }
        if d + off < self.inscribed_m + margin_m {
            return true;
        }
        let (s, c) = yaw_rad.sin_cos();
        field.obstacles_near(x_m, y_m, self.circumscribed_m + margin_m).any(|(ox, oy)| {
            let (dx, dy) = (ox - x_m, oy - y_m);
            self.signed_distance_m((c * dx + s * dy, -s * dx + c * dy)) < margin_m
        })
    }

    /// Whether the footprint can turn a full circle in place at a point without coming nearer
    /// than `margin_m` to an obstacle cell (nothing within the circumscribed radius + margin).
    pub fn can_turn_at(&self, field: &Costmap, x_m: f64, y_m: f64, margin_m: f64) -> bool {
        let (d, off) = field.distance_near(x_m, y_m);
        d - off >= self.circumscribed_m + margin_m
            || field
                .obstacles_near(x_m, y_m, self.circumscribed_m + margin_m)
                .all(|o| (o.0 - x_m).hypot(o.1 - y_m) >= self.circumscribed_m + margin_m)
    }
}

impl Default for Footprint {
    /// [`Footprint::omobot`].
    fn default() -> Self {
        Self::omobot()
    }
}

#[cfg(test)]
mod tests {
    use approx::assert_abs_diff_eq;

    use super::*;
    use crate::map::{Cell, OccupancyGrid};

    #[test]
    fn the_omobot_square_has_the_radii_of_costmap_2d() {
        let f = Footprint::omobot();
        assert_eq!(f.vertices().len(), 4);
        assert_abs_diff_eq!(f.inscribed_radius_m(), 0.15, epsilon = 1e-12);
        assert_abs_diff_eq!(f.circumscribed_radius_m(), 0.15 * 2f64.sqrt(), epsilon = 1e-12);
        // The same as building it from its vertices.
        let built = Footprint::rectangle(0.30, 0.30).unwrap();
        assert_abs_diff_eq!(built.inscribed_radius_m(), f.inscribed_radius_m(), epsilon = 1e-12);
        assert_abs_diff_eq!(built.circumscribed_radius_m(), f.circumscribed_radius_m(), epsilon = 1e-12);
        assert_abs_diff_eq!(f.symmetry_period_rad(), FRAC_PI_2, epsilon = 1e-12);
        assert_abs_diff_eq!(Footprint::rectangle(0.4, 0.3).unwrap().symmetry_period_rad(), PI, epsilon = 1e-12);
        let wedge = Footprint::new(&[(-0.1, -0.1), (0.3, 0.0), (-0.1, 0.1)]).unwrap();
        assert_abs_diff_eq!(wedge.symmetry_period_rad(), TAU, epsilon = 1e-12);
        assert_eq!(f.yaw_samples_rad(15f64.to_radians()).len(), 6);
        assert_eq!(wedge.yaw_samples_rad(15f64.to_radians()).len(), 24);
    }

    #[test]
    fn signed_distances_and_corners_follow_the_yaw() {
        let f = Footprint::omobot();
        assert_abs_diff_eq!(f.signed_distance_m((0.0, 0.0)), -0.15, epsilon = 1e-12);
        assert_abs_diff_eq!(f.signed_distance_m((0.25, 0.0)), 0.10, epsilon = 1e-12);
        assert_abs_diff_eq!(f.signed_distance_m((0.18, 0.19)), 0.03f64.hypot(0.04), epsilon = 1e-12);
        // A point 0.19 m ahead: outside the square at yaw 0, inside it at 45° (the corner points at it).
        assert!(f.signed_distance_at_pose_m(1.0, 1.0, 0.0, (1.19, 1.0)) > 0.0);
        assert!(f.signed_distance_at_pose_m(1.0, 1.0, PI / 4.0, (1.19, 1.0)) < 0.0);
        let corners = f.at_pose(1.0, 2.0, PI / 4.0);
        assert!(corners.iter().any(|c| (c.0 - 1.0).abs() < 1e-12 && (c.1 - (2.0 + 0.15 * 2f64.sqrt())).abs() < 1e-12), "{corners:?}");
    }

    #[test]
    fn bad_footprints_are_refused() {
        assert!(matches!(Footprint::new(&[(0.0, 0.0), (1.0, 0.0)]), Err(FootprintError::VertexCount(2))));
        assert!(matches!(Footprint::new(&[(f64::NAN, 0.0), (1.0, 0.0), (0.0, 1.0)]), Err(FootprintError::NotFinite(0))));
        assert!(matches!(Footprint::new(&[(0.1, 0.1), (0.3, 0.1), (0.3, 0.3)]), Err(FootprintError::CentreOutside)));
        assert!(matches!(Footprint::from_costmap_yaml("robot_radius: 0.2\n"), Err(FootprintError::Missing)));
        assert!(matches!(Footprint::from_costmap_yaml("footprint: [[1, 2, 3]]\n"), Err(FootprintError::Malformed)));
        assert!(matches!(Footprint::from_costmap_yaml("footprint: [\n"), Err(FootprintError::Yaml(_))));
    }

    #[test]
    fn reads_the_move_base_footprint_in_both_ros_forms() {
        let list = Footprint::from_costmap_yaml("footprint: [[-0.15, -0.15], [-0.15, 0.15], [0.15, 0.15], [0.15, -0.15]]\n").unwrap();
        assert_eq!(list, Footprint::omobot());
        let string = Footprint::from_costmap_yaml("footprint: \"[[-0.15, -0.15], [-0.15, 0.15], [0.15, 0.15], [0.15, -0.15]]\"\n").unwrap();
        assert_eq!(string, Footprint::omobot());
    }

    #[test]
    fn collisions_depend_on_the_yaw_between_the_radii() {
        // One obstacle cell whose centre is at (1.025, 1.025).
        let mut g = OccupancyGrid::new(40, 40, 0.05, (0.0, 0.0));
        g.set(20, 20, Cell::Occupied);
        let c = Costmap::new(&g, 0.0, 0.0, 0.0);
        let f = Footprint::omobot();
        // 0.18 m to its left: between the radii; the square's side clears it at yaw 0 and its
        // corner reaches it at 45°.
        let (x, y) = (1.025 - 0.18, 1.025);
        assert!(!f.collides(&c, x, y, 0.0, 0.0));
        assert!(f.collides(&c, x, y, PI / 4.0, 0.0));
        // A margin grows the square: 0.18 − 0.15 = 0.03 of room.
        assert!(!f.collides(&c, x, y, 0.0, 0.02));
        assert!(f.collides(&c, x, y, 0.0, 0.04));
        // Inside the inscribed radius at any yaw; beyond the circumscribed one at none.
        assert!((0..8).all(|k| f.collides(&c, 1.025 - 0.12, y, k as f64 * 0.4, 0.0)));
        assert!((0..8).all(|k| !f.collides(&c, 1.025 - 0.25, y, k as f64 * 0.4, 0.0)));
        assert!(!f.can_turn_at(&c, x, y, 0.0));
        assert!(f.can_turn_at(&c, 1.025 - 0.25, y, 0.0));
        // A centre outside the grid collides.
        assert!(f.collides(&c, -0.1, 1.0, 0.0, 0.0));
    }
}
