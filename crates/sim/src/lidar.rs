//! Exact planar LiDAR by grid traversal (Amanatides & Woo): each ray walks the cells it crosses
//! in order and stops at the boundary of the first occupied cell (or of the workspace, whose
//! outside is occupied), so the range is exact up to floating-point rounding, with no sampling
//! step. Ranges are capped at R_max. A scan walks 12 rays at a time in AVX2 lanes where the CPU
//! has them (each lane doing exactly the one-ray walk's comparisons and additions, so the ranges
//! are the same bit for bit on every CPU).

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
fn cast_from_free_cell(
    grid: &Grid,
    origin: &Point2<f64>,
    (i, j): (i64, i64),
    dx: f64,
    dy: f64,
    max_range: f64,
) -> f64 {
    let (step_i, t_next_x, dt_x) = axis(origin.x, i, dx);
    let (step_j, t_next_y, dt_y) = axis(origin.y, j, dy);
    // Walk the bordered grid by linear offsets: the occupied border ends every ray that leaves
    // the workspace, so the index never leaves the array.
    let (cells, w) = grid.padded();
    let at = grid.padded_index(i as usize, j as usize) as i64;
    walk_cells(
        cells,
        at,
        (step_i, step_j * w as i64),
        (t_next_x, t_next_y),
        (dt_x, dt_y),
        max_range,
    )
}

/// The cell-by-cell walk from linear offset `at` of the bordered grid, stepping by `di` / `dj`
/// across the next x / y boundary; returns the range.
#[inline]
fn walk_cells(
    cells: &[bool],
    mut at: i64,
    (di, dj): (i64, i64),
    (mut t_next_x, mut t_next_y): (f64, f64),
    (dt_x, dt_y): (f64, f64),
    max_range: f64,
) -> f64 {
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

/// Rays traced side by side: three groups of four 64-bit lanes, stepped in one loop so that
/// each group's latency hides behind the others' work.
const LANES: usize = 12;
const _: () = assert!(
    LANES == 3 * 4,
    "WalkV3 steps exactly three groups of four lanes"
);

/// The traversal state of [`LANES`] rays, stepped in lockstep without branches: each lane makes
/// exactly the comparisons and additions of [`cast_from_free_cell`]'s loop, in the same order, so
/// its range is that loop's bit for bit.
#[derive(Default)]
struct Lanes {
    t_next_x: [f64; LANES],
    t_next_y: [f64; LANES],
    dt_x: [f64; LANES],
    dt_y: [f64; LANES],
    at: [i64; LANES],
    di: [i64; LANES],
    dj: [i64; LANES],
    active: [bool; LANES],
    range: [f64; LANES],
}

impl Lanes {
    /// Steps every active lane until all have stopped: AVX2 where the CPU has it, else lane by
    /// lane with [`cast_from_free_cell`]'s loop.
    fn walk(&mut self, cells: &[bool], max_range: f64, isa: Isa) {
        #[cfg(target_arch = "x86_64")]
        if let Some(simd) = isa.0 {
            pulp::Simd::vectorize(
                simd,
                WalkV3 {
                    simd,
                    lanes: self,
                    cells,
                    max_range,
                },
            );
            return;
        }
        for l in 0..LANES {
            if self.active[l] {
                self.range[l] = walk_cells(
                    cells,
                    self.at[l],
                    (self.di[l], self.dj[l]),
                    (self.t_next_x[l], self.t_next_y[l]),
                    (self.dt_x[l], self.dt_y[l]),
                    max_range,
                );
            }
        }
    }
}

/// [`Lanes::walk`] in AVX2 registers, one ray per 64-bit lane.
#[cfg(target_arch = "x86_64")]
struct WalkV3<'a> {
    simd: pulp::x86::V3,
    lanes: &'a mut Lanes,
    cells: &'a [bool],
    max_range: f64,
}

/// Four rays in AVX2 registers (one group of [`Lanes`]).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Quad {
    t_next_x: pulp::f64x4,
    t_next_y: pulp::f64x4,
    dt_x: pulp::f64x4,
    dt_y: pulp::f64x4,
    at: pulp::i64x4,
    di: pulp::i64x4,
    dj: pulp::i64x4,
    active: pulp::m64x4,
    range: pulp::f64x4,
}

#[cfg(target_arch = "x86_64")]
impl Quad {
    /// Lanes `4q .. 4q + 4` of `l`.
    #[inline(always)]
    fn load(simd: pulp::x86::V3, l: &Lanes, q: usize) -> Self {
        use pulp::cast;
        let f = |a: &[f64; LANES]| cast([a[4 * q], a[4 * q + 1], a[4 * q + 2], a[4 * q + 3]]);
        let i = |a: &[i64; LANES]| cast([a[4 * q], a[4 * q + 1], a[4 * q + 2], a[4 * q + 3]]);
        let active = [
            l.active[4 * q],
            l.active[4 * q + 1],
            l.active[4 * q + 2],
            l.active[4 * q + 3],
        ];
        let active: [i64; 4] = [
            i64::from(active[0]),
            i64::from(active[1]),
            i64::from(active[2]),
            i64::from(active[3]),
        ];
        Self {
            t_next_x: f(&l.t_next_x),
            t_next_y: f(&l.t_next_y),
            dt_x: f(&l.dt_x),
            dt_y: f(&l.dt_y),
            at: i(&l.at),
            di: i(&l.di),
            dj: i(&l.dj),
            active: simd.cmp_lt_i64x4(simd.splat_i64x4(0), cast(active)),
            range: f(&l.range),
        }
    }

    /// One traversal step of the four rays. A stopped lane keeps its range but walks on (off the
    /// grid, where every cell reads as occupied): its position then never waits for the lookups.
    #[inline(always)]
    fn step(&mut self, simd: pulp::x86::V3, cells: &[bool], max_range: pulp::f64x4) {
        use pulp::cast;
        let zero = simd.splat_i64x4(0);
        let take_x = simd.cmp_lt_f64x4(self.t_next_x, self.t_next_y);
        let t = simd.select_f64x4(take_x, self.t_next_x, self.t_next_y);
        self.at = simd.wrapping_add_i64x4(self.at, simd.select_i64x4(take_x, self.di, self.dj));
        self.t_next_x = simd.select_f64x4(
            take_x,
            simd.add_f64x4(self.t_next_x, self.dt_x),
            self.t_next_x,
        );
        self.t_next_y = simd.select_f64x4(
            take_x,
            self.t_next_y,
            simd.add_f64x4(self.t_next_y, self.dt_y),
        );
        let cell: [i64; 4] = cast(self.at);
        let seen = |c: i64| i64::from(cells.get(c as usize).copied().unwrap_or(true));
        let occupied = [seen(cell[0]), seen(cell[1]), seen(cell[2]), seen(cell[3])];
        let occupied = simd.cmp_lt_i64x4(zero, cast(occupied));
        let beyond = simd.cmp_ge_f64x4(t, max_range);
        let stop = simd.and_m64x4(self.active, simd.or_m64x4(beyond, occupied));
        self.range = simd.select_f64x4(stop, simd.select_f64x4(beyond, max_range, t), self.range);
        self.active = simd.andnot_m64x4(stop, self.active);
    }

    #[inline(always)]
    fn any_active(&self, simd: pulp::x86::V3) -> bool {
        simd.avx._mm256_movemask_pd(pulp::cast(self.active)) != 0
    }
}

#[cfg(target_arch = "x86_64")]
impl pulp::WithSimd for WalkV3<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let (simd, l, cells) = (self.simd, self.lanes, self.cells);
        let max_range = simd.splat_f64x4(self.max_range);
        // Independent groups in one iteration hide each other's latency.
        let mut q = [
            Quad::load(simd, l, 0),
            Quad::load(simd, l, 1),
            Quad::load(simd, l, 2),
        ];
        loop {
            let mut busy = false;
            for g in &mut q {
                if g.any_active(simd) {
                    g.step(simd, cells, max_range);
                    busy = true;
                }
            }
            if !busy {
                break;
            }
        }
        for (k, g) in q.iter().enumerate() {
            l.range[4 * k..4 * k + 4].copy_from_slice(&pulp::cast::<_, [f64; 4]>(g.range));
        }
    }
}

/// The vector unit found at construction (AVX2 or none): detected once, not per scan.
#[derive(Debug, Clone, Copy)]
struct Isa(#[cfg(target_arch = "x86_64")] Option<pulp::x86::V3>);

impl Isa {
    fn detect() -> Self {
        Self(
            #[cfg(target_arch = "x86_64")]
            pulp::x86::V3::try_new(),
        )
    }

    /// The portable path, whatever the CPU (tests).
    #[cfg(test)]
    fn none() -> Self {
        Self(
            #[cfg(target_arch = "x86_64")]
            None,
        )
    }
}

/// A LiDAR with N rays (bearing layout of `sarcoach_core::lidar`) and range cap.
#[derive(Debug, Clone)]
pub struct Lidar {
    cos: Vec<f64>,
    sin: Vec<f64>,
    max_range: f64,
    isa: Isa,
}

impl Lidar {
    /// A LiDAR of `num_rays` rays capped at `max_range` m.
    pub fn new(num_rays: usize, max_range: f64) -> Self {
        let (cos, sin) = (0..num_rays)
            .map(|k| {
                let b = lidar::bearing(k, num_rays);
                (b.cos(), b.sin())
            })
            .unzip();
        Self {
            cos,
            sin,
            max_range,
            isa: Isa::detect(),
        }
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
        let (cells, w) = grid.padded();
        let w = w as i64;
        let origin_at = grid.padded_index(cell.0 as usize, cell.1 as usize) as i64;
        let max_range = self.max_range;
        for (group, rays) in out[..n].chunks_mut(LANES).enumerate() {
            // Set-up per ray (inactive padding lanes past the last ray never step).
            let mut lanes = Lanes::default();
            for l in 0..rays.len() {
                let k = group * LANES + l;
                // World direction = heading rotated by the body bearing.
                let dx = ch * self.cos[k] - sh * self.sin[k];
                let dy = sh * self.cos[k] + ch * self.sin[k];
                let (step_i, t_next_x, dt_x) = axis(position.x, cell.0, dx);
                let (step_j, t_next_y, dt_y) = axis(position.y, cell.1, dy);
                lanes.t_next_x[l] = t_next_x;
                lanes.t_next_y[l] = t_next_y;
                lanes.dt_x[l] = dt_x;
                lanes.dt_y[l] = dt_y;
                lanes.di[l] = step_i;
                lanes.dj[l] = step_j * w;
                lanes.at[l] = origin_at;
                lanes.active[l] = true;
            }
            lanes.walk(cells, max_range, self.isa);
            rays.copy_from_slice(&lanes.range[..rays.len()]);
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

    /// A `side × side` grid with `obstacles` cells set at random (repeats allowed) and the
    /// generator, for drawing poses next.
    fn random_grid(seed: u64, side: usize, obstacles: usize) -> (Grid, rand_chacha::ChaCha8Rng) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut g = Grid::empty(side);
        for _ in 0..obstacles {
            g.set(rng.random_range(0..side), rng.random_range(0..side), true);
        }
        (g, rng)
    }

    #[test]
    fn scan_equals_one_cast_per_ray_bit_for_bit() {
        use rand::Rng;
        let (g, mut rng) = random_grid(7, 30, 200);
        // Ray counts that fill the vector lanes exactly, leave lanes idle, or fill no group.
        for (n, lidar) in [36, 37, 5, 1].map(|n| (n, Lidar::new(n, 10.0))) {
            for _ in 0..2000 {
                let p = Point2::new(rng.random_range(-1.0..31.0), rng.random_range(-1.0..31.0));
                let h: f64 = rng.random_range(-PI..PI);
                let r = lidar.scan(&g, &p, h);
                let (sh, ch) = h.sin_cos();
                for (k, rk) in r.iter().enumerate() {
                    let (dx, dy) = (
                        ch * lidar.cos[k] - sh * lidar.sin[k],
                        sh * lidar.cos[k] + ch * lidar.sin[k],
                    );
                    assert_eq!(
                        rk.to_bits(),
                        cast(&g, &p, dx, dy, 10.0).to_bits(),
                        "ray {k} of {n} at {p:?}, heading {h}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_scalar_fallback_scans_like_the_vector_walk() {
        use rand::Rng;
        let (g, mut rng) = random_grid(11, 40, 160);
        let vector = Lidar::new(36, 10.0);
        let scalar = Lidar {
            isa: Isa::none(),
            ..vector.clone()
        };
        for _ in 0..500 {
            let p = Point2::new(rng.random_range(0.0..40.0), rng.random_range(0.0..40.0));
            let h: f64 = rng.random_range(-PI..PI);
            let (a, b) = (vector.scan(&g, &p, h), scalar.scan(&g, &p, h));
            assert_eq!(
                a.iter().map(|r| r.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|r| r.to_bits()).collect::<Vec<_>>(),
                "at {p:?}, heading {h}"
            );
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
