//! One advisor call (features, goal selection, regime, caps, both action sets) on states of a
//! real episode. Run: `cargo bench -p sarcoach-advisor --bench advisor`.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs, clippy::needless_range_loop)]

use criterion::{criterion_group, criterion_main, Criterion};
use sarcoach_advisor::params::*;
use sarcoach_advisor::Advisor;
use sarcoach_core::*;
use sarcoach_sim::*;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let common = CommonParams {
        uav: UavParams { v_max_mps: 4.0, yaw_change_max_deg: 30.0, time_step_s: 0.5, body_radius_m: 0.25, discrete_speed_levels: 5 },
        lidar: LidarParams { num_rays: 36, max_range_m: 10.0 },
        mission: MissionParams { workspace_size_m: 100.0, capture_radius_m: 1.5, near_goal_distance_m: 3.0, near_goal_speed_mps: 1.0, max_steps: 800 },
    };
    let w = |avoid, recommend, explore| Weights { avoid, recommend, explore };
    let params = AdvisorParams {
        clearance: ClearanceParams { r_stop_m: 1.0, r_avoid_m: 2.0, r_clear_m: 5.0, contact_margin_m: 0.1 },
        speed: SpeedParams { v_stop_mps: 0.5, v_avoid_mps: 2.0, v_clear_mps: 4.0 },
        sector: SectorParams { emergency_half_width_deg: 30.0, avoidance_half_width_deg: 18.0, nominal_half_width_deg: 10.0 },
        free_space: FreeSpaceParams { top_k: 2, goal_alignment_weight: 0.2, window_half_width_deg: 10.0 },
        battery: BatteryThresholds { warn: 0.25, critical: 0.05 },
        stuck: StuckParams { window_steps: 10, min_progress_m: 1.0, cooldown_steps: 40 },
        weights: WeightTable { emergency: w(0.55, 0.35, 0.10), avoidance: w(0.35, 0.40, 0.25), nominal: w(0.15, 0.30, 0.55) },
    };
    let sim = SimParams {
        world: WorldParams { obstacle_density: 0.2, obstacle_spacing_cells: 2, min_separation_m: 15.0, max_generation_attempts: 200, max_point_draws: 2000 },
        scenario: ScenarioParams { task: Task::MultiGoal, num_goals: 3, target_speed_mps: 2.0 },
        battery: BatteryParams { capacity: 1.0, initial: 1.0, hover_rate_per_s: 0.001, speed_coeff_per_s_per_mps2: 0.0004, turn_cost_per_rad: 0.002 },
        reward: RewardParams {
            step_penalty: 0.01, obstacle_penalty_per_m: 0.5, safe_distance_m: 2.0, progress_reward_per_m: 1.0, goal_reward: 50.0,
            mission_reward: 200.0, collision_penalty: 200.0, battery_depletion_penalty: 200.0, battery_drop_threshold: 0.004,
            battery_drop_penalty: 10.0, near_speed_penalty_per_mps: 2.0,
        },
    };
    // Record the states of one advisor-only episode, then time the advisor over them.
    let mut env = Env::new(common.clone(), sim).unwrap();
    let mut advisor = Advisor::new(params, common).unwrap();
    let mut obs = env.reset(5).unwrap();
    let mut states = vec![obs.clone()];
    loop {
        let adv = advisor.advise(&obs.measurement, &obs.task_view());
        let s = env.step(&advisor.act(&adv, &obs.measurement, ActionSpace::Continuous)).unwrap();
        obs = s.observation;
        states.push(obs.clone());
        if s.terminated || s.truncated {
            break;
        }
    }
    let mut k = 0;
    c.bench_function("advisor/advise", |b| {
        b.iter(|| {
            k = (k + 1) % states.len();
            let o = &states[k];
            black_box(advisor.advise(black_box(&o.measurement), &o.task_view()))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
