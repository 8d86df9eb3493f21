//! The moving target's deterministic motion policy (§IV-A: "a deterministic motion policy with
//! scheduled speeds v_tar ∈ {1, 2, 3}, updated synchronously with the UAV").
//!
//! **Waypoint patrol.** The target walks shortest 4-connected paths through free cells, from cell
//! centre to cell centre, at a constant `v_tar · Δt` metres per step. When it reaches its waypoint
//! it draws the next one uniformly from the cells reachable from the UAV's start (its own ChaCha8
//! stream, seeded from the episode seed) and plans a breadth-first shortest path to it. A segment
//! between the centres of two edge-adjacent free cells lies inside their union, so the target never
//! enters an obstacle, and it always stays where the UAV can reach it.

use crate::world::{Grid, PathScratch, World};
use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// ChaCha stream of the target (stream 0 is the world's).
const TARGET_STREAM: u64 = 1;

/// Moving target state.
#[derive(Debug, Clone)]
pub struct Target {
    position: Point2<f64>,
    path: VecDeque<Point2<f64>>,
    rng: ChaCha8Rng,
    step_length: f64,
    scratch: PathScratch,
}

impl Target {
    /// The target at the world's target start for episode `seed`, moving `step_length` m per step.
    pub fn new(world: &World, seed: u64, step_length: f64) -> Self {
        Self::with_scratch(world, seed, step_length, PathScratch::default())
    }

    /// [`Target::new`] reusing the search buffers of an earlier target (they hold nothing that
    /// changes a path, only allocations).
    pub fn with_scratch(world: &World, seed: u64, step_length: f64, scratch: PathScratch) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(TARGET_STREAM);
        Self {
            position: world.target_start,
            path: VecDeque::new(),
            rng,
            step_length,
            scratch,
        }
    }

    /// The target's search buffers, for the next episode's target.
    pub fn into_scratch(self) -> PathScratch {
        self.scratch
    }

    /// Current position.
    pub fn position(&self) -> Point2<f64> {
        self.position
    }

    /// Advances the target by one step.
    pub fn advance(&mut self, world: &World) {
        let mut remaining = self.step_length;
        // A bound on replans per step: a leg is at least one cell long, so a step of length L
        // needs at most ⌈L⌉ + 1 of them; it also stops a target with nowhere to go.
        let mut replans = self.step_length.ceil() as usize + 2;
        while remaining > 0.0 {
            let Some(next) = self.path.front().copied() else {
                if replans == 0 || !self.plan(world) {
                    return;
                }
                replans -= 1;
                continue;
            };
            let to_next = next - self.position;
            let d = to_next.norm();
            if d <= remaining {
                self.position = next;
                remaining -= d;
                self.path.pop_front();
            } else {
                self.position += to_next * (remaining / d);
                remaining = 0.0;
            }
        }
    }

    /// Draws a waypoint and plans the path to it. `false` when the target cannot move.
    fn plan(&mut self, world: &World) -> bool {
        let cells = &world.reachable;
        if cells.len() < 2 {
            return false;
        }
        let side = world.grid.side();
        let (i, j) = Grid::cell_of(&self.position);
        let here = (i as usize, j as usize);
        let mut pick = cells[self.rng.random_range(0..cells.len())] as usize;
        if (pick % side, pick / side) == here {
            pick = cells
                [(cells.iter().position(|&c| c as usize == pick).unwrap_or(0) + 1) % cells.len()]
                as usize;
        }
        match world
            .grid
            .path_with(here, (pick % side, pick / side), &mut self.scratch)
        {
            Some(path) => {
                self.path = path
                    .into_iter()
                    .skip(1)
                    .map(|(a, b)| Grid::centre(a, b))
                    .collect();
                !self.path.is_empty()
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Task;

    #[test]
    fn target_moves_at_its_speed_through_free_space_only() {
        let p = crate::world::tests::params(Task::MovingTarget, 0.3);
        for seed in 0..4 {
            let w = World::generate(&p, 100, seed).unwrap();
            let mut t = Target::new(&w, seed, 1.5);
            let mut prev = t.position();
            let mut total = 0.0;
            for _ in 0..400 {
                t.advance(&w);
                let now = t.position();
                let d = (now - prev).norm();
                // Never more than the step length (corners shorten the chord), never stuck long.
                assert!(d <= 1.5 + 1e-9);
                total += d;
                // The target's point is always in a free cell, and the chord between two
                // positions stays in free cells (checked at fine resolution).
                for k in 0..=20 {
                    let q = prev + (now - prev) * (k as f64 / 20.0);
                    let (i, j) = Grid::cell_of(&q);
                    assert!(
                        !w.grid.is_occupied(i, j),
                        "seed {seed}: target in an obstacle at {q}"
                    );
                }
                prev = now;
            }
            assert!(
                total > 0.9 * 1.5 * 400.0 * 0.5,
                "target barely moved: {total}"
            );
            // Deterministic: a second target with the same seed follows the same positions.
            let mut a = Target::new(&w, seed, 1.5);
            let mut b = Target::new(&w, seed, 1.5);
            for _ in 0..100 {
                a.advance(&w);
                b.advance(&w);
                assert_eq!(a.position(), b.position());
            }
        }
    }
}
