//! Simulated worlds: the true map (which may differ from the robot's: a blocked doorway), the
//! people in it, and the built-in home that `omobot patrol` runs without arguments.

use crate::landmarks::{BatteryThresholds, LandmarkError, Landmarks, PersonSpec, PersonState, QuatPose};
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

    /// Checks that every person is on free floor of the true layout: the position given
    /// inside the map, in a free cell (not in a wall or furniture, not in unknown space). A fallen
    /// body's extent is not checked: the simulator lays every body along x, which the people file
    /// does not choose.
    ///
    /// ```
    /// use omobot_patrol::{PersonSpec, PersonState, World};
    /// let mut w = World::builtin_home();
    /// assert!(w.check_people().is_ok());
    /// w.people.push(PersonSpec { name: "ghost".into(), x: 50.0, y: 2.0, state: PersonState::Upright });
    /// assert!(w.check_people().unwrap_err().to_string().contains("outside the map"));
    /// ```
    pub fn check_people(&self) -> Result<(), LandmarkError> {
        let map = &self.truth;
        for p in &self.people {
            let misplaced = |reason: String| LandmarkError::PersonMisplaced { name: p.name.clone(), x_m: p.x, y_m: p.y, reason };
            let Some((i, j)) = map.cell_of(p.x, p.y) else {
                let (x0, y0, x1, y1) = map.bounds_m();
                return Err(misplaced(format!("outside the map (x {x0:.2}..{x1:.2} m, y {y0:.2}..{y1:.2} m)")));
            };
            match map.get(i, j) {
                Cell::Free => {}
                Cell::Occupied => return Err(misplaced("inside a wall or furniture (an occupied cell of the map)".into())),
                Cell::Unknown => return Err(misplaced("in unknown space (outside the mapped rooms)".into())),
            }
        }
        Ok(())
    }

    /// Blocks a rectangle in the true layout only (the robot's map still shows it free).
    pub fn block(&mut self, x0_m: f64, y0_m: f64, x1_m: f64, y1_m: f64) {
        self.truth.fill_rect(x0_m, y0_m, x1_m, y1_m, Cell::Occupied);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn person(x: f64, y: f64, state: PersonState) -> PersonSpec {
        PersonSpec { name: "p".into(), x, y, state }
    }

    #[test]
    fn people_outside_the_map_or_in_walls_are_refused() {
        // Regression (#13): people outside the map or inside walls were accepted and simulated.
        let mut w = World::builtin_home();
        assert!(w.check_people().is_ok(), "the built-in resident stands on free floor");
        // A fallen person beside a wall: the body the simulator lays along x may touch it.
        w.people = vec![person(4.2, 1.0, PersonState::Fallen)];
        assert!(w.check_people().is_ok());
        let cases = [
            (person(50.0, 2.0, PersonState::Upright), "outside the map (x -0.50..8.50 m, y -0.50..6.50 m)"),
            (person(4.55, 1.0, PersonState::Upright), "inside a wall"),
            (person(2.0, 4.5, PersonState::Upright), "inside a wall or furniture"),
            (person(-0.3, 2.0, PersonState::Upright), "in unknown space"),
            (person(4.55, 1.0, PersonState::Fallen), "inside a wall"),
        ];
        for (p, want) in cases {
            w.people = vec![p];
            let e = w.check_people().unwrap_err();
            assert!(matches!(e, LandmarkError::PersonMisplaced { .. }));
            assert!(e.to_string().starts_with("person p at (") && e.to_string().contains(want), "{e}");
        }
    }
}
