//! One environment step (LiDAR + motion + collision + battery + reward) from snapshots and in
//! steady state, one reset (world generation), the grid-traversal
//! LiDAR alone, and a parry2d LiDAR over the same cells for comparison.
//! Run: `cargo bench -p sarcoach-sim --bench sim`.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    missing_docs,
    clippy::needless_range_loop
)]

use criterion::{Criterion, criterion_group, criterion_main};
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query::{Ray, RayCast};
use parry2d_f64::shape::{Compound, SharedShape};
use sarcoach_core::*;
use sarcoach_sim::lidar::Lidar;
use sarcoach_sim::*;
use std::hint::black_box;

/// Block `block` of the shipped parameter file `yaml` (params/*.yaml), typed as it stands: a
/// fixture read without the parameter loader, which sits above this crate.
fn shipped<T: serde::de::DeserializeOwned>(yaml: &str, block: &str) -> T {
    let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(yaml).unwrap();
    serde_yaml_ng::from_value(v[block]["ros__parameters"].clone()).unwrap()
}

/// The shipped parameters (params/*.yaml), ρ = 0.2, for `task`.
fn params(task: Task) -> (CommonParams, SimParams) {
    let mut sim: SimParams = shipped(include_str!("../../../params/simulator.yaml"), "simulator");
    sim.scenario.task = task;
    sim.world.obstacle_density = 0.2;
    (
        shipped(include_str!("../../../params/common.yaml"), "/**"),
        sim,
    )
}

fn env_step(c: &mut Criterion) {
    for task in [Task::MultiGoal, Task::MovingTarget] {
        let (common, sim) = params(task);
        // Snapshots along a slow wander through several worlds, each with the action to take;
        // the timed routine is one step from a snapshot (the clone is set-up, not timed).
        let mut snapshots = Vec::new();
        for seed in 0..4u64 {
            let mut env = Env::new(common.clone(), sim.clone()).unwrap();
            env.reset(seed).unwrap();
            for k in 0..200u32 {
                let a = Action::Continuous(ContinuousAction {
                    speed_mps: 1.0,
                    yaw_change_rad: if k.is_multiple_of(7) { 0.5 } else { -0.05 },
                });
                snapshots.push((env.clone(), a));
                match env.step(&a) {
                    Ok(s) if !(s.terminated || s.truncated) => {}
                    _ => break,
                }
            }
        }
        let mut k = 0;
        c.bench_function(&format!("env_step/{}", task.name()), |b| {
            b.iter_batched_ref(
                || {
                    k = (k + 1) % snapshots.len();
                    snapshots[k].clone()
                },
                |(env, a)| black_box(env.step(a).map(|s| s.reward).unwrap_or(0.0)),
                criterion::BatchSize::SmallInput,
            )
        });
    }
}

/// One reset: world generation (obstacles, points, reachability) and the first scan — what the
/// simulator node pays between two episodes.
fn env_reset(c: &mut Criterion) {
    for task in [Task::MultiGoal, Task::MovingTarget] {
        let (common, sim) = params(task);
        let mut env = Env::new(common, sim).unwrap();
        let mut seed = 0u64;
        c.bench_function(&format!("env_reset/{}", task.name()), |b| {
            b.iter(|| {
                seed += 1;
                black_box(env.reset(seed).map(|o| o.step).unwrap_or(0))
            })
        });
    }
}

fn lidars(c: &mut Criterion) {
    let (common, sim) = params(Task::MultiGoal);
    let mut env = Env::new(common, sim).unwrap();
    let obs = env.reset(3).unwrap();
    let world = env.world().unwrap().clone();
    let lidar = Lidar::new(36, 10.0);
    let p = obs.measurement.position;
    let mut out = vec![0.0; 36];
    c.bench_function("lidar/grid_traversal_36", |b| {
        b.iter(|| lidar.scan_into(&world.grid, black_box(&p), black_box(0.3), &mut out))
    });
    // parry2d: one compound of every occupied cell (with its BVH) plus the workspace walls.
    let mut shapes = Vec::new();
    let side = world.grid.side() as i64;
    for j in 0..side {
        for i in 0..side {
            if world.grid.is_occupied(i, j) {
                shapes.push((
                    Pose::translation(i as f64 + 0.5, j as f64 + 0.5),
                    SharedShape::cuboid(0.5, 0.5),
                ));
            }
        }
    }
    let n = side as f64;
    for (x, y, hx, hy) in [
        (-5.0, n / 2.0, 5.0, n),
        (n + 5.0, n / 2.0, 5.0, n),
        (n / 2.0, -5.0, n, 5.0),
        (n / 2.0, n + 5.0, n, 5.0),
    ] {
        shapes.push((Pose::translation(x, y), SharedShape::cuboid(hx, hy)));
    }
    let compound = Compound::new(shapes);
    let parry_scan = |p: &Point2<f64>, heading: f64, out: &mut [f64]| {
        for k in 0..36 {
            let a = heading + k as f64 * std::f64::consts::TAU / 36.0;
            let ray = Ray::new(Vector::new(p.x, p.y), Vector::new(a.cos(), a.sin()));
            out[k] = compound.cast_local_ray(&ray, 10.0, true).unwrap_or(10.0);
        }
    };
    c.bench_function("lidar/parry2d_compound_36", |b| {
        b.iter(|| {
            parry_scan(black_box(&p), 0.3, &mut out);
            black_box(&out);
        })
    });
    // The same two over 256 poses spread over the reachable cells (open space and clutter alike):
    // a scan from one fixed pose near obstacles has short rays.
    let side = world.grid.side();
    let step = (world.reachable.len() / 256).max(1);
    let poses: Vec<(Point2<f64>, f64)> = world
        .reachable
        .iter()
        .step_by(step)
        .take(256)
        .enumerate()
        .map(|(k, &c)| {
            let c = c as usize;
            (
                Point2::new((c % side) as f64 + 0.3, (c / side) as f64 + 0.6),
                k as f64 * 0.77,
            )
        })
        .collect();
    let mut at = 0;
    c.bench_function("lidar/grid_traversal_36_many_poses", |b| {
        b.iter(|| {
            at = (at + 1) % poses.len();
            lidar.scan_into(&world.grid, black_box(&poses[at].0), poses[at].1, &mut out);
            black_box(&out);
        })
    });
    c.bench_function("lidar/parry2d_compound_36_many_poses", |b| {
        b.iter(|| {
            at = (at + 1) % poses.len();
            parry_scan(black_box(&poses[at].0), poses[at].1, &mut out);
            black_box(&out);
        })
    });
}

/// Steady-state stepping: one environment steps on through episode after episode, as a sweep
/// does; only the steps are timed (each reset, measured by `env_reset`, happens off the clock).
fn env_step_steady(c: &mut Criterion) {
    for task in [Task::MultiGoal, Task::MovingTarget] {
        let (common, sim) = params(task);
        let mut env = Env::new(common, sim).unwrap();
        let mut seed = 0u64;
        env.reset(seed).unwrap();
        let mut k = 0u32;
        c.bench_function(&format!("env_step_steady/{}", task.name()), |b| {
            b.iter_custom(|iters| {
                let mut total = std::time::Duration::ZERO;
                let mut left = iters;
                while left > 0 {
                    // Time a run of steps up to the end of the episode, then reset untimed.
                    let start = std::time::Instant::now();
                    let mut done = false;
                    while left > 0 && !done {
                        k = k.wrapping_add(1);
                        let a = Action::Continuous(ContinuousAction {
                            speed_mps: 1.0,
                            yaw_change_rad: if k.is_multiple_of(7) { 0.5 } else { -0.05 },
                        });
                        done =
                            black_box(env.step(&a)).map_or(true, |s| s.terminated || s.truncated);
                        left -= 1;
                    }
                    total += start.elapsed();
                    if done {
                        seed += 1;
                        env.reset(seed).unwrap();
                    }
                }
                total
            })
        });
    }
}

/// The moving target alone: one step of its patrol (walking its path, replanning at each
/// waypoint), stepping on through the worlds of several episodes.
fn target_advance(c: &mut Criterion) {
    let (common, sim) = params(Task::MovingTarget);
    let worlds: Vec<World> = (0..4)
        .map(|seed| World::generate(&sim, 100, seed).unwrap())
        .collect();
    let step = sim.scenario.target_speed_mps * common.uav.time_step_s;
    let mut targets: Vec<sarcoach_sim::target::Target> = worlds
        .iter()
        .enumerate()
        .map(|(s, w)| sarcoach_sim::target::Target::new(w, s as u64, step))
        .collect();
    let mut k = 0;
    c.bench_function("target_advance/moving-target", |b| {
        b.iter(|| {
            k = (k + 1) % worlds.len();
            targets[k].advance(&worlds[k]);
            black_box(targets[k].position())
        })
    });
}

criterion_group!(
    benches,
    env_step,
    env_step_steady,
    env_reset,
    lidars,
    target_advance
);
criterion_main!(benches);
