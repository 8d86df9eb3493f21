//! Swept collision of the vehicle's disk against obstacle cells and the workspace edge.
//!
//! Over one step the disk's centre moves in a straight line from `a` to `b`, so the region it
//! sweeps is the capsule `{x : dist(x, [a, b]) ≤ r}`. The motion collides when the capsule
//! overlaps an occupied cell, i.e. when the distance between the segment and some occupied cell
//! (a closed unit square) is below `r`; touching (distance exactly `r`) is not a collision. The
//! segment–square distance is computed exactly: zero when they intersect, otherwise the smallest
//! of the endpoint–square and corner–segment distances (for disjoint convex polygons in the plane
//! the minimum is attained at a vertex of one of them). Since the whole segment is tested, no
//! speed can carry the disk through a cell. The first contact along the segment is found by
//! bisection on the same exact test.

use crate::world::Grid;
use nalgebra::{Point2, Vector2};

/// Bisection steps for the contact fraction (2⁻⁴⁸ of a step: far below any physical scale).
const CONTACT_BISECTION_STEPS: u32 = 48;

/// Squared distance from `p` to the closed axis-aligned box `[lo, hi]`.
#[inline]
fn point_box_d2(p: &Point2<f64>, lo: &Point2<f64>, hi: &Point2<f64>) -> f64 {
    let dx = (lo.x - p.x).max(0.0).max(p.x - hi.x);
    let dy = (lo.y - p.y).max(0.0).max(p.y - hi.y);
    dx * dx + dy * dy
}

/// Squared distance from `q` to the segment `[a, b]`.
#[inline]
fn point_segment_d2(q: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((q - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - q).norm_squared()
}

/// Whether the segment `[a, b]` intersects the closed box `[lo, hi]` (Liang–Barsky clipping).
fn segment_hits_box(a: &Point2<f64>, b: &Point2<f64>, lo: &Point2<f64>, hi: &Point2<f64>) -> bool {
    let d: Vector2<f64> = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-d.x, a.x - lo.x),
        (d.x, hi.x - a.x),
        (-d.y, a.y - lo.y),
        (d.y, hi.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Exact distance between the segment `[a, b]` and the box `[lo, hi]`.
pub fn segment_box_distance(
    a: &Point2<f64>,
    b: &Point2<f64>,
    lo: &Point2<f64>,
    hi: &Point2<f64>,
) -> f64 {
    if segment_hits_box(a, b, lo, hi) {
        return 0.0;
    }
    let corners = [*lo, Point2::new(hi.x, lo.y), *hi, Point2::new(lo.x, hi.y)];
    let mut d2 = point_box_d2(a, lo, hi).min(point_box_d2(b, lo, hi));
    for c in &corners {
        d2 = d2.min(point_segment_d2(c, a, b));
    }
    d2.sqrt()
}

/// Whether a disk of `radius` moving from `a` to `b` overlaps any occupied cell on the way.
pub fn sweep_hits(grid: &Grid, a: &Point2<f64>, b: &Point2<f64>, radius: f64) -> bool {
    let i0 = (a.x.min(b.x) - radius).floor() as i64;
    let i1 = (a.x.max(b.x) + radius).floor() as i64;
    let j0 = (a.y.min(b.y) - radius).floor() as i64;
    let j1 = (a.y.max(b.y) + radius).floor() as i64;
    for j in j0..=j1 {
        for i in i0..=i1 {
            if !grid.is_occupied(i, j) {
                continue;
            }
            let lo = Point2::new(i as f64, j as f64);
            let hi = Point2::new(lo.x + 1.0, lo.y + 1.0);
            if segment_box_distance(a, b, &lo, &hi) < radius {
                return true;
            }
        }
    }
    false
}

/// First contact of the disk moving from `a` to `b`: `None` if the whole motion is free,
/// otherwise the largest fraction `s ∈ [0, 1)` of the motion known to be free (the disk touches
/// an obstacle just after `a + s·(b − a)`).
pub fn first_contact(grid: &Grid, a: &Point2<f64>, b: &Point2<f64>, radius: f64) -> Option<f64> {
    if !sweep_hits(grid, a, b, radius) {
        return None;
    }
    if sweep_hits(grid, a, a, radius) {
        return Some(0.0);
    }
    let d = b - a;
    let (mut free, mut hit) = (0.0_f64, 1.0_f64);
    for _ in 0..CONTACT_BISECTION_STEPS {
        let mid = 0.5 * (free + hit);
        if sweep_hits(grid, a, &(a + d * mid), radius) {
            hit = mid;
        } else {
            free = mid;
        }
    }
    Some(free)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_by_hand() {
        let lo = Point2::new(0.0, 0.0);
        let hi = Point2::new(1.0, 1.0);
        // Parallel segment above the box at height 1.5: distance 0.5.
        assert!(
            (segment_box_distance(&Point2::new(-3.0, 1.5), &Point2::new(3.0, 1.5), &lo, &hi) - 0.5)
                .abs()
                < 1e-12
        );
        // Diagonal passing the corner (1,1): line x + y = 3 → distance √2/2... from (1,1): |1+1−3|/√2.
        let d = segment_box_distance(&Point2::new(3.0, 0.0), &Point2::new(0.0, 3.0), &lo, &hi);
        assert!((d - 1.0 / 2f64.sqrt()).abs() < 1e-12);
        // Crossing the box: 0.
        assert_eq!(
            segment_box_distance(&Point2::new(-1.0, 0.5), &Point2::new(2.0, 0.5), &lo, &hi),
            0.0
        );
        // Endpoint closest: segment ending at (2, 0.5) pointing away.
        assert!(
            (segment_box_distance(&Point2::new(2.0, 0.5), &Point2::new(5.0, 0.5), &lo, &hi) - 1.0)
                .abs()
                < 1e-12
        );
    }

    #[test]
    fn fast_motion_through_a_single_cell_is_caught() {
        let mut g = Grid::empty(20);
        g.set(10, 10, true);
        // 8 m in one step straight through the cell: both endpoints are far from it.
        let a = Point2::new(6.5, 10.5);
        let b = Point2::new(14.5, 10.5);
        assert!(sweep_hits(&g, &a, &b, 0.25));
        let s = first_contact(&g, &a, &b, 0.25).unwrap();
        // Contact when the disk's front reaches x = 10: centre at 9.75 → s = 3.25 / 8.
        assert!((s - 3.25 / 8.0).abs() < 1e-9, "{s}");
        // Passing just beside it (gap of 0.26 > r) is free.
        let a = Point2::new(6.5, 11.26);
        let b = Point2::new(14.5, 11.26);
        assert!(first_contact(&g, &a, &b, 0.25).is_none());
    }

    #[test]
    fn workspace_edge_counts_as_obstacle() {
        let g = Grid::empty(20);
        assert!(sweep_hits(
            &g,
            &Point2::new(1.0, 5.0),
            &Point2::new(0.2, 5.0),
            0.25
        ));
        assert!(!sweep_hits(
            &g,
            &Point2::new(1.0, 5.0),
            &Point2::new(0.3, 5.0),
            0.25
        ));
        assert!(sweep_hits(
            &g,
            &Point2::new(19.0, 19.0),
            &Point2::new(19.9, 19.0),
            0.25
        ));
    }
}
