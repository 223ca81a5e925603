//! Global path planning: A* over the costmap's traversable cells (8-connected, step length times
//! 1 + `proximity_weight`·proximity cost, octile heuristic), then line-of-sight smoothing
//! (a waypoint is dropped when the straight segment that skips it stays traversable).
//!
//! With a footprint costmap a cell is traversable when the polygon fits it at some sampled yaw;
//! the path follower faces the direction of travel, so a step whose heading does not fit its
//! cell costs as much as the clearance band, and a shortcut is kept only when the footprint at
//! the shortcut's heading stays free along it (keeping the clearance where the A* path kept it)
//! and the turn from the previous heading at its start stays free too.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::costmap::{CLEARANCE_BAND_COST, Costmap};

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

/// The 8-connected moves of the search.
const MOVES: [(i64, i64); 8] = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)];

/// The heading of each of [`MOVES`] in the map frame (`atan2(dj, di)`), radians.
const MOVE_YAWS_RAD: [f64; 8] = {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    [PI, 0.0, -FRAC_PI_2, FRAC_PI_2, -3.0 * FRAC_PI_4, 3.0 * FRAC_PI_4, -FRAC_PI_4, FRAC_PI_4]
};

/// The neighbour of `(ci, cj)` one move away when the robot may step there: traversable, and a
/// diagonal step does not cut the corner of an untraversable cell.
fn step_to(c: &Costmap, ci: usize, cj: usize, di: i64, dj: i64) -> Option<(usize, usize)> {
    let (ni, nj) = (ci as i64 + di, cj as i64 + dj);
    if ni < 0 || nj < 0 || ni as usize >= c.width || nj as usize >= c.height {
        return None;
    }
    let (ni, nj) = (ni as usize, nj as usize);
    if !c.traversable(ni, nj) || (di != 0 && dj != 0 && (!c.traversable(ni, cj) || !c.traversable(ci, nj))) {
        return None;
    }
    Some((ni, nj))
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
            let (px, py) = c.centre(i, j);
            let d = (px - x).hypot(py - y);
            if d <= radius_m && best.is_none_or(|b| d < b.1) {
                best = Some(((i, j), d));
            }
        }
    }
    best.map(|b| b.0)
}

/// Whether the straight segment between two points stays on traversable cells (sampled at a
/// quarter cell); with a footprint, whether the footprint facing along the segment keeps its
/// padding from every obstacle along it.
pub fn segment_clear(c: &Costmap, a: (f64, f64), b: (f64, f64)) -> bool {
    match c.footprint() {
        Some(_) => segment_keeps_footprint(c, a, b, c.footprint_padding_m()),
        None => segment_keeps(c, a, b, c.lethal_m),
    }
}

/// The quarter-cell samples of a segment, ends included.
fn samples(c: &Costmap, a: (f64, f64), b: (f64, f64)) -> impl Iterator<Item = (f64, f64)> {
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let n = (len / (c.resolution_m * 0.25)).ceil().max(1.0) as usize;
    (0..=n).map(move |k| {
        let t = k as f64 / n as f64;
        (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t)
    })
}

/// Whether every point of the segment is at least `clearance_m` from obstacles.
fn segment_keeps(c: &Costmap, a: (f64, f64), b: (f64, f64), clearance_m: f64) -> bool {
    samples(c, a, b).all(|p| cell_of(c, p.0, p.1).is_some_and(|(i, j)| c.distance_at_cell(i, j) >= clearance_m))
}

/// Whether the footprint facing from `a` to `b` keeps `margin_m` from obstacles all along (first
/// a cheap pass over the cells' yaw masks, then the polygon).
fn segment_keeps_footprint(c: &Costmap, a: (f64, f64), b: (f64, f64), margin_m: f64) -> bool {
    let heading = (b.1 - a.1).atan2(b.0 - a.0);
    let banded = margin_m >= c.clearance_m();
    samples(c, a, b).all(|p| {
        cell_of(c, p.0, p.1).is_some_and(|(i, j)| c.traversable(i, j) && (!banded || c.proximity_cost(i, j) < CLEARANCE_BAND_COST))
    }) && samples(c, a, b).all(|p| c.pose_keeps(p.0, p.1, heading, margin_m))
}

/// Whether the footprint can turn at `p` from `from_rad` to `to_rad` (the shorter way) keeping its
/// padding, checked every 5°.
fn turn_clear(c: &Costmap, p: (f64, f64), from_rad: f64, to_rad: f64) -> bool {
    let delta = omobot_core::wrap_to_pi(to_rad - from_rad);
    let n = (delta.abs() / 5f64.to_radians()).ceil() as usize;
    (1..=n).all(|k| c.pose_free(p.0, p.1, from_rad + delta * k as f64 / n as f64))
}

/// The cells A* can reach from `start` (snapped as [`plan`] snaps it), row-major: a goal cell is
/// reachable exactly when [`plan`] finds a path to it.
pub fn reachable_from(c: &Costmap, start: (f64, f64), config: &PlannerConfig) -> Result<Vec<bool>, PlanError> {
    let s = snap(c, start.0, start.1, config.snap_radius_m).ok_or(PlanError::BadStart { x_m: start.0, y_m: start.1 })?;
    let mut seen = vec![false; c.width * c.height];
    seen[s.1 * c.width + s.0] = true;
    let mut queue = std::collections::VecDeque::from([s]);
    while let Some((ci, cj)) = queue.pop_front() {
        for (di, dj) in MOVES {
            if let Some((ni, nj)) = step_to(c, ci, cj, di, dj)
                && !seen[nj * c.width + ni]
            {
                seen[nj * c.width + ni] = true;
                queue.push_back((ni, nj));
            }
        }
    }
    Ok(seen)
}

/// Where to stop for a goal the robot turns at (a landmark's search, the dock's heading): the goal
/// itself when the robot can turn a full circle there, else the nearest cell centre within
/// `radius_m` where it can (`None`: nowhere near).
pub fn turning_spot(c: &Costmap, goal: (f64, f64), radius_m: f64) -> Option<(f64, f64)> {
    if c.can_turn_at(goal.0, goal.1) {
        return Some(goal);
    }
    let r = (radius_m / c.resolution_m).ceil() as i64;
    let (ci, cj) = (((goal.0 - c.origin_m.0) / c.resolution_m).floor() as i64, ((goal.1 - c.origin_m.1) / c.resolution_m).floor() as i64);
    let mut best: Option<((f64, f64), f64)> = None;
    for dj in -r..=r {
        for di in -r..=r {
            let (i, j) = (ci + di, cj + dj);
            if i < 0 || j < 0 || i as usize >= c.width || j as usize >= c.height {
                continue;
            }
            let p = c.centre(i as usize, j as usize);
            let d = (p.0 - goal.0).hypot(p.1 - goal.1);
            if d <= radius_m && best.is_none_or(|b| d < b.1) && c.traversable(i as usize, j as usize) && c.can_turn_at(p.0, p.1) {
                best = Some((p, d));
            }
        }
    }
    best.map(|b| b.0)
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
        for ((di, dj), yaw_rad) in MOVES.into_iter().zip(MOVE_YAWS_RAD) {
            // No corner cutting through a lethal cell.
            let Some((ni, nj)) = step_to(c, ci, cj, di, dj) else { continue };
            let nidx = nj * w + ni;
            if closed[nidx] {
                continue;
            }
            let step = if di != 0 && dj != 0 { std::f64::consts::SQRT_2 } else { 1.0 } * c.resolution_m;
            // The follower faces along the step: a heading that does not fit costs like the band.
            let heading_cost = if c.fits(ni, nj, yaw_rad) { 0.0 } else { CLEARANCE_BAND_COST };
            let proximity = c.proximity_cost(ni, nj) + heading_cost;
            let cost = gc + step * (1.0 + config.proximity_weight * proximity);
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
    let mut points: Vec<(f64, f64)> = cells.iter().map(|&k| c.centre(k % w, k / w)).collect();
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
    if c.footprint().is_some() {
        return smooth_footprint(c, points);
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

/// [`smooth`] for a footprint: a shortcut keeps the footprint, facing along it, free of obstacles
/// by the clearance when every A* point it replaces kept the clearance (else by the padding),
/// and the turn onto it from the previous heading must be free.
fn smooth_footprint(c: &Costmap, points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let clear: Vec<bool> =
        points.iter().map(|p| cell_of(c, p.0, p.1).is_some_and(|(i, j)| c.proximity_cost(i, j) < CLEARANCE_BAND_COST)).collect();
    let heading = |a: (f64, f64), b: (f64, f64)| (b.1 - a.1).atan2(b.0 - a.0);
    let mut out = vec![points[0]];
    let mut k = 0usize;
    let mut heading_in: Option<f64> = None;
    while k < points.len() - 1 {
        let mut far = k + 1;
        for m in (k + 2..points.len()).rev() {
            let need = if clear[k..=m].iter().all(|b| *b) { c.clearance_m() } else { c.footprint_padding_m() };
            let out_heading = heading(points[k], points[m]);
            if heading_in.is_none_or(|h| turn_clear(c, points[k], h, out_heading)) && segment_keeps_footprint(c, points[k], points[m], need)
            {
                far = m;
                break;
            }
        }
        heading_in = Some(heading(points[k], points[far]));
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

    #[test]
    fn move_yaws_are_the_moves_headings() {
        for ((di, dj), yaw_rad) in MOVES.into_iter().zip(MOVE_YAWS_RAD) {
            approx::assert_abs_diff_eq!(yaw_rad, (dj as f64).atan2(di as f64), epsilon = 1e-12);
        }
    }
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
