//! The planning costmap: the exact Euclidean distance from every cell to the nearest obstacle
//! (occupied or unknown cells; Felzenszwalb–Huttenlocher's two-pass transform). As in ROS
//! costmap_2d's inflation, cells nearer than the robot's radius (`lethal_m`, 0.274 m plus 1 mm)
//! are lethal; cells inside radius + clearance (`inflation_m`, 0.274 + 0.066 m) are allowed but
//! expensive, so paths keep the clearance wherever the room allows it and use the band only
//! through gaps that are narrower (the real room's chair legs); beyond the band a cost falls off
//! over `falloff_m`. The same distance field scores LiDAR scans for localisation.
//!
//! With a [`Footprint`] ([`Costmap::with_footprint`], the Omobot robot's default through
//! [`Costmap::from_config`]) the bands are costmap_2d's instead: a cell nearer than the inscribed
//! radius (+ padding) is lethal; one beyond the circumscribed radius (+ padding) is free; in
//! between, the polygon is checked at yaws every [`FOOTPRINT_YAW_STEP_RAD`] over the footprint's
//! symmetry period (a mecanum base holds any yaw), and the cell is traversable when one of them
//! fits. The clearance stays a soft cost: a cell where no yaw keeps the footprint `clearance_m`
//! from obstacles is in the costly band.

use crate::config::CostmapConfig;
use crate::footprint::Footprint;
use crate::map::{Cell, OccupancyGrid};

/// Cost of a cell in the clearance band, relative to the fall-off's 1.
pub const CLEARANCE_BAND_COST: f64 = 10.0;

/// Yaw step of the footprint checks of a cell, radians (15°: six yaws for a square).
pub const FOOTPRINT_YAW_STEP_RAD: f64 = 15.0 * std::f64::consts::PI / 180.0;

/// The footprint's bands: which sampled yaws fit each cell.
#[derive(Debug, Clone)]
struct FootprintLayer {
    footprint: Footprint,
    /// The sampled yaws, over the footprint's symmetry period, radians.
    yaws_rad: Vec<f64>,
    period_rad: f64,
    /// Hard margin around the polygon, metres.
    padding_m: f64,
    /// Soft clearance around the polygon, metres.
    clearance_m: f64,
    /// Per cell, bit k: the footprint at `yaws_rad[k]` keeps `padding_m` from obstacles.
    free: Vec<u32>,
    /// Per cell, bit k: … keeps `clearance_m`.
    clear: Vec<u32>,
}

/// Distances and the inflation rule.
#[derive(Debug, Clone)]
pub struct Costmap {
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Metres per cell.
    pub resolution_m: f64,
    /// Map-frame corner of cell (0, 0).
    pub origin_m: (f64, f64),
    /// Distance to the nearest obstacle cell's centre, metres, row-major from j = 0.
    pub distance_m: Vec<f64>,
    /// Cells nearer than this to an obstacle are lethal (robot radius).
    pub lethal_m: f64,
    /// Cells nearer than this are in the expensive clearance band (robot radius + clearance).
    pub inflation_m: f64,
    /// Beyond the lethal band, cost decays to 0 over this distance.
    pub falloff_m: f64,
    /// The footprint's bands, when planning with one.
    footprint: Option<FootprintLayer>,
}

/// 1-D squared distance transform of `f` (Felzenszwalb & Huttenlocher 2012); infinite entries
/// stand for "no obstacle".
fn dt_1d(f: &[f64], out: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    const BIG: f64 = 1e20;
    let val = |q: usize| if f[q].is_finite() { f[q] } else { BIG };
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f64; n + 1];
    let mut k = 0usize;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let cross = |q: usize, p: usize| ((val(q) + (q * q) as f64) - (val(p) + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
    for q in 1..n {
        let mut s = cross(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = cross(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate().take(n) {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let d = q as f64 - v[k] as f64;
        *o = d * d + val(v[k]);
    }
}

impl Costmap {
    /// Builds the costmap of a grid: lethal within `lethal_m`, clearance band to `inflation_m`.
    pub fn new(grid: &OccupancyGrid, lethal_m: f64, inflation_m: f64, falloff_m: f64) -> Self {
        let (w, h) = (grid.width, grid.height);
        let mut f: Vec<f64> = grid.cells.iter().map(|c| if *c == Cell::Free { f64::INFINITY } else { 0.0 }).collect();
        // Columns then rows.
        let mut col = vec![0.0; h];
        let mut out = vec![0.0; h.max(w)];
        for i in 0..w {
            for j in 0..h {
                col[j] = f[j * w + i];
            }
            dt_1d(&col, &mut out[..h]);
            for j in 0..h {
                f[j * w + i] = out[j];
            }
        }
        for j in 0..h {
            let row: Vec<f64> = f[j * w..(j + 1) * w].to_vec();
            dt_1d(&row, &mut out[..w]);
            f[j * w..(j + 1) * w].copy_from_slice(&out[..w]);
        }
        let distance_m = f.iter().map(|d2| d2.min(1e12).sqrt() * grid.resolution_m).collect();
        Self {
            width: w,
            height: h,
            resolution_m: grid.resolution_m,
            origin_m: grid.origin_m,
            distance_m,
            lethal_m,
            inflation_m: inflation_m.max(lethal_m),
            falloff_m,
            footprint: None,
        }
    }

    /// Builds the costmap of a grid for a footprint (costmap_2d's bands): a cell is traversable
    /// when the polygon at one of the sampled yaws keeps `padding_m` from every obstacle cell, and
    /// costly when none keeps `clearance_m`. `lethal_m` is then the inscribed radius + padding
    /// (lethal at every yaw) and `inflation_m` the circumscribed radius + clearance (clear at
    /// every yaw).
    pub fn with_footprint(grid: &OccupancyGrid, footprint: Footprint, padding_m: f64, clearance_m: f64, falloff_m: f64) -> Self {
        let padding_m = padding_m.max(0.0);
        let clearance_m = clearance_m.max(padding_m);
        let lethal_m = footprint.inscribed_radius_m() + padding_m;
        let inflation_m = footprint.circumscribed_radius_m() + clearance_m;
        let mut c = Self::new(grid, lethal_m, inflation_m, falloff_m);
        let yaws_rad = footprint.yaw_samples_rad(FOOTPRINT_YAW_STEP_RAD);
        let all = if yaws_rad.len() >= 32 { u32::MAX } else { (1u32 << yaws_rad.len()) - 1 };
        let (insc, circ) = (footprint.inscribed_radius_m(), footprint.circumscribed_radius_m());
        let trig: Vec<(f64, f64)> = yaws_rad.iter().map(|y| y.sin_cos()).collect();
        let mut free = vec![0u32; c.width * c.height];
        let mut clear = vec![0u32; c.width * c.height];
        let mut near = Vec::new();
        for j in 0..c.height {
            for i in 0..c.width {
                let k = j * c.width + i;
                let d = c.distance_m[k];
                if d < insc + padding_m {
                    continue;
                }
                if d >= circ + clearance_m {
                    (free[k], clear[k]) = (all, all);
                    continue;
                }
                let (x, y) = c.centre(i, j);
                near.clear();
                near.extend(c.obstacles_near(x, y, circ + clearance_m));
                for (bit, &(s, co)) in trig.iter().enumerate() {
                    let nearest = near
                        .iter()
                        .map(|o| {
                            let (dx, dy) = (o.0 - x, o.1 - y);
                            footprint.signed_distance_m((co * dx + s * dy, -s * dx + co * dy))
                        })
                        .fold(f64::INFINITY, f64::min);
                    if nearest >= padding_m {
                        free[k] |= 1 << bit;
                    }
                    if nearest >= clearance_m {
                        clear[k] |= 1 << bit;
                    }
                }
            }
        }
        let period_rad = footprint.symmetry_period_rad();
        c.footprint = Some(FootprintLayer { footprint, yaws_rad, period_rad, padding_m, clearance_m, free, clear });
        c
    }

    /// Builds the costmap a [`CostmapConfig`] asks for: with its footprint when it has one, else
    /// the disc bands.
    pub fn from_config(grid: &OccupancyGrid, config: &CostmapConfig) -> Self {
        match config.footprint {
            Some(f) => Self::with_footprint(grid, f, config.footprint_padding_m, config.clearance_m, config.falloff_m),
            None => Self::new(grid, config.lethal_m, config.inflation_m, config.falloff_m),
        }
    }

    /// The footprint planned with (`None`: the disc of `lethal_m`).
    pub fn footprint(&self) -> Option<&Footprint> {
        self.footprint.as_ref().map(|l| &l.footprint)
    }

    /// The hard margin kept around the footprint (0 for the disc), metres.
    pub fn footprint_padding_m(&self) -> f64 {
        self.footprint.as_ref().map_or(0.0, |l| l.padding_m)
    }

    /// The soft clearance around the footprint (`inflation_m − lethal_m` for the disc), metres.
    pub fn clearance_m(&self) -> f64 {
        self.footprint.as_ref().map_or(self.inflation_m - self.lethal_m, |l| l.clearance_m)
    }

    fn mask(&self, masks: &[u32], i: usize, j: usize) -> u32 {
        if i < self.width && j < self.height { masks[j * self.width + i] } else { 0 }
    }

    /// The index of the sampled yaw nearest to `yaw_rad` (modulo the symmetry period).
    fn yaw_bit(layer: &FootprintLayer, yaw_rad: f64) -> usize {
        let n = layer.yaws_rad.len();
        let t = yaw_rad.rem_euclid(layer.period_rad) / layer.period_rad * n as f64;
        (t.round() as usize) % n
    }

    /// Whether the sampled yaw nearest to `yaw_rad` fits a cell (for the disc: traversable).
    pub fn fits(&self, i: usize, j: usize, yaw_rad: f64) -> bool {
        match &self.footprint {
            Some(l) => self.mask(&l.free, i, j) & (1 << Self::yaw_bit(l, yaw_rad)) != 0,
            None => self.traversable(i, j),
        }
    }

    /// Whether the robot at a pose keeps `margin_m` from every obstacle: its footprint at that
    /// yaw, or the disc of `lethal_m` (then `margin_m` is added to it).
    pub fn pose_keeps(&self, x_m: f64, y_m: f64, yaw_rad: f64, margin_m: f64) -> bool {
        match &self.footprint {
            Some(l) => !l.footprint.collides(self, x_m, y_m, yaw_rad, margin_m),
            None => self.distance_at(x_m, y_m) >= self.lethal_m + margin_m,
        }
    }

    /// Whether the robot fits at a pose: [`Costmap::pose_keeps`] with the footprint's padding.
    pub fn pose_free(&self, x_m: f64, y_m: f64, yaw_rad: f64) -> bool {
        self.pose_keeps(x_m, y_m, yaw_rad, self.footprint_padding_m())
    }

    /// Whether the robot can turn a full circle at a point (for the disc: it is traversable).
    pub fn can_turn_at(&self, x_m: f64, y_m: f64) -> bool {
        match &self.footprint {
            Some(l) => l.footprint.can_turn_at(self, x_m, y_m, l.padding_m),
            None => self.distance_at(x_m, y_m) >= self.lethal_m,
        }
    }

    /// Map-frame centre of cell (i, j).
    pub fn centre(&self, i: usize, j: usize) -> (f64, f64) {
        (self.origin_m.0 + (i as f64 + 0.5) * self.resolution_m, self.origin_m.1 + (j as f64 + 0.5) * self.resolution_m)
    }

    /// The distance field at the cell holding a point and the point's distance from that cell's
    /// centre, metres (`(0, 0)` outside the grid): the point's distance to the nearest obstacle
    /// is within their sum and difference.
    pub fn distance_near(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        let i = ((x_m - self.origin_m.0) / self.resolution_m).floor();
        let j = ((y_m - self.origin_m.1) / self.resolution_m).floor();
        if i < 0.0 || j < 0.0 || i as usize >= self.width || j as usize >= self.height {
            return (0.0, 0.0);
        }
        let (i, j) = (i as usize, j as usize);
        let (cx, cy) = self.centre(i, j);
        (self.distance_at_cell(i, j), (x_m - cx).hypot(y_m - cy))
    }

    /// Centres of the obstacle cells (distance 0) within `radius_m` of a point, map frame (lazily,
    /// row by row: collision checks stop at the first hit without allocating).
    pub fn obstacles_near(&self, x_m: f64, y_m: f64, radius_m: f64) -> impl Iterator<Item = (f64, f64)> + '_ {
        let res = self.resolution_m;
        let lo = |v: f64, o: f64| ((v - radius_m - o) / res).floor().max(0.0) as usize;
        let hi = |v: f64, o: f64, n: usize| (((v + radius_m - o) / res).floor().max(-1.0) as i64 + 1).min(n as i64).max(0) as usize;
        let (i0, j0) = (lo(x_m, self.origin_m.0), lo(y_m, self.origin_m.1));
        let (i1, j1) = (hi(x_m, self.origin_m.0, self.width), hi(y_m, self.origin_m.1, self.height));
        (j0..j1)
            .flat_map(move |j| (i0..i1).map(move |i| (i, j)))
            .filter(|&(i, j)| self.distance_m[j * self.width + i] <= 0.0)
            .map(|(i, j)| self.centre(i, j))
            .filter(move |&(cx, cy)| (cx - x_m).hypot(cy - y_m) <= radius_m)
    }

    /// Distance to the nearest obstacle at a cell (0 outside the grid).
    pub fn distance_at_cell(&self, i: usize, j: usize) -> f64 {
        if i < self.width && j < self.height { self.distance_m[j * self.width + i] } else { 0.0 }
    }

    /// Distance to the nearest obstacle at a map-frame point (0 outside the grid).
    pub fn distance_at(&self, x_m: f64, y_m: f64) -> f64 {
        let i = ((x_m - self.origin_m.0) / self.resolution_m).floor();
        let j = ((y_m - self.origin_m.1) / self.resolution_m).floor();
        if i < 0.0 || j < 0.0 {
            return 0.0;
        }
        self.distance_at_cell(i as usize, j as usize)
    }

    /// Whether the robot's centre may be in this cell (with a footprint: at one of the sampled
    /// yaws).
    pub fn traversable(&self, i: usize, j: usize) -> bool {
        match &self.footprint {
            Some(l) => self.mask(&l.free, i, j) != 0,
            None => self.distance_at_cell(i, j) >= self.lethal_m,
        }
    }

    /// Extra cost of a traversable cell: [`CLEARANCE_BAND_COST`] inside the clearance band (with
    /// a footprint: where no sampled yaw keeps the clearance), then from 1 at the band's edge
    /// down to 0 at `falloff_m` beyond it.
    pub fn proximity_cost(&self, i: usize, j: usize) -> f64 {
        let d = self.distance_at_cell(i, j);
        let in_band = match &self.footprint {
            Some(l) => self.mask(&l.clear, i, j) == 0,
            None => d < self.inflation_m,
        };
        if in_band {
            return CLEARANCE_BAND_COST;
        }
        let beyond = d - self.inflation_m;
        if self.falloff_m <= 0.0 { 0.0 } else { (1.0 - beyond / self.falloff_m).clamp(0.0, 1.0) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_are_euclidean() {
        let mut g = OccupancyGrid::new(20, 10, 0.1, (0.0, 0.0));
        g.set(5, 5, Cell::Occupied);
        let c = Costmap::new(&g, 0.3, 0.35, 0.2);
        assert!((c.distance_at_cell(5, 5)).abs() < 1e-12);
        assert!((c.distance_at_cell(8, 9) - 0.5).abs() < 1e-9); // 3-4-5
        assert!(!c.traversable(6, 6));
        assert!(c.traversable(9, 5));
        assert!(c.proximity_cost(9, 5) > 0.0 && c.proximity_cost(15, 5) == 0.0);
        assert_eq!(c.proximity_cost(8, 5), CLEARANCE_BAND_COST);
    }

    #[test]
    fn unknown_cells_are_obstacles_and_empty_maps_are_far() {
        let mut g = OccupancyGrid::new(4, 4, 0.5, (0.0, 0.0));
        let c = Costmap::new(&g, 0.3, 0.3, 0.0);
        assert!(c.distance_at_cell(2, 2) > 1e3);
        g.set(0, 0, Cell::Unknown);
        let c = Costmap::new(&g, 0.3, 0.3, 0.0);
        assert!((c.distance_at_cell(3, 0) - 1.5).abs() < 1e-9);
    }
}
