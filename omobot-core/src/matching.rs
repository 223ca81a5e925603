//! One-to-one matching of two sets by a pairwise score (e.g. box IoU): greedy, best pair first.
//! The evaluation's detection-to-label matching and the tracker's association share it.

/// The `(row, column)` pairs chosen one-to-one from scored candidates `(score, row, column)`:
/// highest score first (ties by row, then column), each row and each column used at most once.
/// Candidates with a non-finite score are skipped; filter by a minimum score before calling.
///
/// ```
/// use omobot_core::greedy_matches;
/// // Row 0 overlaps both columns; its best (column 1) is taken, so row 1 gets column 0.
/// let pairs = greedy_matches(vec![(0.6, 0, 0), (0.9, 0, 1), (0.7, 1, 1), (0.5, 1, 0)]);
/// assert_eq!(pairs, vec![(0, 1), (1, 0)]);
/// ```
pub fn greedy_matches(mut candidates: Vec<(f32, usize, usize)>) -> Vec<(usize, usize)> {
    candidates.retain(|c| c.0.is_finite());
    candidates.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let rows = candidates.iter().map(|c| c.1 + 1).max().unwrap_or(0);
    let columns = candidates.iter().map(|c| c.2 + 1).max().unwrap_or(0);
    let (mut row_used, mut column_used) = (vec![false; rows], vec![false; columns]);
    let mut out = Vec::new();
    for (_, row, column) in candidates {
        if !row_used[row] && !column_used[column] {
            (row_used[row], column_used[column]) = (true, true);
            out.push((row, column));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_side_is_used_once_and_nan_is_skipped() {
        assert!(greedy_matches(Vec::new()).is_empty());
        let pairs = greedy_matches(vec![(f32::NAN, 0, 0), (0.5, 0, 0), (0.5, 1, 0), (0.4, 1, 2)]);
        assert_eq!(pairs, vec![(0, 0), (1, 2)]);
    }
}
