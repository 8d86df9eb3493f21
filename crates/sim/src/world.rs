//! The obstacle world of §IV-A.
//!
//! The workspace `[0, n] × [0, n]` (n = 100) is divided into 1 m cells; cell `(i, j)` covers
//! `[i, i+1] × [j, j+1]`. Obstacles are 1×1 cells placed on a uniform grid of sites — every cell
//! (`obstacle_spacing_cells = 1`, the default) or every s-th cell along both axes — and exactly
//! `round(ρ · sites)` sites, drawn uniformly without replacement, are occupied. Everything outside the workspace counts as occupied, so the workspace edge is just
//! more obstacle boundary for the LiDAR and the collision test.
//!
//! **Connectivity rule.** Two free cells are connected when they share an edge (4-connectivity).
//! A disk of radius < 0.5 m (enforced by the params) fits through any chain of edge-adjacent free
//! cells by flying cell centre to cell centre, while it can never squeeze between two cells that
//! meet only at a corner, so 4-connectivity is exactly "reachable at the grid resolution" for our
//! vehicle. Start, goals, terminal and target start are centres of free cells; every point after
//! the start is drawn uniformly from the start's connected component — the same distribution as
//! drawing from all free cells and rejecting instances with an unreachable point — at least
//! `min_separation_m` from every point drawn before it. An obstacle map on which the points do not
//! fit is discarded and a new one drawn, up to `max_generation_attempts` maps.

use crate::params::{SimParams, Task};
use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Occupancy grid of unit cells; out-of-bounds cells are occupied.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grid {
    side: usize,
    occupied: Vec<bool>,
    /// The same cells inside a one-cell occupied border, `(side + 2)²`, row-major: lets the
    /// LiDAR's traversal step by linear offsets with no bounds test (the border stops every ray).
    padded: Vec<bool>,
}

impl Grid {
    fn with_cells(side: usize, occupied: Vec<bool>) -> Self {
        let w = side + 2;
        let mut padded = vec![true; w * w];
        for j in 0..side {
            padded[(j + 1) * w + 1..(j + 1) * w + 1 + side]
                .copy_from_slice(&occupied[j * side..(j + 1) * side]);
        }
        Self {
            side,
            occupied,
            padded,
        }
    }

    /// An empty `side × side` grid.
    pub fn empty(side: usize) -> Self {
        Self::with_cells(side, vec![false; side * side])
    }

    /// Builds a grid from rows of occupancy (`rows[j][i]` is cell `(i, j)`).
    /// Returns `None` unless the rows form a square.
    pub fn from_rows(rows: &[Vec<bool>]) -> Option<Self> {
        let side = rows.len();
        if rows.iter().any(|r| r.len() != side) {
            return None;
        }
        Some(Self::with_cells(
            side,
            rows.iter().flatten().copied().collect(),
        ))
    }

    /// Cells per side.
    #[inline]
    pub fn side(&self) -> usize {
        self.side
    }

    /// Whether cell `(i, j)` is occupied; every cell outside the workspace is.
    #[inline]
    pub fn is_occupied(&self, i: i64, j: i64) -> bool {
        let n = self.side as i64;
        if i < 0 || j < 0 || i >= n || j >= n {
            return true;
        }
        self.occupied[(j * n + i) as usize]
    }

    /// Sets cell `(i, j)`, which must lie inside the workspace.
    pub fn set(&mut self, i: usize, j: usize, occupied: bool) {
        if i < self.side && j < self.side {
            self.occupied[j * self.side + i] = occupied;
            let at = self.padded_index(i, j);
            self.padded[at] = occupied;
        }
    }

    /// Index in the bordered grid (see the field) of in-bounds cell `(i, j)`.
    #[inline]
    pub(crate) fn padded_index(&self, i: usize, j: usize) -> usize {
        (j + 1) * (self.side + 2) + i + 1
    }

    /// The bordered occupancy (see the field) and its row length `side + 2`.
    #[inline]
    pub(crate) fn padded(&self) -> (&[bool], usize) {
        (&self.padded, self.side + 2)
    }

    /// Number of occupied cells inside the workspace.
    pub fn occupied_count(&self) -> usize {
        self.occupied.iter().filter(|&&o| o).count()
    }

    /// The cell containing `p` (cells are half-open `[i, i+1)`).
    #[inline]
    pub fn cell_of(p: &Point2<f64>) -> (i64, i64) {
        (p.x.floor() as i64, p.y.floor() as i64)
    }

    /// Centre of cell `(i, j)`.
    #[inline]
    pub fn centre(i: usize, j: usize) -> Point2<f64> {
        Point2::new(i as f64 + 0.5, j as f64 + 0.5)
    }

    /// Linear index of in-bounds cell `(i, j)`.
    #[inline]
    fn index(&self, i: usize, j: usize) -> usize {
        j * self.side + i
    }

    /// Free cells 4-connected to `from` (inclusive), as linear indices in BFS order; empty when
    /// `from` is occupied or outside.
    pub fn component(&self, from: (usize, usize)) -> Vec<u32> {
        let mut scratch = PathScratch::default();
        self.bfs(from, &mut scratch);
        scratch.cells
    }

    /// Shortest 4-connected path of cell centres from `from` to `to` (both inclusive), or `None`
    /// when `to` is unreachable.
    pub fn path(&self, from: (usize, usize), to: (usize, usize)) -> Option<Vec<(usize, usize)>> {
        self.path_with(from, to, &mut PathScratch::default())
    }

    /// [`Grid::path`] with reusable search buffers.
    ///
    /// The path is the one a breadth-first search from `from` (neighbours in the order +x, −x,
    /// +y, −y, each cell's parent the first cell it was reached from) traces back from `to`: of
    /// all shortest paths, the one whose moves, read from `from`, come first in that order (a
    /// cell's tree path is its parent's plus one move, and the queue serves each layer in the
    /// order of those paths). It is found without the tree: an A* search from `to` towards `from`
    /// ([`Grid::distances_towards`]) gives the exact distance to `to` of every cell on a shortest
    /// path, and the walk from `from` takes at each cell the first move, in that order, to a cell
    /// one step nearer. A* settles the cells of the band between the two ends instead of the
    /// whole disk around `from`.
    pub fn path_with(
        &self,
        from: (usize, usize),
        to: (usize, usize),
        scratch: &mut PathScratch,
    ) -> Option<Vec<(usize, usize)>> {
        let n = self.side;
        if from.0 >= n || from.1 >= n || to.0 >= n || to.1 >= n {
            return None;
        }
        let d = self.distances_towards(to, from, scratch)?;
        let w = n + 2;
        let mut cells = Vec::with_capacity(d as usize + 1);
        cells.push(from);
        let mut at = self.padded_index(from.0, from.1);
        for k in (0..d).rev() {
            // The border is never settled, so every neighbour index is in the bordered grid.
            at = [at + 1, at - 1, at + w, at - w]
                .into_iter()
                .find(|&c| scratch.settled(c) == Some(k))?;
            cells.push((at % w - 1, at / w - 1));
        }
        Some(cells)
    }

    /// A* over free cells from in-bounds `to` towards in-bounds `from` (unit moves, heuristic the
    /// Manhattan distance to `from`, consistent, so a cell's distance is exact when it is settled),
    /// going on until every cell whose estimate is at most the distance `d` between the two is
    /// settled: that includes every cell on a shortest path. Returns `d`, or `None` when either
    /// end is occupied or `from` is unreachable. The settled cells and their distances to `to`
    /// are left in `scratch` (see [`PathScratch::settled`]).
    fn distances_towards(
        &self,
        to: (usize, usize),
        from: (usize, usize),
        scratch: &mut PathScratch,
    ) -> Option<u32> {
        let w = self.side + 2;
        let (goal, start) = (
            self.padded_index(from.0, from.1),
            self.padded_index(to.0, to.1),
        );
        if self.padded[goal] || self.padded[start] {
            return None;
        }
        scratch.begin(self.padded.len());
        let PathScratch {
            base,
            mark,
            now,
            next,
            ..
        } = scratch;
        let base = *base;
        // A move changes the heuristic h by ±1, so a neighbour's estimate g + h is its cell's or
        // two more: the cells to settle are only ever in two lists, `now` (the estimate being
        // settled, last in first out) and `next`.
        let pack = |i: usize, j: usize| (j << 16 | i) as u32;
        mark[start] = base;
        now.push(pack(to.0, to.1));
        let mut found = None;
        loop {
            while let Some(e) = now.pop() {
                let (i, j) = ((e & 0xffff) as usize, (e >> 16) as usize);
                let c = (j + 1) * w + i + 1;
                let m = mark[c].wrapping_sub(base);
                if m & 1 == 1 {
                    continue;
                }
                mark[c] += 1;
                let g = (m >> 1) + 1;
                if c == goal {
                    found = Some(g - 1);
                }
                // Towards `from` the estimate stays, away from it it grows by two.
                for (nc, ni, nj, nearer) in [
                    (c + 1, i.wrapping_add(1), j, i < from.0),
                    (c - 1, i.wrapping_sub(1), j, i > from.0),
                    (c + w, i, j.wrapping_add(1), j < from.1),
                    (c - w, i, j.wrapping_sub(1), j > from.1),
                ] {
                    // Skipped: obstacles, and cells settled or reached at most this far (a cell
                    // not reached in this search reads as more than any distance).
                    if self.padded[nc] || mark[nc].wrapping_sub(base) <= 2 * g + 1 {
                        continue;
                    }
                    mark[nc] = base + 2 * g;
                    if nearer {
                        now.push(pack(ni, nj));
                    } else if found.is_none() {
                        next.push(pack(ni, nj));
                    }
                }
            }
            if found.is_some() || next.is_empty() {
                next.clear();
                return found;
            }
            std::mem::swap(now, next);
        }
    }

    /// Breadth-first search over free cells from `from`, neighbours in the order +x, −x, +y, −y.
    /// Works on the bordered grid (indices `(j+1)·(side+2) + i+1`), whose
    /// occupied border ends every search without a bounds test. Leaves the visited cells'
    /// unbordered indices `j·side + i` in visit order in `scratch.cells` (empty when `from` is
    /// occupied or outside).
    fn bfs(&self, from: (usize, usize), scratch: &mut PathScratch) {
        let n = self.side;
        let w = n + 2;
        let PathScratch {
            parents,
            queue,
            cells,
            ..
        } = scratch;
        queue.clear();
        cells.clear();
        if from.0 >= n || from.1 >= n || self.occupied[self.index(from.0, from.1)] {
            return;
        }
        // Occupied cells start as BLOCKED, free ones as UNSEEN: one load tells a neighbour that
        // can still be entered.
        parents.clear();
        parents.extend(
            self.padded
                .iter()
                .map(|&b| if b { BLOCKED } else { UNSEEN }),
        );
        let start = self.padded_index(from.0, from.1) as u32;
        let (w, n) = (w as u32, n as u32);
        parents[start as usize] = start;
        queue.push(start);
        cells.push(self.index(from.0, from.1) as u32);
        let mut head = 0;
        while let Some(&c) = queue.get(head) {
            // The unbordered index moves with the bordered one: ±1 along x, ±side along y.
            let u = cells[head];
            head += 1;
            // c is inside the border, so every neighbour index is in the bordered grid.
            for (nb, un) in [
                (c + 1, u.wrapping_add(1)),
                (c - 1, u.wrapping_sub(1)),
                (c + w, u.wrapping_add(n)),
                (c - w, u.wrapping_sub(n)),
            ] {
                if parents[nb as usize] == UNSEEN {
                    parents[nb as usize] = c;
                    queue.push(nb);
                    cells.push(un);
                }
            }
        }
    }
}

/// Marks a free cell the search has not reached.
const UNSEEN: u32 = u32::MAX;
/// Marks an occupied cell (never reached).
const BLOCKED: u32 = u32::MAX - 1;

/// Buffers of a breadth-first search, kept between searches to avoid reallocating them.
#[derive(Debug, Clone, Default)]
pub struct PathScratch {
    parents: Vec<u32>,
    queue: Vec<u32>,
    /// The visited cells' unbordered indices, in visit order (full searches only).
    cells: Vec<u32>,
    /// The A* search's marks, one per bordered cell: `base + 2g` when the current search has
    /// reached the cell at distance `g` from its root, plus one once it has settled it; anything
    /// below `base` is from an earlier search, so nothing is cleared between searches.
    base: u32,
    mark: Vec<u32>,
    /// Cells to settle at the current estimate and at the one after (see
    /// `Grid::distances_towards`), each `j << 16 | i`.
    now: Vec<u32>,
    next: Vec<u32>,
}

impl PathScratch {
    /// Starts an A* search over a bordered grid of `cells` cells.
    fn begin(&mut self, cells: usize) {
        // Marks of one search span 2·cells + 2 values (distances are below `cells`).
        let span = 2 * cells as u32 + 2;
        if self.mark.len() != cells || self.base > u32::MAX - 2 * span {
            self.mark = vec![0; cells];
            self.base = 0;
        }
        self.base += span;
    }

    /// The distance to the last A* search's root of bordered cell `c`, when that search
    /// settled it.
    #[inline]
    fn settled(&self, c: usize) -> Option<u32> {
        let m = self.mark[c].wrapping_sub(self.base);
        (m & 1 == 1 && m < 2 * self.mark.len() as u32 + 2).then_some(m >> 1)
    }
}

/// One generated mission instance.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// Obstacles.
    pub grid: Grid,
    /// Start position p_0 (a free cell centre).
    pub start: Point2<f64>,
    /// Start heading ψ_0, uniform in [−π, π).
    pub start_heading: f64,
    /// Delivery goals g_1..g_K (multi-goal; empty for moving target).
    pub goals: Vec<Point2<f64>>,
    /// Terminal destination g_f (multi-goal; equal to `start` for moving target).
    pub terminal: Point2<f64>,
    /// Initial target position (moving target; equal to `start` for multi-goal).
    pub target_start: Point2<f64>,
    /// Free cells reachable from the start (linear indices), where the target may roam.
    pub reachable: Vec<u32>,
}

/// World generation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// No obstacle map among the attempts could host the mission's points.
    #[error(
        "no feasible world after {attempts} obstacle maps (density {density}, {points} points at ≥ {separation} m apart); \
         lower world.obstacle_density or world.min_separation_m, or raise world.max_generation_attempts"
    )]
    Infeasible {
        /// Maps tried.
        attempts: u32,
        /// ρ.
        density: f64,
        /// Points to place.
        points: usize,
        /// Separation asked for.
        separation: f64,
    },
}

impl World {
    /// Generates the world for `seed` (module docs give the rules). Draw order, fixed for
    /// reproducibility: obstacles, start, goals g_1..g_K, terminal (or target start), heading.
    pub fn generate(params: &SimParams, side: usize, seed: u64) -> Result<World, WorldError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let w = &params.world;
        let points_after_start = match params.scenario.task {
            Task::MultiGoal => params.scenario.num_goals + 1,
            Task::MovingTarget => 1,
        };
        // Obstacle sites: every cell (spacing 1) or every s-th cell in both axes.
        let spacing = w.obstacle_spacing_cells.max(1) as usize;
        let sites: Vec<u32> = (0..side)
            .step_by(spacing)
            .flat_map(|j| {
                (0..side)
                    .step_by(spacing)
                    .map(move |i| (j * side + i) as u32)
            })
            .collect();
        let n_sites = sites.len();
        let n_occupied =
            ((w.obstacle_density * n_sites as f64).round() as usize).min(n_sites.saturating_sub(1));
        let mut order = sites;
        for _ in 0..w.max_generation_attempts {
            // Partial Fisher–Yates: the first n_occupied sites become obstacles.
            let mut grid = Grid::empty(side);
            for k in 0..n_occupied {
                let pick = rng.random_range(k..n_sites);
                order.swap(k, pick);
                let c = order[k] as usize;
                grid.set(c % side, c / side, true);
            }
            let free: Vec<u32> = (0..(side * side) as u32)
                .filter(|&c| !grid.occupied[c as usize])
                .collect();
            let s = free[rng.random_range(0..free.len())] as usize;
            let start_cell = (s % side, s / side);
            let reachable = grid.component(start_cell);
            let mut points = vec![Grid::centre(start_cell.0, start_cell.1)];
            let mut ok = true;
            for _ in 0..points_after_start {
                match draw_separated(
                    &mut rng,
                    &reachable,
                    side,
                    &points,
                    w.min_separation_m,
                    w.max_point_draws,
                ) {
                    Some(p) => points.push(p),
                    None => {
                        ok = false;
                        break;
                    }
                }
            }
            if !ok {
                continue;
            }
            let start_heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let start = points[0];
            let (goals, terminal, target_start) = match params.scenario.task {
                Task::MultiGoal => {
                    let k = params.scenario.num_goals;
                    (points[1..=k].to_vec(), points[k + 1], start)
                }
                Task::MovingTarget => (Vec::new(), start, points[1]),
            };
            return Ok(World {
                grid,
                start,
                start_heading,
                goals,
                terminal,
                target_start,
                reachable,
            });
        }
        Err(WorldError::Infeasible {
            attempts: w.max_generation_attempts,
            density: w.obstacle_density,
            points: points_after_start + 1,
            separation: w.min_separation_m,
        })
    }
}

fn draw_separated(
    rng: &mut ChaCha8Rng,
    cells: &[u32],
    side: usize,
    placed: &[Point2<f64>],
    separation: f64,
    draws: u32,
) -> Option<Point2<f64>> {
    if cells.is_empty() {
        return None;
    }
    for _ in 0..draws {
        let c = cells[rng.random_range(0..cells.len())] as usize;
        let p = Grid::centre(c % side, c / side);
        if placed.iter().all(|q| (p - q).norm() >= separation) {
            return Some(p);
        }
    }
    None
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::params::*;

    pub(crate) fn common() -> sarcoach_core::CommonParams {
        use sarcoach_core::*;
        CommonParams {
            uav: UavParams {
                v_max_mps: 4.0,
                yaw_change_max_deg: 30.0,
                time_step_s: 0.5,
                body_radius_m: 0.25,
                discrete_speed_levels: 5,
            },
            lidar: LidarParams {
                num_rays: 36,
                max_range_m: 10.0,
            },
            mission: MissionParams {
                workspace_size_m: 100.0,
                capture_radius_m: 1.5,
                near_goal_distance_m: 3.0,
                near_goal_speed_mps: 1.0,
                max_steps: 800,
            },
        }
    }

    pub(crate) fn params(task: Task, density: f64) -> SimParams {
        SimParams {
            world: WorldParams {
                obstacle_density: density,
                obstacle_spacing_cells: 1,
                min_separation_m: 15.0,
                max_generation_attempts: 50,
                max_point_draws: 500,
            },
            scenario: ScenarioParams {
                task,
                num_goals: 3,
                target_speed_mps: 2.0,
            },
            battery: BatteryParams {
                capacity: 1.0,
                initial: 1.0,
                hover_rate_per_s: 0.002,
                speed_coeff_per_s_per_mps2: 0.00075,
                turn_cost_per_rad: 0.002,
            },
            reward: RewardParams {
                step_penalty: 0.01,
                obstacle_penalty_per_m: 0.5,
                safe_distance_m: 2.0,
                progress_reward_per_m: 1.0,
                goal_reward: 50.0,
                mission_reward: 200.0,
                collision_penalty: 200.0,
                battery_depletion_penalty: 200.0,
                battery_drop_threshold: 0.004,
                battery_drop_penalty: 10.0,
                near_speed_penalty_per_mps: 2.0,
            },
        }
    }

    #[test]
    fn density_is_exact_and_points_are_valid() {
        for &rho in &[0.0, 0.1, 0.2, 0.3] {
            for seed in 0..5 {
                let w = World::generate(&params(Task::MultiGoal, rho), 100, seed).unwrap();
                assert_eq!(
                    w.grid.occupied_count(),
                    (rho * 10_000.0_f64).round() as usize
                );
                let pts: Vec<_> = std::iter::once(w.start)
                    .chain(w.goals.iter().copied())
                    .chain([w.terminal])
                    .collect();
                assert_eq!(pts.len(), 5);
                for (a, p) in pts.iter().enumerate() {
                    let (i, j) = Grid::cell_of(p);
                    assert!(!w.grid.is_occupied(i, j));
                    // reachable from the start by an independent path search
                    let (si, sj) = Grid::cell_of(&w.start);
                    assert!(
                        w.grid
                            .path((si as usize, sj as usize), (i as usize, j as usize))
                            .is_some()
                    );
                    for q in &pts[..a] {
                        assert!((p - q).norm() >= 15.0);
                    }
                }
            }
        }
    }

    #[test]
    fn spaced_sites_hold_every_obstacle() {
        // Spacing 3 on a 100-cell side: sites at i, j ∈ {0, 3, …, 99}, 34 × 34 of them.
        let mut p = params(Task::MovingTarget, 0.3);
        p.world.obstacle_spacing_cells = 3;
        for seed in 0..3 {
            let w = World::generate(&p, 100, seed).unwrap();
            assert_eq!(
                w.grid.occupied_count(),
                (0.3 * 34.0 * 34.0_f64).round() as usize
            );
            for j in 0..100 {
                for i in 0..100 {
                    if w.grid.is_occupied(i, j) {
                        assert!(
                            i % 3 == 0 && j % 3 == 0,
                            "obstacle at ({i}, {j}) off the sites"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn same_seed_same_world_other_seed_other_world() {
        let p = params(Task::MovingTarget, 0.2);
        assert_eq!(
            World::generate(&p, 100, 7).unwrap(),
            World::generate(&p, 100, 7).unwrap()
        );
        assert_ne!(
            World::generate(&p, 100, 7).unwrap().grid,
            World::generate(&p, 100, 8).unwrap().grid
        );
    }

    #[test]
    fn path_is_four_connected_and_shortest() {
        // 5×5 with a wall in column 2 except at the top row.
        let mut g = Grid::empty(5);
        for j in 0..4 {
            g.set(2, j, true);
        }
        let path = g.path((0, 0), (4, 0)).unwrap();
        for w in path.windows(2) {
            let d = w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1);
            assert_eq!(d, 1);
            assert!(!g.is_occupied(w[1].0 as i64, w[1].1 as i64));
        }
        // Manhattan detour over the top: 4 right + 4 up + 4 down = 12 moves, 13 cells.
        assert_eq!(path.len(), 13);
        g.set(2, 4, true);
        assert!(g.path((0, 0), (4, 0)).is_none());
        assert_eq!(g.component((0, 0)).len(), 10);
    }

    #[test]
    fn impossible_worlds_give_a_clear_error() {
        let mut p = params(Task::MultiGoal, 0.1);
        p.world.min_separation_m = 200.0;
        p.world.max_generation_attempts = 3;
        let e = World::generate(&p, 100, 1).unwrap_err();
        assert!(e.to_string().contains("no feasible world after 3"), "{e}");
    }

    #[test]
    fn bordered_copy_matches_the_cells_of_generated_worlds() {
        // The LiDAR reads the bordered copy; every way of building a grid must keep it in step.
        for (task, rho) in [(Task::MultiGoal, 0.1), (Task::MovingTarget, 0.3)] {
            let p = params(task, rho);
            for seed in 0..3 {
                let w = World::generate(&p, 100, seed).unwrap();
                let (cells, row) = w.grid.padded();
                assert_eq!(row, 102);
                let mut occupied = 0;
                for j in -1..=100i64 {
                    for i in -1..=100i64 {
                        let b = cells[((j + 1) * 102 + i + 1) as usize];
                        assert_eq!(b, w.grid.is_occupied(i, j), "cell ({i}, {j})");
                        occupied +=
                            usize::from(b && (0..100).contains(&i) && (0..100).contains(&j));
                    }
                }
                assert_eq!(occupied, w.grid.occupied_count());
                assert!(occupied > 0);
            }
        }
    }

    /// A plain breadth-first search over `is_occupied` in (i, j) coordinates, written apart from
    /// the bordered one: same neighbour order, so the same tree, the same paths and the same
    /// component order.
    type Cell = (i64, i64);

    fn reference_bfs(g: &Grid, from: Cell) -> (Vec<Cell>, std::collections::HashMap<Cell, Cell>) {
        let mut parent = std::collections::HashMap::new();
        let mut order = vec![from];
        let mut queue = std::collections::VecDeque::from([from]);
        parent.insert(from, from);
        while let Some((i, j)) = queue.pop_front() {
            for nb in [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)] {
                if !g.is_occupied(nb.0, nb.1) && !parent.contains_key(&nb) {
                    parent.insert(nb, (i, j));
                    order.push(nb);
                    queue.push_back(nb);
                }
            }
        }
        (order, parent)
    }

    /// The tree path to `to` of `reference_bfs` from `from`, `from` first.
    fn tree_path(
        parent: &std::collections::HashMap<Cell, Cell>,
        from: Cell,
        to: Cell,
    ) -> Vec<Cell> {
        let mut path = vec![to];
        while *path.last().unwrap() != from {
            path.push(parent[path.last().unwrap()]);
        }
        path.reverse();
        path
    }

    #[test]
    fn paths_match_the_search_tree_on_random_grids_of_every_row_width() {
        // Sides below, at and across the 64-cell word of the bit rows, dense and sparse, with
        // every source's paths to a spread of cells checked against the plain search's tree.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut scratch = PathScratch::default();
        for side in [1usize, 5, 63, 64, 65, 100, 130] {
            for rho in [0.0, 0.25, 0.4] {
                let rows: Vec<Vec<bool>> = (0..side)
                    .map(|_| (0..side).map(|_| rng.random_bool(rho)).collect())
                    .collect();
                let g = Grid::from_rows(&rows).unwrap();
                // Start the marks next to their wrap: one search fits, then they start over.
                scratch.base = u32::MAX - 2 * (2 * ((side + 2) * (side + 2)) as u32 + 2) - 5;
                let free: Vec<Cell> = (0..side as i64)
                    .flat_map(|j| (0..side as i64).map(move |i| (i, j)))
                    .filter(|&(i, j)| !g.is_occupied(i, j))
                    .collect();
                for &from in free.iter().step_by(free.len() / 5 + 1) {
                    let (_, parent) = reference_bfs(&g, from);
                    for &to in free.iter().step_by(7) {
                        let got = g
                            .path_with(
                                (from.0 as usize, from.1 as usize),
                                (to.0 as usize, to.1 as usize),
                                &mut scratch,
                            )
                            .map(|p| {
                                p.into_iter()
                                    .map(|(i, j)| (i as i64, j as i64))
                                    .collect::<Vec<_>>()
                            });
                        let want = parent
                            .contains_key(&to)
                            .then(|| tree_path(&parent, from, to));
                        assert_eq!(got, want, "side {side}, ρ {rho}, {from:?} → {to:?}");
                    }
                }
                // Occupied ends and cells outside have no path.
                if let (Some(&f), Some(o)) = (
                    free.first(),
                    (0..side).find(|&i| g.is_occupied(i as i64, 0)),
                ) {
                    let f = (f.0 as usize, f.1 as usize);
                    assert!(g.path_with(f, (o, 0), &mut scratch).is_none());
                    assert!(g.path_with((o, 0), f, &mut scratch).is_none());
                    assert!(g.path_with(f, (side, 0), &mut scratch).is_none());
                }
            }
        }
    }

    #[test]
    fn paths_and_components_match_a_plain_search_on_generated_worlds() {
        for (task, rho) in [
            (Task::MovingTarget, 0.1),
            (Task::MovingTarget, 0.3),
            (Task::MultiGoal, 0.2),
        ] {
            let p = params(task, rho);
            for seed in 0..2 {
                let w = World::generate(&p, 100, seed).unwrap();
                let (si, sj) = Grid::cell_of(&w.start);
                let (order, parent) = reference_bfs(&w.grid, (si, sj));
                let want: Vec<u32> = order.iter().map(|&(i, j)| (j * 100 + i) as u32).collect();
                assert_eq!(w.grid.component((si as usize, sj as usize)), want);
                let mut scratch = PathScratch::default();
                for &to in order.iter().step_by(97) {
                    let mut expect = vec![to];
                    while *expect.last().unwrap() != (si, sj) {
                        expect.push(parent[expect.last().unwrap()]);
                    }
                    expect.reverse();
                    let got = w
                        .grid
                        .path_with(
                            (si as usize, sj as usize),
                            (to.0 as usize, to.1 as usize),
                            &mut scratch,
                        )
                        .unwrap();
                    let got: Vec<(i64, i64)> =
                        got.into_iter().map(|(i, j)| (i as i64, j as i64)).collect();
                    assert_eq!(got, expect, "seed {seed}, ρ {rho}, to {to:?}");
                }
                // An occupied cell is unreachable.
                let blocked = (0..100usize)
                    .flat_map(|j| (0..100usize).map(move |i| (i, j)))
                    .find(|&(i, j)| w.grid.is_occupied(i as i64, j as i64))
                    .unwrap();
                assert!(
                    w.grid
                        .path_with((si as usize, sj as usize), blocked, &mut scratch)
                        .is_none()
                );
            }
        }
    }
}
