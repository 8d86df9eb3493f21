//! Exact planar LiDAR by grid traversal (Amanatides & Woo): each ray walks the cells it crosses
//! in order and stops at the boundary of the first occupied cell (or of the workspace, whose
//! outside is occupied), so the range is exact up to floating-point rounding, with no sampling
//! step. Ranges are capped at R_max.

use crate::world::Grid;
use nalgebra::Point2;
use sarcoach_core::lidar;

/// Distance from `origin` along the unit direction `(dx, dy)` to the first occupied cell
/// boundary, capped at `max_range`. 0 when `origin` is inside an occupied cell.
pub fn cast(grid: &Grid, origin: &Point2<f64>, dx: f64, dy: f64, max_range: f64) -> f64 {
    let (i, j) = Grid::cell_of(origin);
    if grid.is_occupied(i, j) {
        return 0.0;
    }
    cast_from_free_cell(grid, origin, (i, j), dx, dy, max_range)
}

/// [`cast`] from `origin` in the free cell `cell` (found once per scan, not once per ray).
#[inline]
fn cast_from_free_cell(grid: &Grid, origin: &Point2<f64>, (i, j): (i64, i64), dx: f64, dy: f64, max_range: f64) -> f64 {
    let (step_i, mut t_next_x, dt_x) = axis(origin.x, i, dx);
    let (step_j, mut t_next_y, dt_y) = axis(origin.y, j, dy);
    // Walk the bordered grid by linear offsets: the occupied border ends every ray that leaves
    // the workspace, so the index never leaves the array.
    let (cells, w) = grid.padded();
    let w = w as i64;
    let mut at = (j + 1) * w + i + 1;
    let (di, dj) = (step_i, step_j * w);
    loop {
        let t = if t_next_x < t_next_y {
            at += di;
            let t = t_next_x;
            t_next_x += dt_x;
            t
        } else {
            at += dj;
            let t = t_next_y;
            t_next_y += dt_y;
            t
        };
        if t >= max_range {
            return max_range;
        }
        if cells.get(at as usize).copied().unwrap_or(true) {
            return t;
        }
    }
}

/// Per-axis DDA set-up: cell step, distance to the first boundary, distance between boundaries.
#[inline]
fn axis(origin: f64, cell: i64, d: f64) -> (i64, f64, f64) {
    if d > 0.0 {
        (1, ((cell + 1) as f64 - origin) / d, 1.0 / d)
    } else if d < 0.0 {
        (-1, (origin - cell as f64) / -d, -1.0 / d)
    } else {
        (0, f64::INFINITY, f64::INFINITY)
    }
}

/// A LiDAR with N rays (bearing layout of `sarcoach_core::lidar`) and range cap.
#[derive(Debug, Clone)]
pub struct Lidar {
    cos: Vec<f64>,
    sin: Vec<f64>,
    max_range: f64,
}

impl Lidar {
    /// A LiDAR of `num_rays` rays capped at `max_range` m.
    pub fn new(num_rays: usize, max_range: f64) -> Self {
        let (cos, sin) = (0..num_rays).map(|k| {
            let b = lidar::bearing(k, num_rays);
            (b.cos(), b.sin())
        }).unzip();
        Self { cos, sin, max_range }
    }

    /// Number of rays.
    pub fn num_rays(&self) -> usize {
        self.cos.len()
    }

    /// Fills `out` (length N) with the ranges seen from pose `(position, heading)`.
    pub fn scan_into(&self, grid: &Grid, position: &Point2<f64>, heading: f64, out: &mut [f64]) {
        let n = self.cos.len().min(out.len());
        let cell = Grid::cell_of(position);
        if grid.is_occupied(cell.0, cell.1) {
            out[..n].fill(0.0);
            return;
        }
        let (sh, ch) = heading.sin_cos();
        for (k, r) in out.iter_mut().enumerate().take(n) {
            // World direction = heading rotated by the body bearing.
            let dx = ch * self.cos[k] - sh * self.sin[k];
            let dy = sh * self.cos[k] + ch * self.sin[k];
            *r = cast_from_free_cell(grid, position, cell, dx, dy, self.max_range);
        }
    }

    /// The ranges seen from a pose.
    pub fn scan(&self, grid: &Grid, position: &Point2<f64>, heading: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.num_rays()];
        self.scan_into(grid, position, heading, &mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn hand_computed_ranges() {
        let mut g = Grid::empty(20);
        g.set(10, 5, true); // cell [10,11]×[5,6]
        let p = Point2::new(5.5, 5.5);
        // +x: boundary at x = 10 → 4.5
        assert!((cast(&g, &p, 1.0, 0.0, 10.0) - 4.5).abs() < 1e-12);
        // −x: workspace edge at x = 0 → 5.5
        assert!((cast(&g, &p, -1.0, 0.0, 10.0) - 5.5).abs() < 1e-12);
        // +y: edge at 20 → 14.5, capped at 10
        assert_eq!(cast(&g, &p, 0.0, 1.0, 10.0), 10.0);
        // 45° up-right from (7.3, 2.5): y = x − 4.8 meets x = 10 at y = 5.2, the obstacle's
        // left face → (10 − 7.3)·√2.
        let q = Point2::new(7.3, 2.5);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((cast(&g, &q, s, s, 10.0) - 2.7 * 2f64.sqrt()).abs() < 1e-9);
        // Inside an obstacle: 0.
        assert_eq!(cast(&g, &Point2::new(10.5, 5.5), 1.0, 0.0, 10.0), 0.0);
    }

    #[test]
    fn scan_equals_one_cast_per_ray_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut g = Grid::empty(30);
        for _ in 0..200 {
            g.set(rng.random_range(0..30), rng.random_range(0..30), true);
        }
        let lidar = Lidar::new(36, 10.0);
        for _ in 0..2000 {
            let p = Point2::new(rng.random_range(-1.0..31.0), rng.random_range(-1.0..31.0));
            let h: f64 = rng.random_range(-PI..PI);
            let r = lidar.scan(&g, &p, h);
            let (sh, ch) = h.sin_cos();
            for k in 0..36 {
                let (dx, dy) = (ch * lidar.cos[k] - sh * lidar.sin[k], sh * lidar.cos[k] + ch * lidar.sin[k]);
                assert_eq!(r[k].to_bits(), cast(&g, &p, dx, dy, 10.0).to_bits(), "ray {k} at {p:?}, heading {h}");
            }
        }
    }

    #[test]
    fn scan_layout_follows_heading() {
        let mut g = Grid::empty(20);
        g.set(10, 5, true);
        let lidar = Lidar::new(36, 10.0);
        let p = Point2::new(5.5, 5.5);
        // Heading +y: the obstacle at +x is at body bearing −90° = ray 27.
        let r = lidar.scan(&g, &p, FRAC_PI_2);
        assert!((r[27] - 4.5).abs() < 1e-9);
        // Heading −x: the obstacle is behind, ray 18; the west edge (5.5) is ray 0.
        let r = lidar.scan(&g, &p, PI);
        assert!((r[18] - 4.5).abs() < 1e-9);
        assert!((r[0] - 5.5).abs() < 1e-9);
    }
}
