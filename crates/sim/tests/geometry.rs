//! Property tests of the exact geometry against parry2d as an independent implementation:
//! the grid-traversal LiDAR against parry2d ray casts, and the swept-disk collision test against
//! parry2d distance queries along the motion (no tunnelling at v_max).

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    missing_docs,
    clippy::needless_range_loop
)]

use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query::{self, Ray, RayCast};
use parry2d_f64::shape::{Ball, Compound, Cuboid, SharedShape};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sarcoach_core::Point2;
use sarcoach_sim::Grid;
use sarcoach_sim::collision;
use sarcoach_sim::lidar::Lidar;

const SIDE: usize = 40;

fn random_grid(seed: u64, density: f64) -> Grid {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rows: Vec<Vec<bool>> = (0..SIDE)
        .map(|_| (0..SIDE).map(|_| rng.random::<f64>() < density).collect())
        .collect();
    Grid::from_rows(&rows).unwrap()
}

/// Every occupied cell as a parry cuboid, plus four thick walls outside the workspace.
fn parry_world(g: &Grid) -> Compound {
    let mut shapes = Vec::new();
    for j in 0..SIDE as i64 {
        for i in 0..SIDE as i64 {
            if g.is_occupied(i, j) {
                shapes.push((
                    Pose::translation(i as f64 + 0.5, j as f64 + 0.5),
                    SharedShape::cuboid(0.5, 0.5),
                ));
            }
        }
    }
    let n = SIDE as f64;
    for (x, y, hx, hy) in [
        (-5.0, n / 2.0, 5.0, n),
        (n + 5.0, n / 2.0, 5.0, n),
        (n / 2.0, -5.0, n, 5.0),
        (n / 2.0, n + 5.0, n, 5.0),
    ] {
        shapes.push((Pose::translation(x, y), SharedShape::cuboid(hx, hy)));
    }
    Compound::new(shapes)
}

fn free_point(g: &Grid, rng: &mut ChaCha8Rng, margin: f64) -> Point2<f64> {
    loop {
        let p = Point2::new(
            rng.random_range(0.0..SIDE as f64),
            rng.random_range(0.0..SIDE as f64),
        );
        if !collision::sweep_hits(g, &p, &p, margin) {
            return p;
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn lidar_matches_parry_ray_casts(seed in any::<u64>(), density in 0.0f64..0.4, heading in -3.2f64..3.2) {
        let g = random_grid(seed, density);
        let world = parry_world(&g);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xA5A5);
        let p = free_point(&g, &mut rng, 1e-3);
        let lidar = Lidar::new(36, 10.0);
        let ours = lidar.scan(&g, &p, heading);
        for (k, r) in ours.iter().enumerate() {
            let b = heading + k as f64 * std::f64::consts::TAU / 36.0;
            let ray = Ray::new(Vector::new(p.x, p.y), Vector::new(b.cos(), b.sin()));
            let theirs = world.cast_local_ray(&ray, 10.0, true).unwrap_or(10.0);
            prop_assert!((r - theirs).abs() <= 1e-4, "ray {k} at {p}: ours {r}, parry {theirs}");
        }
    }

    #[test]
    fn swept_collision_matches_parry_and_never_tunnels(seed in any::<u64>(), density in 0.05f64..0.4, heading in -3.2f64..3.2) {
        let g = random_grid(seed, density);
        let world = parry_world(&g);
        let radius = 0.25;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5A5A);
        let a = free_point(&g, &mut rng, radius + 1e-6);
        // v_max · Δt = 4 m/s · 0.5 s = 2 m; also far longer hops, to stress tunnelling.
        for travel in [2.0, 6.0] {
            let b = Point2::new(a.x + travel * heading.cos(), a.y + travel * heading.sin());
            let ball = Ball::new(radius);
            let dist_at = |s: f64| {
                let c = a + (b - a) * s;
                query::distance(&Pose::translation(c.x, c.y), &ball, &Pose::identity(), &world).unwrap().distance
            };
            // Independent oracle: parry's distance from the disk to the obstacles, sampled densely
            // along the motion (1 mm spacing at most).
            let samples = (travel * 1000.0) as usize;
            let first_hit = (0..=samples).map(|k| k as f64 / samples as f64).find(|&s| dist_at(s) == 0.0);
            match collision::first_contact(&g, &a, &b, radius) {
                None => prop_assert!(first_hit.is_none(), "missed a hit at fraction {first_hit:?}"),
                Some(s) => {
                    // At the reported contact the disk is within 1e-6 m of touching ...
                    prop_assert!(dist_at(s) <= 1e-6, "distance at contact {}", dist_at(s));
                    // ... and no earlier sample was in contact.
                    if let Some(h) = first_hit { prop_assert!(h >= s - 1e-3); }
                }
            }
        }
    }
}

#[test]
fn cuboid_sanity_of_the_oracle() {
    // The oracle itself: a unit cuboid at (0.5, 0.5) seen from (3, 0.5) along −x is 2 m away.
    let c = Cuboid::new(Vector::new(0.5, 0.5));
    let ray = Ray::new(Vector::new(2.5, 0.0), Vector::new(-1.0, 0.0));
    assert!((c.cast_local_ray(&ray, 10.0, true).unwrap() - 2.0).abs() < 1e-12);
}
