//! The active-goal rule of eq. (5): the nearest unvisited delivery goal, or the terminal
//! destination once every delivery goal is visited. Used by the simulator (for the reward's
//! progress term) and by the advisor (before its stuck-detector switch).

use nalgebra::Point2;

/// Which goal of a multi-goal mission is meant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GoalRef {
    /// Delivery goal `g_k` by index.
    Delivery(usize),
    /// The terminal destination `g_f`.
    Terminal,
}

/// Eq. (5). Ties in distance go to the lower index, so the rule is deterministic.
pub fn nearest_unvisited(
    position: &Point2<f64>,
    goals: &[Point2<f64>],
    visited: &[bool],
) -> GoalRef {
    let mut best: Option<(usize, f64)> = None;
    for (k, (g, &done)) in goals.iter().zip(visited).enumerate() {
        if done {
            continue;
        }
        let d = (g - position).norm_squared();
        if best.is_none_or(|(_, bd)| d < bd) {
            best = Some((k, d));
        }
    }
    match best {
        Some((k, _)) => GoalRef::Delivery(k),
        None => GoalRef::Terminal,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq5_nearest_then_terminal() {
        let goals = [
            Point2::new(10.0, 0.0),
            Point2::new(3.0, 4.0),
            Point2::new(-4.0, 0.0),
        ];
        let p = Point2::new(0.0, 0.0);
        assert_eq!(
            nearest_unvisited(&p, &goals, &[false, false, false]),
            GoalRef::Delivery(2)
        );
        assert_eq!(
            nearest_unvisited(&p, &goals, &[false, false, true]),
            GoalRef::Delivery(1)
        );
        assert_eq!(
            nearest_unvisited(&p, &goals, &[true, true, true]),
            GoalRef::Terminal
        );
        // Equal distances (5 and 5): the lower index wins.
        let tie = [Point2::new(0.0, 5.0), Point2::new(5.0, 0.0)];
        assert_eq!(
            nearest_unvisited(&p, &tie, &[false, false]),
            GoalRef::Delivery(0)
        );
    }
}
