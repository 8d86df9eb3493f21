//! The full-map planner: the task's ceiling, what a learner that sees only its LiDAR could at
//! best approach (not a method of the paper; docs/design.md §D12). It knows the occupancy grid
//! and flies the vehicle's own kinematics, speed limit and turn limit, one step at a time:
//!
//! - a cost-to-go field per goal: the shortest path length over free cells (8-connected, no
//!   diagonal step past an occupied corner) from each cell centre to the goal, by Dijkstra;
//! - multi-goal: the order of the unvisited goals (then the terminal) with the shortest tour by
//!   those path lengths, chosen anew each step; moving target: the field from the observed
//!   target position, recomputed each step (pursuit of where the target is seen);
//! - each step, among the candidate actions (speeds in steps of one body radius of travel per
//!   step up to v_max × yaw changes within |Δψ|max in π_safe's turn step), the one whose end point
//!   has the lowest cost to go, among those the simulator's own swept-disk test says are free;
//!   when none lowers it, a turn in place toward the best neighbouring cell.
//!
//! Its numbers are the vehicle's (`/**`) and the action resolution of the harness; it has no
//! parameter of its own.

use crate::collision::{first_contact, sweep_hits};
use crate::world::Grid;
use nalgebra::{Point2, Vector2};
use sarcoach_core::{ContinuousAction, Measurement, TaskView, UavParams};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Unreached cells of a field.
const FAR: f32 = f32::INFINITY;

/// Shortest path lengths over free cells from every cell centre to `goal` (its cell first), as
/// a `side²` row-major field; occupied and unreachable cells are infinite.
pub fn cost_to_go(grid: &Grid, goal: &Point2<f64>) -> Vec<f32> {
    let n = grid.side();
    let mut field = vec![FAR; n * n];
    let (gi, gj) = Grid::cell_of(goal);
    if grid.is_occupied(gi, gj) {
        return field;
    }
    let start = gj as usize * n + gi as usize;
    let c = Grid::centre(gi as usize, gj as usize);
    field[start] = (goal - c).norm() as f32;
    // f32 costs are non-negative: their bit patterns order as the values do.
    let mut heap = BinaryHeap::new();
    heap.push(Reverse((field[start].to_bits(), start)));
    let diagonal = std::f32::consts::SQRT_2;
    while let Some(Reverse((bits, at))) = heap.pop() {
        let d = f32::from_bits(bits);
        if d > field[at] {
            continue;
        }
        let (i, j) = ((at % n) as i64, (at / n) as i64);
        for (di, dj) in [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ] {
            let (ni, nj) = (i + di, j + dj);
            if grid.is_occupied(ni, nj)
                || (di != 0
                    && dj != 0
                    && (grid.is_occupied(i + di, j) || grid.is_occupied(i, j + dj)))
            {
                continue;
            }
            let next = nj as usize * n + ni as usize;
            let nd = d + if di != 0 && dj != 0 { diagonal } else { 1.0 };
            if nd < field[next] {
                field[next] = nd;
                heap.push(Reverse((nd.to_bits(), next)));
            }
        }
    }
    field
}

/// The cell around `p` (3 × 3) that is closest to the goal by `field` plus the straight way to
/// its centre, among those the body of radius `radius` can fly to straight from `p`: that cost
/// and the centre; `None` when none of them can be reached or reaches the goal.
/// With `others_only` the cell holding `p` is left out.
fn best_neighbour(
    grid: &Grid,
    field: &[f32],
    p: &Point2<f64>,
    radius: f64,
    others_only: bool,
) -> Option<(f64, Point2<f64>)> {
    let n = grid.side() as i64;
    let (ci, cj) = Grid::cell_of(p);
    let mut best: Option<(f64, Point2<f64>)> = None;
    for j in cj - 1..=cj + 1 {
        for i in ci - 1..=ci + 1 {
            if i < 0 || j < 0 || i >= n || j >= n || (others_only && (i, j) == (ci, cj)) {
                continue;
            }
            let v = field[(j * n + i) as usize];
            let c = Grid::centre(i as usize, j as usize);
            let cost = f64::from(v) + (p - c).norm();
            if v.is_finite()
                && best.is_none_or(|(b, _)| cost < b)
                && !sweep_hits(grid, p, &c, radius)
            {
                best = Some((cost, c));
            }
        }
    }
    best
}

/// The cost to go from a point for a body of radius `radius` ([`best_neighbour`]; infinite
/// when no neighbouring cell centre can be reached straight).
pub fn cost_at(grid: &Grid, field: &[f32], p: &Point2<f64>, radius: f64) -> f64 {
    best_neighbour(grid, field, p, radius, false).map_or(f64::INFINITY, |(c, _)| c)
}

/// The planner of one world (see the module docs).
#[derive(Debug, Clone)]
pub struct Planner {
    grid: Grid,
    uav: UavParams,
    speeds: Vec<f64>,
    turns: Vec<f64>,
    /// Fields of the fixed goals met so far (multi-goal: the goals and the terminal).
    fields: Vec<(Point2<f64>, Vec<f32>)>,
}

impl Planner {
    /// A planner for the occupancy `grid`, the vehicle `uav` and yaw changes in steps of
    /// `turn_step_rad` (at least one step each way).
    pub fn new(grid: &Grid, uav: &UavParams, turn_step_rad: f64) -> Self {
        // Speeds in steps of one body radius of travel per step, up to v_max (and v_max itself).
        let unit = (uav.body_radius_m / uav.time_step_s).min(uav.v_max_mps);
        let count = (uav.v_max_mps / unit).floor() as usize;
        let mut speeds: Vec<f64> = (1..=count).rev().map(|k| k as f64 * unit).collect();
        if speeds.first().is_none_or(|&v| v < uav.v_max_mps) {
            speeds.insert(0, uav.v_max_mps);
        }
        let max_turn = uav.yaw_change_max_rad();
        let steps = if turn_step_rad > 0.0 {
            ((max_turn / turn_step_rad).floor() as i64).max(1)
        } else {
            1
        };
        let step = max_turn / steps as f64;
        // Straight first, then alternating outward: ties go to the smaller turn.
        let mut turns = vec![0.0];
        for k in 1..=steps {
            turns.extend([k as f64 * step, -(k as f64) * step]);
        }
        Planner {
            grid: grid.clone(),
            uav: uav.clone(),
            speeds,
            turns,
            fields: Vec::new(),
        }
    }

    fn field_of(&mut self, goal: Point2<f64>) -> usize {
        if let Some(k) = self.fields.iter().position(|(g, _)| *g == goal) {
            return k;
        }
        self.fields.push((goal, cost_to_go(&self.grid, &goal)));
        self.fields.len() - 1
    }

    /// The action at measured state `m` for the mission `task`.
    pub fn act(&mut self, m: &Measurement, task: &TaskView<'_>) -> ContinuousAction {
        match *task {
            TaskView::MovingTarget { target } => {
                let field = cost_to_go(&self.grid, &target);
                self.step_toward(m, &field)
            }
            TaskView::MultiGoal {
                goals,
                visited,
                terminal,
            } => {
                let open: Vec<Point2<f64>> = goals
                    .iter()
                    .zip(visited)
                    .filter(|(_, v)| !**v)
                    .map(|(g, _)| *g)
                    .collect();
                let (first, _) = self.tour(&m.position, &open, terminal);
                let k = self.field_of(first);
                self.step_toward(m, &self.fields[k].1)
            }
        }
    }

    /// The first goal of the shortest tour from `from` through every goal of `open` (any order)
    /// to `terminal`, by path length, and the length after that first goal.
    fn tour(
        &mut self,
        from: &Point2<f64>,
        open: &[Point2<f64>],
        terminal: Point2<f64>,
    ) -> (Point2<f64>, f64) {
        if open.is_empty() {
            return (terminal, 0.0);
        }
        let mut stops: Vec<Point2<f64>> = open.to_vec();
        stops.push(terminal);
        let idx: Vec<usize> = stops.iter().map(|g| self.field_of(*g)).collect();
        let dist = |a: &Point2<f64>, k: usize, me: &Self| {
            cost_at(&me.grid, &me.fields[idx[k]].1, a, me.uav.body_radius_m)
        };
        let mut order: Vec<usize> = (0..open.len()).collect();
        let mut best = (f64::INFINITY, 0usize, 0.0);
        // Every order of the open goals (K ≤ a handful: K! tours), by Heap's algorithm.
        let mut c = vec![0usize; order.len()];
        let mut visit = |order: &[usize], me: &Self| {
            let head = dist(from, order[0], me);
            let mut tail = 0.0;
            for w in order.windows(2) {
                tail += dist(&stops[w[0]], w[1], me);
            }
            tail += dist(&stops[order[order.len() - 1]], stops.len() - 1, me);
            if head + tail < best.0 {
                best = (head + tail, order[0], tail);
            }
        };
        visit(&order, self);
        let mut i = 0;
        while i < order.len() {
            if c[i] < i {
                if i % 2 == 0 {
                    order.swap(0, i)
                } else {
                    order.swap(c[i], i)
                }
                visit(&order, self);
                c[i] += 1;
                i = 0;
            } else {
                c[i] = 0;
                i += 1;
            }
        }
        (stops[best.1], best.2)
    }

    /// The free candidate action whose end point is closest to the goal by `field`.
    fn step_toward(&self, m: &Measurement, field: &[f32]) -> ContinuousAction {
        let (dt, r) = (self.uav.time_step_s, self.uav.body_radius_m);
        let mut best = (
            cost_at(&self.grid, field, &m.position, r),
            ContinuousAction {
                speed_mps: 0.0,
                yaw_change_rad: 0.0,
            },
        );
        for &turn in &self.turns {
            let heading = m.heading + turn;
            let dir = Vector2::new(heading.cos(), heading.sin());
            for &v in &self.speeds {
                let end = m.position + dir * (v * dt);
                let cost = cost_at(&self.grid, field, &end, r);
                if cost < best.0 && first_contact(&self.grid, &m.position, &end, r).is_none() {
                    best = (
                        cost,
                        ContinuousAction {
                            speed_mps: v,
                            yaw_change_rad: turn,
                        },
                    );
                }
            }
        }
        // Nothing free brings it closer: turn in place toward the neighbouring cell centre (not
        // its own cell's, which it may sit on) that is closest to the goal.
        if best.1.speed_mps == 0.0
            && let Some((_, c)) = best_neighbour(&self.grid, field, &m.position, r, true)
        {
            let toward = (c.y - m.position.y).atan2(c.x - m.position.x);
            let max_turn = self.uav.yaw_change_max_rad();
            best.1.yaw_change_rad =
                sarcoach_core::angle::diff(toward, m.heading).clamp(-max_turn, max_turn);
        }
        best.1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uav() -> UavParams {
        UavParams {
            v_max_mps: 4.0,
            yaw_change_max_deg: 30.0,
            time_step_s: 0.5,
            body_radius_m: 0.25,
            discrete_speed_levels: 5,
        }
    }

    fn walled() -> Grid {
        // 10 × 10, a wall along column 5 from row 0 to row 8: the only way across is row 9.
        let mut rows = vec![vec![false; 10]; 10];
        for row in rows.iter_mut().take(9) {
            row[5] = true;
        }
        Grid::from_rows(&rows).unwrap()
    }

    #[test]
    fn the_field_is_the_path_length_around_a_wall() {
        let grid = walled();
        let f = cost_to_go(&grid, &Point2::new(7.5, 2.5));
        // By hand, cell (2,2) to (7,2): (2,2) → (4,9) is 2 diagonals + 5 straight; (4,9) → (6,9)
        // 2 straight (the diagonals past (5,8) would cut its corner); (6,9) → (7,2) 1 diagonal +
        // 6 straight: 13 + 3√2.
        assert!(
            (f64::from(f[2 * 10 + 2]) - (13.0 + 3.0 * 2f64.sqrt())).abs() < 1e-4,
            "{}",
            f[22]
        );
        assert_eq!(f[2 * 10 + 7], 0.0);
        assert!(f[5].is_infinite(), "occupied cells are infinite");
        // From a point: the nearest cell's value plus the way to its centre.
        assert!((cost_at(&grid, &f, &Point2::new(7.5, 3.5), 0.25) - 1.0).abs() < 1e-6);
        // Beside the wall, a centre behind it does not count: from (4.6, 2.5) the value is that
        // of a cell on this side, the way over the top.
        assert!(cost_at(&grid, &f, &Point2::new(4.6, 2.5), 0.25) > 10.0);
    }

    #[test]
    fn the_planner_flies_the_way_round_without_touching_the_wall() {
        let grid = walled();
        let u = uav();
        let mut planner = Planner::new(&grid, &u, 5f64.to_radians());
        let mut m = Measurement {
            position: Point2::new(2.5, 2.5),
            heading: 0.0,
            speed: 0.0,
            battery: 1.0,
            ranges: vec![],
        };
        let goal = Point2::new(7.5, 2.5);
        let task = TaskView::MovingTarget { target: goal };
        let mut steps = 0;
        while (m.position - goal).norm() > 1.5 {
            let a = planner.act(&m, &task);
            assert!(
                a.speed_mps <= u.v_max_mps
                    && a.yaw_change_rad.abs() <= u.yaw_change_max_rad() + 1e-12
            );
            let heading = m.heading + a.yaw_change_rad;
            let end = m.position
                + Vector2::new(heading.cos(), heading.sin()) * (a.speed_mps * u.time_step_s);
            assert!(
                first_contact(&grid, &m.position, &end, u.body_radius_m).is_none(),
                "step {steps}: {a:?} from {:?}",
                m.position
            );
            m.position = end;
            m.heading = heading;
            steps += 1;
            assert!(
                steps < 60,
                "not there after {steps} steps: at {:?}",
                m.position
            );
        }
        // Over the top of the wall: it crossed row 9.
        assert!(steps >= 9, "{steps}");
    }

    #[test]
    fn the_tour_takes_the_goals_in_the_shortest_order() {
        // Open 20 × 20 grid, start x = 1.5, goals at x = 15.5 and 5.5, terminal x = 19.5, all on
        // one row: near goal first (4 + 10 + 4 = 18 m) beats far first (14 + 10 + 14 = 38 m),
        // and 14 m remain after the first goal.
        let grid = Grid::empty(20);
        let mut planner = Planner::new(&grid, &uav(), 5f64.to_radians());
        let goals = [Point2::new(15.5, 10.5), Point2::new(5.5, 10.5)];
        let (first, rest) = planner.tour(&Point2::new(1.5, 10.5), &goals, Point2::new(19.5, 10.5));
        assert_eq!(first, goals[1]);
        assert!((rest - 14.0).abs() < 1e-6, "{rest}");
        let (first, _) = planner.tour(
            &Point2::new(1.5, 10.5),
            &[goals[0]],
            Point2::new(19.5, 10.5),
        );
        assert_eq!(first, goals[0]);
    }
}
