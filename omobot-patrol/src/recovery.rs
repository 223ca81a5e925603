//! The recovery ladder the navigator climbs when following a path fails (blocked, stuck or off
//! the path): first replan with what the LiDAR sees, then rotate in place, then back up — each
//! rung also adds the scan's unexplained returns to the round's obstacle layer.

/// One rung of the ladder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Recovery {
    /// Replan around the obstacles the LiDAR found.
    Replan,
    /// Turn in place (the LiDAR sees around the robot again) and replan.
    Rotate,
    /// Move away from the nearest return and replan.
    BackUp,
}

impl Recovery {
    /// The rung of the `attempt`-th recovery (from 1); the last rung repeats.
    pub(crate) fn for_attempt(attempt: usize) -> Self {
        match attempt {
            0 | 1 => Self::Replan,
            2 => Self::Rotate,
            _ => Self::BackUp,
        }
    }

    /// The event text.
    pub(crate) fn describe(self) -> &'static str {
        match self {
            Self::Replan => "recovery 1: replan around new obstacles",
            Self::Rotate => "recovery 2: rotate in place",
            Self::BackUp => "recovery 3: back up",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ladder_climbs_then_stays_on_the_last_rung() {
        let rungs: Vec<_> = (1..=5).map(Recovery::for_attempt).collect();
        assert_eq!(rungs, [Recovery::Replan, Recovery::Rotate, Recovery::BackUp, Recovery::BackUp, Recovery::BackUp]);
        assert!(Recovery::Rotate.describe().contains("rotate"));
    }
}
