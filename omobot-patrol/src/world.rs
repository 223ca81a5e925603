//! Simulated worlds: the true map (which may differ from the robot's: a blocked doorway), the
//! people in it, and the built-in home that `omobot patrol` runs without arguments.

use crate::landmarks::{BatteryThresholds, Landmarks, PersonSpec, PersonState, QuatPose};
use crate::map::{Cell, OccupancyGrid};

/// Radius of an upright person's LiDAR/collision circle, metres.
pub const UPRIGHT_RADIUS_M: f64 = 0.22;
/// Radius of the circles along a fallen person, metres.
pub const FALLEN_RADIUS_M: f64 = 0.18;

/// A world to simulate.
#[derive(Debug, Clone)]
pub struct World {
    /// The map the robot is given.
    pub map: OccupancyGrid,
    /// The real layout (the map plus anything the map does not show).
    pub truth: OccupancyGrid,
    /// Landmarks, dock, order, thresholds.
    pub landmarks: Landmarks,
    /// People.
    pub people: Vec<PersonSpec>,
}

impl PersonSpec {
    /// Circles (x, y, r) that make up the person's body on the floor plan: one for an upright
    /// person, five along a 1.6 m body for a fallen one (lying along x).
    pub fn circles(&self) -> Vec<(f64, f64, f64)> {
        match self.state {
            PersonState::Upright => vec![(self.x, self.y, UPRIGHT_RADIUS_M)],
            PersonState::Fallen => (0..5).map(|k| (self.x - 0.7 + 0.35 * f64::from(k), self.y, FALLEN_RADIUS_M)).collect(),
        }
    }
}

impl World {
    /// A world whose true layout is its map.
    pub fn new(map: OccupancyGrid, landmarks: Landmarks, people: Vec<PersonSpec>) -> Self {
        Self { truth: map.clone(), map, landmarks, people }
    }

    /// The built-in home: 8 m × 6 m, a living room, a kitchen and a bedroom joined by 1 m doors,
    /// a table and a bed, a dock by the living room wall, three landmarks and one upright person
    /// in the kitchen.
    pub fn builtin_home() -> Self {
        let mut g = OccupancyGrid::new(180, 140, 0.05, (-0.5, -0.5));
        g.fill_rect(-0.5, -0.5, 8.5, 6.5, Cell::Unknown);
        g.fill_rect(0.0, 0.0, 8.0, 6.0, Cell::Free);
        let wall = |g: &mut OccupancyGrid, x0: f64, y0: f64, x1: f64, y1: f64| g.fill_rect(x0, y0, x1, y1, Cell::Occupied);
        wall(&mut g, -0.1, -0.1, 8.1, 0.0);
        wall(&mut g, -0.1, 6.0, 8.1, 6.1);
        wall(&mut g, -0.1, -0.1, 0.0, 6.1);
        wall(&mut g, 8.0, -0.1, 8.1, 6.1);
        // Living room | east rooms, door at y 2.0–3.0.
        wall(&mut g, 4.5, 0.0, 4.6, 2.0);
        wall(&mut g, 4.5, 3.0, 4.6, 6.0);
        // Bedroom (south) | kitchen (north), door at x 6.0–7.0.
        wall(&mut g, 4.6, 3.0, 6.0, 3.1);
        wall(&mut g, 7.0, 3.0, 8.0, 3.1);
        // Furniture.
        wall(&mut g, 1.5, 4.0, 2.6, 4.9); // table
        wall(&mut g, 6.6, 0.1, 7.9, 1.7); // bed
        wall(&mut g, 5.0, 5.4, 7.9, 5.9); // kitchen counter
        let q = |x: f64, y: f64, yaw: f64| QuatPose { x, y, qz: (yaw / 2.0).sin(), qw: (yaw / 2.0).cos() };
        let landmarks = Landmarks {
            landmarks: [
                ("living".to_string(), q(2.5, 2.5, 0.0)),
                ("bedroom".to_string(), q(5.6, 1.6, 0.0)),
                ("kitchen".to_string(), q(6.0, 4.3, 0.0)),
            ]
            .into_iter()
            .collect(),
            home: Some(q(0.8, 0.8, 0.0)),
            dock: Some(q(0.6, 0.6, std::f64::consts::PI)),
            patrol_order: vec!["living".into(), "bedroom".into(), "kitchen".into()],
            battery: Some(BatteryThresholds::default()),
        };
        let people = vec![PersonSpec { name: "resident".into(), x: 7.3, y: 4.4, state: PersonState::Upright }];
        Self::new(g, landmarks, people)
    }

    /// Blocks a rectangle in the true layout only (the robot's map still shows it free).
    pub fn block(&mut self, x0_m: f64, y0_m: f64, x1_m: f64, y1_m: f64) {
        self.truth.fill_rect(x0_m, y0_m, x1_m, y1_m, Cell::Occupied);
    }
}
