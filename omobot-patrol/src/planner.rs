//! Global path planning: A* over the costmap's traversable cells (8-connected, step length times
//! 1 + `proximity_weight`·proximity cost, octile heuristic), then line-of-sight smoothing
//! (a waypoint is dropped when the straight segment that skips it stays traversable).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::costmap::Costmap;

/// Why no path was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The start is outside the map or too near an obstacle, with no traversable cell nearby.
    #[error("start ({x_m:.2}, {y_m:.2}) is not traversable")]
    BadStart {
        /// x, metres.
        x_m: f64,
        /// y, metres.
        y_m: f64,
    },
    /// The goal is outside the map or too near an obstacle, with no traversable cell nearby.
    #[error("goal ({x_m:.2}, {y_m:.2}) is not traversable")]
    BadGoal {
        /// x, metres.
        x_m: f64,
        /// y, metres.
        y_m: f64,
    },
    /// No traversable path joins start and goal.
    #[error("no path from start to goal")]
    Unreachable,
}

/// Planner settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// Weight of the proximity cost (0 = shortest path).
    pub proximity_weight: f64,
    /// How far to look for a traversable cell when start or goal is not, metres.
    pub snap_radius_m: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self { proximity_weight: 3.0, snap_radius_m: 0.3 }
    }
}

#[derive(PartialEq)]
struct Node {
    f: f64,
    g: f64,
    idx: usize,
}

impl Eq for Node {}

impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Node {
    fn cmp(&self, other: &Self) -> Ordering {
        other.f.total_cmp(&self.f).then(other.idx.cmp(&self.idx))
    }
}

fn cell_of(c: &Costmap, x: f64, y: f64) -> Option<(usize, usize)> {
    let i = ((x - c.origin_m.0) / c.resolution_m).floor();
    let j = ((y - c.origin_m.1) / c.resolution_m).floor();
    (i >= 0.0 && j >= 0.0 && (i as usize) < c.width && (j as usize) < c.height).then_some((i as usize, j as usize))
}

fn centre(c: &Costmap, i: usize, j: usize) -> (f64, f64) {
    (c.origin_m.0 + (i as f64 + 0.5) * c.resolution_m, c.origin_m.1 + (j as f64 + 0.5) * c.resolution_m)
}

/// The nearest traversable cell to a point within `radius_m`.
fn snap(c: &Costmap, x: f64, y: f64, radius_m: f64) -> Option<(usize, usize)> {
    let r = (radius_m / c.resolution_m).ceil() as i64;
    let (ci, cj) = (((x - c.origin_m.0) / c.resolution_m).floor() as i64, ((y - c.origin_m.1) / c.resolution_m).floor() as i64);
    let mut best: Option<((usize, usize), f64)> = None;
    for dj in -r..=r {
        for di in -r..=r {
            let (i, j) = (ci + di, cj + dj);
            if i < 0 || j < 0 || i as usize >= c.width || j as usize >= c.height {
                continue;
            }
            let (i, j) = (i as usize, j as usize);
            if !c.traversable(i, j) {
                continue;
            }
            let (px, py) = centre(c, i, j);
            let d = (px - x).hypot(py - y);
            if d <= radius_m && best.is_none_or(|b| d < b.1) {
                best = Some(((i, j), d));
            }
        }
    }
    best.map(|b| b.0)
}

/// Whether the straight segment between two points stays on traversable cells (sampled at a
/// quarter cell).
pub fn segment_clear(c: &Costmap, a: (f64, f64), b: (f64, f64)) -> bool {
    segment_keeps(c, a, b, c.lethal_m)
}

/// Whether every point of the segment is at least `clearance_m` from obstacles.
fn segment_keeps(c: &Costmap, a: (f64, f64), b: (f64, f64), clearance_m: f64) -> bool {
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let n = (len / (c.resolution_m * 0.25)).ceil().max(1.0) as usize;
    (0..=n).all(|k| {
        let t = k as f64 / n as f64;
        cell_of(c, a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t).is_some_and(|(i, j)| c.distance_at_cell(i, j) >= clearance_m)
    })
}

/// Plans a path of map-frame points from `start` to `goal` (both included, the goal exactly as
/// given when it is traversable).
pub fn plan(c: &Costmap, start: (f64, f64), goal: (f64, f64), config: &PlannerConfig) -> Result<Vec<(f64, f64)>, PlanError> {
    let s = snap(c, start.0, start.1, config.snap_radius_m).ok_or(PlanError::BadStart { x_m: start.0, y_m: start.1 })?;
    let g = snap(c, goal.0, goal.1, config.snap_radius_m).ok_or(PlanError::BadGoal { x_m: goal.0, y_m: goal.1 })?;
    let w = c.width;
    let idx = |(i, j): (usize, usize)| j * w + i;
    let n = c.width * c.height;
    let mut g_cost = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    let h = |i: usize, j: usize| {
        let (dx, dy) = ((i as f64 - g.0 as f64).abs(), (j as f64 - g.1 as f64).abs());
        (dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy)) * c.resolution_m
    };
    let mut open = BinaryHeap::new();
    g_cost[idx(s)] = 0.0;
    open.push(Node { f: h(s.0, s.1), g: 0.0, idx: idx(s) });
    let goal_idx = idx(g);
    while let Some(Node { g: gc, idx: cur, .. }) = open.pop() {
        if closed[cur] {
            continue;
        }
        closed[cur] = true;
        if cur == goal_idx {
            break;
        }
        let (ci, cj) = (cur % w, cur / w);
        for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)] {
            let (ni, nj) = (ci as i64 + di, cj as i64 + dj);
            if ni < 0 || nj < 0 || ni as usize >= c.width || nj as usize >= c.height {
                continue;
            }
            let (ni, nj) = (ni as usize, nj as usize);
            let nidx = nj * w + ni;
            if closed[nidx] || !c.traversable(ni, nj) {
                continue;
            }
            // No corner cutting through a lethal cell.
            if di != 0 && dj != 0 && (!c.traversable(ni, cj) || !c.traversable(ci, nj)) {
                continue;
            }
            let step = if di != 0 && dj != 0 { std::f64::consts::SQRT_2 } else { 1.0 } * c.resolution_m;
            let cost = gc + step * (1.0 + config.proximity_weight * c.proximity_cost(ni, nj));
            if cost < g_cost[nidx] {
                g_cost[nidx] = cost;
                parent[nidx] = cur;
                open.push(Node { f: cost + h(ni, nj), g: cost, idx: nidx });
            }
        }
    }
    if !closed[goal_idx] {
        return Err(PlanError::Unreachable);
    }
    let mut cells = vec![goal_idx];
    while let Some(&last) = cells.last() {
        if last == idx(s) {
            break;
        }
        let p = parent[last];
        if p == usize::MAX {
            return Err(PlanError::Unreachable);
        }
        cells.push(p);
    }
    cells.reverse();
    let mut points: Vec<(f64, f64)> = cells.iter().map(|&k| centre(c, k % w, k / w)).collect();
    // Exact end points when they are themselves traversable.
    if cell_of(c, start.0, start.1).is_some_and(|(i, j)| c.traversable(i, j)) {
        points[0] = start;
    }
    if cell_of(c, goal.0, goal.1).is_some_and(|(i, j)| c.traversable(i, j))
        && let Some(last) = points.last_mut()
    {
        *last = goal;
    }
    Ok(smooth(c, &points))
}

/// Line-of-sight smoothing: from each kept point, jump to the farthest later point reachable by
/// a straight segment that keeps at least the clearance of the A* path it replaces (capped at the
/// full inflation), so shortcuts never hug walls the search kept away from.
pub fn smooth(c: &Costmap, points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if points.len() <= 2 {
        return points.to_vec();
    }
    let clearance: Vec<f64> = points.iter().map(|p| c.distance_at(p.0, p.1).min(c.inflation_m)).collect();
    let mut out = vec![points[0]];
    let mut k = 0usize;
    while k < points.len() - 1 {
        let mut far = k + 1;
        for m in (k + 2..points.len()).rev() {
            let need = clearance[k..=m].iter().copied().fold(f64::INFINITY, f64::min).max(c.lethal_m) - 1e-9;
            if segment_keeps(c, points[k], points[m], need) {
                far = m;
                break;
            }
        }
        out.push(points[far]);
        k = far;
    }
    out
}

/// Total length of a path, metres.
pub fn path_length_m(path: &[(f64, f64)]) -> f64 {
    path.windows(2).map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{Cell, OccupancyGrid};

    fn two_rooms(door: bool) -> Costmap {
        let mut g = OccupancyGrid::new(60, 30, 0.1, (0.0, 0.0));
        g.fill_rect(0.0, 0.0, 6.0, 0.05, Cell::Occupied);
        g.fill_rect(0.0, 2.95, 6.0, 3.0, Cell::Occupied);
        g.fill_rect(0.0, 0.0, 0.05, 3.0, Cell::Occupied);
        g.fill_rect(5.95, 0.0, 6.0, 3.0, Cell::Occupied);
        g.fill_rect(2.95, 0.0, 3.05, 3.0, Cell::Occupied);
        if door {
            g.fill_rect(2.9, 1.1, 3.1, 1.9, Cell::Free);
        }
        Costmap::new(&g, 0.3, 0.3, 0.3)
    }

    #[test]
    fn plans_through_the_door_and_smooths() {
        let c = two_rooms(true);
        let p = plan(&c, (1.0, 1.5), (5.0, 2.0), &PlannerConfig::default()).unwrap();
        assert_eq!(p[0], (1.0, 1.5));
        assert_eq!(*p.last().unwrap(), (5.0, 2.0));
        assert!(p.len() < 8, "{p:?}");
        assert!(p.windows(2).all(|w| segment_clear(&c, w[0], w[1])));
        let len = path_length_m(&p);
        assert!(len > 4.0 && len < 5.0, "{len}");
    }

    #[test]
    fn a_closed_door_is_unreachable_and_walls_are_bad_goals() {
        let c = two_rooms(false);
        assert_eq!(plan(&c, (1.0, 1.5), (5.0, 2.0), &PlannerConfig::default()), Err(PlanError::Unreachable));
        let tight = PlannerConfig { snap_radius_m: 0.1, ..PlannerConfig::default() };
        assert!(matches!(plan(&c, (1.0, 1.5), (3.0, 0.5), &tight), Err(PlanError::BadGoal { .. })));
        assert!(matches!(plan(&c, (-5.0, 1.5), (1.0, 1.0), &PlannerConfig::default()), Err(PlanError::BadStart { .. })));
    }
}
