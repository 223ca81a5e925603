//! The planning costmap: the exact Euclidean distance from every cell to the nearest obstacle
//! (occupied or unknown cells; Felzenszwalb–Huttenlocher's two-pass transform). As in ROS
//! costmap_2d's inflation, cells nearer than the robot's radius (`lethal_m`, 0.274 m plus 1 mm)
//! are lethal; cells inside radius + clearance (`inflation_m`, 0.274 + 0.066 m) are allowed but
//! expensive, so paths keep the clearance wherever the room allows it and use the band only
//! through gaps that are narrower (the real room's chair legs); beyond the band a cost falls off
//! over `falloff_m`. The same distance field scores LiDAR scans for localisation.

use crate::map::{Cell, OccupancyGrid};

/// Cost of a cell in the clearance band, relative to the fall-off's 1.
pub const CLEARANCE_BAND_COST: f64 = 10.0;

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
        }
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

    /// Whether the robot's centre may be in this cell.
    pub fn traversable(&self, i: usize, j: usize) -> bool {
        self.distance_at_cell(i, j) >= self.lethal_m
    }

    /// Extra cost of a traversable cell: [`CLEARANCE_BAND_COST`] inside the clearance band, then
    /// from 1 at the band's edge down to 0 at `falloff_m` beyond it.
    pub fn proximity_cost(&self, i: usize, j: usize) -> f64 {
        let d = self.distance_at_cell(i, j);
        if d < self.inflation_m {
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
