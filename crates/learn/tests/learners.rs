//! The learners against independent computations: TD errors recomputed on the host, bandits with
//! known optima, reproducibility, checkpoints, and the non-finite guard.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    missing_docs,
    clippy::needless_range_loop
)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sarcoach_advisor::{AdvisorParams, Regime, ReplayMeta};
use sarcoach_core::{Action, CommonParams};
use sarcoach_learn::dqn::Dqn;
use sarcoach_learn::replay::{Batch, Replay, Transition};
use sarcoach_learn::sac::Sac;
use sarcoach_learn::{Agent, AgentSpec, Algorithm, LearnError, LearnerParams, ReplayKind};

/// Block `block` of the shipped parameter file `yaml` (params/*.yaml), typed as it stands: a
/// fixture read without the parameter loader, which sits above this crate.
fn block<T: serde::de::DeserializeOwned>(yaml: &str, block: &str) -> T {
    let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(yaml).unwrap();
    serde_yaml_ng::from_value(v[block]["ros__parameters"].clone()).unwrap()
}

/// The shipped parameter files' learner, `/**` and advisor blocks.
fn shipped() -> (LearnerParams, CommonParams, AdvisorParams) {
    (
        block(include_str!("../../../params/learner.yaml"), "learner"),
        block(include_str!("../../../params/common.yaml"), "/**"),
        block(include_str!("../../../params/advisor.yaml"), "advisor"),
    )
}

/// Small networks so the tests run in seconds; everything else as shipped.
fn small(batch: usize) -> LearnerParams {
    let (mut p, _, _) = shipped();
    p.network.hidden_units = 32;
    p.training.batch_size = batch;
    p.training.replay_capacity = 10_000;
    p
}

fn meta() -> ReplayMeta {
    ReplayMeta {
        regime: Regime::Nominal,
        d_min: 9.0,
        risk: 0.0,
        in_recommended: false,
        in_avoided: false,
    }
}

#[test]
fn shipped_learner_params_validate() {
    let (p, _, _) = shipped();
    p.validate().unwrap();
    assert_eq!(p.training.batch_size, 256);
    assert_eq!(p.replay.mode_weights.emergency, 1.5);
}

#[test]
fn dqn_td_errors_are_double_dqn_targets_computed_on_the_host() {
    let p = small(8);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut dqn = Dqn::new(3, 4, &p, &mut rng).unwrap();
    // Make the target network differ from the online one.
    let mut other = Dqn::new(3, 4, &p, &mut rng).unwrap();
    std::mem::swap(&mut dqn.target, &mut other.target);
    let mut b = Batch::default();
    for i in 0..8 {
        let s: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
        let s2: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
        b.indices.push(i);
        b.obs.extend(&s);
        b.next_obs.extend(&s2);
        b.actions.push((i % 4) as f32);
        b.rewards.push(i as f32 * 0.5 - 1.0);
        b.dones.push(if i == 3 { 1.0 } else { 0.0 });
        b.weights.push(1.0);
    }
    let sc = &mut [Vec::new(), Vec::new()];
    let mut want = Vec::new();
    for i in 0..8 {
        let q = dqn.online.forward_host(&b.obs[3 * i..3 * i + 3], sc);
        let q_next_online = dqn.online.forward_host(&b.next_obs[3 * i..3 * i + 3], sc);
        let q_next_target = dqn.target.forward_host(&b.next_obs[3 * i..3 * i + 3], sc);
        let a_star = (0..4)
            .max_by(|&x, &y| q_next_online[x].total_cmp(&q_next_online[y]))
            .unwrap();
        let y = b.rewards[i] + 0.99 * (1.0 - b.dones[i]) * q_next_target[a_star];
        want.push(q[b.actions[i] as usize] - y);
    }
    let stats = dqn.update(&b, 1).unwrap();
    for i in 0..8 {
        assert!(
            (stats.td[i] - want[i]).abs() < 1e-5,
            "{i}: {} vs {}",
            stats.td[i],
            want[i]
        );
    }
    // Huber loss by hand (δ = 1).
    let h: f64 = want
        .iter()
        .map(|&d| {
            let a = f64::from(d.abs());
            if a <= 1.0 { 0.5 * a * a } else { a - 0.5 }
        })
        .sum::<f64>()
        / 8.0;
    assert!((stats.loss - h).abs() < 1e-5, "{} vs {h}", stats.loss);
}

#[test]
fn dqn_learns_a_contextual_bandit() {
    // One-step episodes: in context x, action a pays r = 1 if a = (x > 0) as id else 0.
    let mut p = small(32);
    p.dqn.learning_rate = 1e-3;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut dqn = Dqn::new(1, 2, &p, &mut rng).unwrap();
    let mut replay = Replay::new(ReplayKind::Uniform, &p.replay, 1000, 1, 1);
    for _ in 0..400 {
        let x: f32 = rng.random_range(-1.0..1.0);
        let a = rng.random_range(0..2usize);
        let r = if (a == 1) == (x > 0.0) { 1.0 } else { 0.0 };
        replay.push(&Transition {
            obs: &[x],
            action: &[a as f32],
            reward: r,
            next_obs: &[x],
            done: true,
            meta: meta(),
        });
    }
    let mut b = Batch::default();
    for _ in 0..1500 {
        replay.sample(32, 1.0, &mut rng, &mut b);
        dqn.update(&b, 0).unwrap();
    }
    let sc = &mut [Vec::new(), Vec::new()];
    for x in [-0.8f32, -0.4, 0.4, 0.8] {
        let q = dqn.q_values(&[x], sc).unwrap();
        let (right, wrong) = if x > 0.0 { (q[1], q[0]) } else { (q[0], q[1]) };
        assert!(
            (right - 1.0).abs() < 0.15 && wrong.abs() < 0.15,
            "x = {x}: Q = {q:?}"
        );
    }
}

#[test]
fn sac_moves_the_policy_to_the_best_action_and_tunes_alpha() {
    // One-step episodes, reward −4·(a₀ − 0.5)² − 4·(a₁ + 0.2)²: the optimum is (0.5, −0.2).
    let mut p = small(64);
    p.sac.actor_learning_rate = 1e-3;
    p.sac.critic_learning_rate = 1e-3;
    p.sac.alpha_learning_rate = 3e-3;
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut sac = Sac::new(1, &p, &mut rng).unwrap();
    let mut replay = Replay::new(ReplayKind::Uniform, &p.replay, 5000, 1, 2);
    let sc = &mut [Vec::new(), Vec::new()];
    let alpha0 = sac.alpha();
    let mut b = Batch::default();
    for _ in 0..1500 {
        let a = sac.act(&[0.0], false, &mut rng, sc).unwrap();
        let r = -4.0 * (a[0] - 0.5).powi(2) - 4.0 * (a[1] + 0.2).powi(2);
        replay.push(&Transition {
            obs: &[0.0],
            action: &a,
            reward: r,
            next_obs: &[0.0],
            done: true,
            meta: meta(),
        });
        if replay.len() >= 64 {
            replay.sample(64, 1.0, &mut rng, &mut b);
            let s = sac.update(&b, 0, None, &mut rng).unwrap();
            assert!(s.loss.is_finite());
        }
    }
    let mean = sac.act(&[0.0], true, &mut rng, sc).unwrap();
    assert!(
        (mean[0] - 0.5).abs() < 0.15 && (mean[1] + 0.2).abs() < 0.15,
        "policy mean {mean:?}"
    );
    assert!(
        sac.alpha() < alpha0,
        "α should fall from {alpha0} while the policy is wider than the target entropy: {}",
        sac.alpha()
    );
}

fn spec(algorithm: Algorithm, replay: ReplayKind) -> AgentSpec {
    AgentSpec {
        guidance: sarcoach_learn::Guidance::None,
        algorithm,
        execution: sarcoach_learn::Execution::Learner,
        replay,
    }
}

/// Feeds `agent` `n` random transitions of dimension `d` from `rng`.
fn feed(agent: &mut Agent, n: usize, d: usize, rng: &mut ChaCha8Rng) {
    for _ in 0..n {
        let s: Vec<f32> = (0..d).map(|_| rng.random()).collect();
        let s2: Vec<f32> = (0..d).map(|_| rng.random()).collect();
        let dec = agent.act(&s, None, true).unwrap();
        agent
            .observe(
                &s,
                &dec,
                rng.random_range(-1.0..1.0),
                &s2,
                rng.random::<f64>() < 0.1,
                meta(),
            )
            .unwrap();
    }
}

#[test]
fn same_seed_same_run_bit_for_bit_and_checkpoints_round_trip() {
    let (_, common, _) = shipped();
    let mut p = small(16);
    p.dqn.schedule.learning_starts = 16;
    p.sac.schedule.learning_starts = 16;
    for alg in [Algorithm::Dqn, Algorithm::Sac] {
        let run = |seed: u64| {
            let mut a = Agent::new(spec(alg, ReplayKind::ModeAware), 5, &p, &common, seed).unwrap();
            feed(&mut a, 80, 5, &mut ChaCha8Rng::seed_from_u64(99));
            a
        };
        let (a, b, c) = (run(1), run(1), run(2));
        let (ta, ca) = a.checkpoint().unwrap();
        let (tb, cb) = b.checkpoint().unwrap();
        let (tc, _) = c.checkpoint().unwrap();
        assert!(ca.updates > 0);
        assert_eq!(ca, cb);
        let flat = |m: &std::collections::HashMap<String, candle_core::Tensor>, k: &str| {
            m[k].flatten_all().unwrap().to_vec1::<f32>().unwrap()
        };
        let mut differs = false;
        for k in ta.keys() {
            let (x, y) = (flat(&ta, k), flat(&tb, k));
            assert!(
                x.iter().zip(&y).all(|(u, v)| u.to_bits() == v.to_bits()),
                "{alg:?}: {k} differs between identical runs"
            );
            differs |= flat(&tc, k) != x;
        }
        assert!(differs, "another seed gives other weights");
        // Restore into a fresh agent: the same greedy actions and the same counters.
        let mut r = Agent::new(spec(alg, ReplayKind::ModeAware), 5, &p, &common, 77).unwrap();
        r.restore(&ta, &ca).unwrap();
        let (tr, cr) = r.checkpoint().unwrap();
        assert_eq!(cr, ca);
        for k in ta.keys() {
            assert_eq!(flat(&tr, k), flat(&ta, k));
        }
        let mut a = a;
        for i in 0..5 {
            let s = [0.1 * i as f32; 5];
            let (da, dr) = (
                a.act(&s, None, false).unwrap(),
                r.act(&s, None, false).unwrap(),
            );
            assert_eq!(da.action, dr.action);
        }
        // A stochastic act continues the same generator stream after a restore.
        assert_eq!(
            a.act(&[0.3; 5], None, true).unwrap().action,
            r.act(&[0.3; 5], None, true).unwrap().action
        );
        // A checkpoint of another shape is refused with a message naming the tensor.
        let mut wrong = Agent::new(spec(alg, ReplayKind::ModeAware), 6, &p, &common, 1).unwrap();
        let e = wrong.restore(&ta, &ca).unwrap_err().to_string();
        assert!(e.contains("values, expected"), "{e}");
    }
}

/// A policy restored without its replay buffer (weights only, as a deployment loads it) collects
/// `learning_starts` transitions before its first update, although its step counter is far past
/// `learning_starts`; from scratch the first update comes at step `learning_starts`.
#[test]
fn a_policy_loaded_without_its_buffer_collects_learning_starts_transitions_before_updating() {
    let (_, common, _) = shipped();
    let mut p = small(8);
    p.dqn.schedule.learning_starts = 12;
    p.dqn.schedule.train_frequency = 1;
    p.sac.schedule.learning_starts = 12;
    for alg in [Algorithm::Dqn, Algorithm::Sac] {
        let mut trained = Agent::new(spec(alg, ReplayKind::ModeAware), 5, &p, &common, 3).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        feed(&mut trained, 11, 5, &mut rng);
        assert_eq!(
            trained.updates(),
            0,
            "{alg:?}: no update before learning_starts"
        );
        feed(&mut trained, 9, 5, &mut rng);
        assert_eq!(
            trained.updates(),
            9,
            "{alg:?}: one update per step from step 12 on"
        );
        let (tensors, counters) = trained.checkpoint().unwrap();
        let mut deployed = Agent::new(spec(alg, ReplayKind::ModeAware), 5, &p, &common, 4).unwrap();
        deployed.restore(&tensors, &counters).unwrap();
        assert_eq!((deployed.env_steps(), deployed.updates()), (20, 9));
        feed(&mut deployed, 11, 5, &mut rng);
        assert_eq!(
            deployed.updates(),
            9,
            "{alg:?}: 11 transitions in an empty buffer are not enough"
        );
        feed(&mut deployed, 3, 5, &mut rng);
        assert_eq!(
            deployed.updates(),
            12,
            "{alg:?}: updates from the 12th transition on"
        );
    }
}

/// An acting copy with the learner's snapshot acts as the learner does (greedy), whatever its own
/// seed, and follows the learner's ε schedule; a snapshot of the other algorithm is refused.
#[test]
fn policy_snapshot_makes_an_acting_copy_act_like_the_learner() {
    let (_, common, _) = shipped();
    let mut p = small(16);
    p.dqn.schedule.learning_starts = 16;
    p.sac.schedule.learning_starts = 16;
    for alg in [Algorithm::Dqn, Algorithm::Sac] {
        let mut learner = Agent::new(spec(alg, ReplayKind::ModeAware), 5, &p, &common, 1).unwrap();
        feed(&mut learner, 80, 5, &mut ChaCha8Rng::seed_from_u64(5));
        assert!(learner.updates() > 0);
        let mut actor = Agent::new(spec(alg, ReplayKind::Uniform), 5, &p, &common, 42).unwrap();
        actor.learning = false;
        let differs_before = (0..8).any(|i| {
            let s = [0.13 * i as f32; 5];
            learner.act(&s, None, false).unwrap().action
                != actor.act(&s, None, false).unwrap().action
        });
        assert!(
            differs_before,
            "{alg:?}: fresh networks should act differently"
        );
        let snap = learner.snapshot();
        actor.apply_snapshot(&snap).unwrap();
        assert_eq!(actor.env_steps(), learner.env_steps());
        assert_eq!(actor.snapshot(), snap);
        for i in 0..8 {
            let s = [0.13 * i as f32; 5];
            assert_eq!(
                learner.act(&s, None, false).unwrap().action,
                actor.act(&s, None, false).unwrap().action,
                "{alg:?}"
            );
        }
        let other = if alg == Algorithm::Dqn {
            Algorithm::Sac
        } else {
            Algorithm::Dqn
        };
        let mut wrong = Agent::new(spec(other, ReplayKind::Uniform), 5, &p, &common, 1).unwrap();
        assert!(wrong.apply_snapshot(&snap).is_err());
    }
}

#[test]
fn non_finite_reward_stops_training_with_the_term_and_step() {
    let (_, common, _) = shipped();
    let mut p = small(4);
    p.dqn.schedule.learning_starts = 4;
    p.dqn.schedule.train_frequency = 1;
    let mut a = Agent::new(spec(Algorithm::Dqn, ReplayKind::Uniform), 2, &p, &common, 3).unwrap();
    let s = [0.5f32, 0.5];
    let mut err = None;
    for _ in 0..4 {
        let d = a.act(&s, None, true).unwrap();
        if let Err(e) = a.observe(&s, &d, f64::NAN, &s, false, meta()) {
            err = Some(e);
            break;
        }
    }
    match err {
        Some(LearnError::NonFinite { term, env_step, .. }) => {
            assert!(term.contains("DQN"), "{term}");
            assert_eq!(env_step, 4);
        }
        other => panic!("expected a non-finite error, got {other:?}"),
    }
}

#[test]
fn discrete_agent_actions_are_valid_ids() {
    let (_, common, _) = shipped();
    let p = small(8);
    let mut a = Agent::new(spec(Algorithm::Dqn, ReplayKind::Uniform), 3, &p, &common, 4).unwrap();
    let mut seen = std::collections::HashSet::new();
    for i in 0..400 {
        match a
            .act(&[i as f32 * 0.01, 0.0, 1.0], None, true)
            .unwrap()
            .action
        {
            Action::Discrete(d) => {
                seen.insert(d.id(5));
            }
            Action::Continuous(_) => panic!("DQN gave a continuous action"),
        }
    }
    assert_eq!(seen.len(), 20, "ε = 1 at step 0 explores every action");
}

mod arbitration_rules {
    use super::*;
    use sarcoach_advisor::{ActionMask, Advisor, Weights};
    use sarcoach_core::{ContinuousAction, Measurement, Point2, TaskView, angle};
    use sarcoach_learn::arbitration::{self, Component};

    /// Arbitration settings: π_safe's turn step in degrees·(π/180) as given, and the shield.
    fn arb(
        step_rad: f64,
        explore_outside_avoided: bool,
    ) -> sarcoach_learn::params::ArbitrationParams {
        sarcoach_learn::params::ArbitrationParams {
            safe_turn_step_deg: step_rad.to_degrees(),
            explore_outside_avoided,
            recommend_falls_back_to_safe: true,
        }
    }

    pub(crate) fn setup(
        ranges: Vec<f64>,
    ) -> (Advisor, Measurement, sarcoach_advisor::Advice, CommonParams) {
        let (_, common, ap) = shipped();
        let mut adv = Advisor::new(ap, common.clone()).unwrap();
        let m = Measurement {
            position: Point2::new(50.0, 50.0),
            heading: 0.0,
            speed: 0.0,
            battery: 1.0,
            ranges,
        };
        let advice = adv.advise(
            &m,
            &TaskView::MovingTarget {
                target: Point2::new(50.0, 80.0),
            },
        );
        (adv, m, advice, common)
    }

    #[test]
    fn components_are_drawn_with_the_regime_weights() {
        let w = Weights {
            avoid: 0.15,
            recommend: 0.30,
            explore: 0.55,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 20_000;
        let mut c = [0usize; 3];
        for _ in 0..n {
            c[match arbitration::draw_component(&w, &mut rng) {
                Component::Safe => 0,
                Component::Recommend => 1,
                Component::Explore => 2,
            }] += 1;
        }
        for (k, want) in [0.15, 0.30, 0.55].into_iter().enumerate() {
            let f = c[k] as f64 / n as f64;
            // 4.5 standard errors.
            assert!(
                (f - want).abs() < 4.5 * (want * (1.0 - want) / n as f64).sqrt(),
                "{k}: {f} vs {want}"
            );
        }
    }

    #[test]
    fn discrete_components_pick_from_their_sets() {
        let (_, _, mut advice, _) = setup(vec![10.0; 36]);
        let q: Vec<f32> = (0..20).map(|i| i as f32).collect(); // best overall: 19
        advice.recommended = ActionMask(0b1010); // {1, 3}
        advice.avoided = ActionMask((1 << 19) | (1 << 18));
        assert_eq!(
            arbitration::discrete(&q, &advice, Component::Recommend, 7),
            3
        );
        assert_eq!(arbitration::discrete(&q, &advice, Component::Safe, 7), 17);
        assert_eq!(arbitration::discrete(&q, &advice, Component::Explore, 7), 7);
        // Nothing recommended → π_safe; everything avoided → unmasked greedy.
        advice.recommended = ActionMask(0);
        assert_eq!(
            arbitration::discrete(&q, &advice, Component::Recommend, 7),
            17
        );
        advice.avoided = ActionMask((1 << 20) - 1);
        assert_eq!(arbitration::discrete(&q, &advice, Component::Safe, 7), 19);
    }

    #[test]
    fn continuous_recommend_caps_speed_and_projects_the_heading_into_the_sector() {
        let (adv, m, advice, common) = setup(vec![10.0; 36]);
        // Goal due north: ψ_adv = π/2, nominal sector ±10°, cap 4 (open space).
        assert!(
            (advice.advised_heading - std::f64::consts::FRAC_PI_2).abs() < 1e-9,
            "{}",
            advice.advised_heading
        );
        let raw = ContinuousAction {
            speed_mps: 4.0,
            yaw_change_rad: -0.3,
        };
        let a = arbitration::continuous(
            raw,
            &advice,
            adv.reader(),
            &m,
            Component::Recommend,
            &common.uav,
            &arb(5f64.to_radians(), false),
        );
        // From heading 0 the sector [80°, 100°] is out of reach; the turn saturates at +30°.
        assert!(
            (a.yaw_change_rad - 30f64.to_radians()).abs() < 1e-9,
            "{}",
            a.yaw_change_rad
        );
        assert!(a.speed_mps <= advice.speed_cap + 1e-12);
        // Facing 85°, a raw turn of +20° lands at 105° and is projected back to the edge, 100°.
        let m85 = Measurement {
            heading: 85f64.to_radians(),
            ..m.clone()
        };
        let a = arbitration::continuous(
            ContinuousAction {
                speed_mps: 1.0,
                yaw_change_rad: 20f64.to_radians(),
            },
            &advice,
            adv.reader(),
            &m85,
            Component::Recommend,
            &common.uav,
            &arb(0.1, false),
        );
        let h = angle::wrap(m85.heading + a.yaw_change_rad);
        assert!((h - 100f64.to_radians()).abs() < 1e-9, "{}", h.to_degrees());
        assert!(
            adv.reader()
                .is_recommended(&advice, &m85, &Action::Continuous(a))
        );
    }

    #[test]
    fn continuous_safe_turns_away_from_a_wall_ahead() {
        // A wall 1.5 m ahead (rays within ±30° of the nose), open elsewhere.
        let mut r = vec![10.0; 36];
        for i in [0, 1, 2, 3, 33, 34, 35] {
            r[i] = 1.5;
        }
        let (adv, m, advice, common) = setup(r);
        let raw = ContinuousAction {
            speed_mps: 4.0,
            yaw_change_rad: 0.0,
        };
        assert!(
            adv.reader()
                .is_avoided(&advice, &m, &Action::Continuous(raw))
        );
        let a = arbitration::continuous(
            raw,
            &advice,
            adv.reader(),
            &m,
            Component::Safe,
            &common.uav,
            &arb(5f64.to_radians(), false),
        );
        assert!(
            !adv.reader().is_avoided(&advice, &m, &Action::Continuous(a)),
            "{a:?}"
        );
        assert!(a.speed_mps <= advice.speed_cap + 1e-12);
        let same = arbitration::continuous(
            raw,
            &advice,
            adv.reader(),
            &m,
            Component::Explore,
            &common.uav,
            &arb(5f64.to_radians(), false),
        );
        assert_eq!(same, raw);
        // π_exp kept out of the avoided region (design L2): the avoided sample goes through
        // π_safe; a sample that is not avoided (slow, turning away) is executed as it is.
        let shielded = arbitration::continuous(
            raw,
            &advice,
            adv.reader(),
            &m,
            Component::Explore,
            &common.uav,
            &arb(5f64.to_radians(), true),
        );
        assert_eq!(shielded, a);
        let away = ContinuousAction {
            speed_mps: 0.5,
            yaw_change_rad: 30f64.to_radians(),
        };
        assert!(
            !adv.reader()
                .is_avoided(&advice, &m, &Action::Continuous(away))
        );
        assert_eq!(
            arbitration::continuous(
                away,
                &advice,
                adv.reader(),
                &m,
                Component::Explore,
                &common.uav,
                &arb(5f64.to_radians(), true)
            ),
            away
        );
    }

    #[test]
    fn the_collision_shield_ignores_the_cap_and_replaces_only_what_steers_into_an_obstacle() {
        // A wall 1.5 m to the left (rays 80°–100°): the avoidance regime caps the speed at
        // v_avoid = 2 m/s, but 4 m/s straight ahead steers into nothing. A post 2.5 m ahead (rays
        // within ±10° of the nose): 4 m/s travels 2 m and ends 0.5 m from it, inside r_stop.
        for (rays, wall, collides) in [(vec![8, 9, 10], 1.5, false), (vec![35, 0, 1], 2.5, true)] {
            let mut r = vec![10.0; 36];
            for i in rays {
                r[i] = wall;
            }
            let (adv, m, advice, common) = setup(r);
            let fast = ContinuousAction {
                speed_mps: 4.0,
                yaw_change_rad: 0.0,
            };
            // A_avoid has the fast action either way: over the cap, or into the wall.
            assert!(
                collides || advice.speed_cap < 4.0,
                "cap {}",
                advice.speed_cap
            );
            assert!(
                adv.reader()
                    .is_avoided(&advice, &m, &Action::Continuous(fast))
            );
            assert_eq!(
                adv.reader()
                    .collides(&advice, &m, &Action::Continuous(fast)),
                collides,
                "wall at {wall} m"
            );
            let (a, replaced) = arbitration::collision_shield(
                fast,
                &advice,
                adv.reader(),
                &m,
                &common.uav,
                &arb(5f64.to_radians(), true),
            );
            assert_eq!(replaced, collides);
            if collides {
                // Turned away at the same speed: the nearest yaw change whose step clears the wall.
                assert_eq!(a.speed_mps, 4.0);
                assert!(
                    a.yaw_change_rad.abs() > 0.0
                        && a.yaw_change_rad.abs() <= 30f64.to_radians() + 1e-9,
                    "{a:?}"
                );
                assert!(!adv.reader().collides(&advice, &m, &Action::Continuous(a)));
            } else {
                assert_eq!(a, fast);
            }
            // Under the soft cap π_exp keeps the collision-free fast sample; the paper's
            // arbitration sends it through π_safe, which caps it.
            let soft = arbitration::continuous_as(
                fast,
                &advice,
                adv.reader(),
                &m,
                Component::Explore,
                &common.uav,
                &arb(5f64.to_radians(), true),
                arbitration::Execution::CapsInShield,
            );
            let hard = arbitration::continuous(
                fast,
                &advice,
                adv.reader(),
                &m,
                Component::Explore,
                &common.uav,
                &arb(5f64.to_radians(), true),
            );
            assert!(hard.speed_mps <= advice.speed_cap + 1e-12);
            if collides {
                assert_eq!(soft, hard);
            } else {
                assert_eq!(soft, fast);
            }
        }
        // Hovering never collides, even touching a wall.
        let (adv, m, advice, _) = setup(vec![0.3; 36]);
        assert!(!adv.reader().collides(
            &advice,
            &m,
            &Action::Continuous(ContinuousAction {
                speed_mps: 0.0,
                yaw_change_rad: 0.2
            })
        ));
        let mask = arbitration::colliding(&advice, adv.reader(), &m, 5);
        for d in sarcoach_core::DiscreteAction::all(5) {
            assert_eq!(mask.contains(d.id(5)), d.level > 0, "{d:?}");
        }
    }

    #[test]
    fn an_agents_execution_chooses_how_its_action_is_executed() {
        // A wall 2.5 m ahead; the SAC mean of a fresh network is whatever it is: under `learner`
        // it is executed raw (no component), under `collision-shield` it never steers into the
        // wall, under the method's own (arbitrated) one of eq. (10)'s components chose it.
        let mut r = vec![10.0; 36];
        for i in [0, 1, 2, 3, 33, 34, 35] {
            r[i] = 2.5;
        }
        let (adv, m, advice, common) = setup(r);
        let p = small(8);
        let spec = AgentSpec {
            guidance: sarcoach_learn::Guidance::None,
            algorithm: Algorithm::Sac,
            execution: sarcoach_learn::Execution::Arbitrated,
            replay: ReplayKind::ModeAware,
        };
        let mut agent = Agent::new(spec, 42, &p, &common, 5).unwrap();
        assert_eq!(agent.execution, arbitration::Execution::Arbitrated);
        let guide = sarcoach_learn::Guide {
            advice: &advice,
            reader: adv.reader(),
            measurement: &m,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let obs = [0.2f32; 42];
        agent.execution = arbitration::Execution::Learner;
        let own = agent.act_frozen(&obs, Some(guide), &mut rng).unwrap();
        assert_eq!(own.component, None);
        agent.execution = arbitration::Execution::CollisionShield;
        let shielded = agent.act_frozen(&obs, Some(guide), &mut rng).unwrap();
        assert!(!adv.reader().collides(&advice, &m, &shielded.action));
        assert_eq!(
            shielded.action == own.action,
            shielded.component == Some(Component::Explore)
        );
        agent.execution = arbitration::Execution::Arbitrated;
        assert!(
            agent
                .act_frozen(&obs, Some(guide), &mut rng)
                .unwrap()
                .component
                .is_some()
        );
        assert_eq!(
            "caps-in-shield".parse::<arbitration::Execution>(),
            Ok(arbitration::Execution::CapsInShield)
        );
        assert!(
            "shield"
                .parse::<arbitration::Execution>()
                .unwrap_err()
                .contains("known: arbitrated, learner, collision-shield, caps-in-shield")
        );
    }

    #[test]
    fn shielded_discrete_exploration_stays_outside_the_avoided_set() {
        // ω_exp = 1, ε = 1 (step 0): every action is a uniform exploration draw. With the shield
        // it is drawn among the actions outside A_avoid = everything but {2, 5}; without, it
        // covers the avoided ones too.
        let (_, m, mut advice, _) = setup(vec![10.0; 36]);
        let (_, common, ap) = shipped();
        let advisor = Advisor::new(ap.clone(), common.clone()).unwrap();
        advice.weights = Weights {
            avoid: 0.0,
            recommend: 0.0,
            explore: 1.0,
        };
        advice.avoided = ActionMask(((1u64 << 20) - 1) & !((1 << 2) | (1 << 5)));
        let spec = AgentSpec {
            guidance: sarcoach_learn::Guidance::None,
            algorithm: Algorithm::Dqn,
            execution: sarcoach_learn::Execution::Arbitrated,
            replay: ReplayKind::ModeAware,
        };
        for shield in [true, false] {
            let mut p = small(8);
            p.arbitration.explore_outside_avoided = shield;
            let mut agent = Agent::new(spec, 42, &p, &common, 3).unwrap();
            let guide = sarcoach_learn::Guide {
                advice: &advice,
                reader: advisor.reader(),
                measurement: &m,
            };
            let mut seen = std::collections::BTreeSet::new();
            for _ in 0..400 {
                let d = agent.act(&[0.1; 42], Some(guide), true).unwrap();
                assert_eq!(d.component, Some(Component::Explore));
                let Action::Discrete(a) = d.action else {
                    panic!("DQN gave a continuous action")
                };
                seen.insert(a.id(5));
            }
            if shield {
                assert_eq!(seen.into_iter().collect::<Vec<_>>(), vec![2, 5]);
            } else {
                assert_eq!(seen.len(), 20);
            }
        }
    }

    #[test]
    fn network_action_scaling_round_trips() {
        let (_, common, _) = shipped();
        for a in [[-1.0f32, -1.0], [0.0, 0.5], [1.0, 1.0], [0.3, -0.7]] {
            let c = arbitration::to_continuous(a, &common.uav);
            assert!(
                c.speed_mps >= 0.0
                    && c.speed_mps <= 4.0
                    && c.yaw_change_rad.abs() <= 30f64.to_radians() + 1e-12
            );
            let back = arbitration::from_continuous(&c, &common.uav);
            assert!((back[0] - a[0]).abs() < 1e-6 && (back[1] - a[1]).abs() < 1e-6);
        }
        let c = arbitration::to_continuous([0.0, 0.5], &common.uav);
        assert!(
            (c.speed_mps - 2.0).abs() < 1e-9
                && (c.yaw_change_rad - 15f64.to_radians()).abs() < 1e-9
        );
    }
}

/// The SAC learners guided by the advisor beyond the execution (docs/design.md §L11, §L12).
mod guided {
    use super::*;
    use sarcoach_learn::arbitration::{Execution, from_continuous, to_continuous};
    use sarcoach_learn::params::GuidanceParams;
    use sarcoach_learn::{Decision, Guidance, Guide};

    /// The guided methods' groups of the shipped `params/coaching.yaml`.
    fn coaching() -> GuidanceParams {
        let v: serde_yaml_ng::Value =
            serde_yaml_ng::from_str(include_str!("../../../params/coaching.yaml")).unwrap();
        let p = &v["coaching"]["ros__parameters"];
        GuidanceParams {
            behaviour_cloning: serde_yaml_ng::from_value(p["behaviour_cloning"].clone()).unwrap(),
            residual: serde_yaml_ng::from_value(p["residual"].clone()).unwrap(),
        }
    }

    fn agent(guidance: Guidance, p: &LearnerParams, common: &CommonParams) -> Agent {
        let spec = AgentSpec {
            algorithm: Algorithm::Sac,
            execution: Execution::Learner,
            replay: ReplayKind::Uniform,
            guidance,
        };
        Agent::new(spec, 42, p, common, 5).unwrap()
    }

    #[test]
    fn a_residual_learner_flies_the_advisors_action_plus_its_scaled_output() {
        let (adv, m, advice, common) = super::arbitration_rules::setup(vec![10.0; 36]);
        let p = small(8);
        let guide = Guide {
            advice: &advice,
            reader: adv.reader(),
            measurement: &m,
        };
        let obs = [0.1f32; 42];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // The same weights: one generator seed, the same network shapes.
        let plain = agent(Guidance::None, &p, &common);
        let mut residual = agent(Guidance::Residual, &p, &common);
        let e = residual
            .act_frozen(&obs, Some(guide), &mut rng)
            .unwrap_err()
            .to_string();
        assert!(e.contains("coaching parameters"), "{e}");
        let g = coaching();
        let scale = g.residual.scale as f32;
        residual.set_guidance(g).unwrap();
        let own = plain.act_frozen(&obs, Some(guide), &mut rng).unwrap();
        let d = residual.act_frozen(&obs, Some(guide), &mut rng).unwrap();
        let Action::Continuous(base) =
            adv.reader()
                .act(&advice, &m, sarcoach_core::ActionSpace::Continuous)
        else {
            panic!("the advisor's continuous action")
        };
        let b = from_continuous(&base, &common.uav);
        let a = own.encoded;
        let want = to_continuous([b[0] + scale * a[0], b[1] + scale * a[1]], &common.uav);
        let Action::Continuous(got) = d.action else {
            panic!("a continuous action")
        };
        assert!(
            (got.speed_mps - want.speed_mps).abs() < 1e-5,
            "{got:?} vs {want:?}"
        );
        assert!((got.yaw_change_rad - want.yaw_change_rad).abs() < 1e-6);
        assert_eq!(d.encoded, a, "replay holds the residual");
        // Without advice there is nothing to add the residual to.
        assert!(residual.act_frozen(&obs, None, &mut rng).is_err());
    }

    #[test]
    fn a_cloning_learner_stores_the_advisors_action_and_is_pulled_toward_it() {
        let (adv, m, advice, common) = super::arbitration_rules::setup(vec![10.0; 36]);
        let p = small(16);
        let guide = Guide {
            advice: &advice,
            reader: adv.reader(),
            measurement: &m,
        };
        let mut plain = agent(Guidance::None, &p, &common);
        let mut bc = agent(Guidance::BehaviourCloning, &p, &common);
        let obs = [0.1f32; 42];
        assert!(
            bc.act(&obs, Some(guide), true).is_err(),
            "no parameters yet"
        );
        bc.set_guidance(coaching()).unwrap();
        let d = bc.act(&obs, Some(guide), true).unwrap();
        let Action::Continuous(base) =
            adv.reader()
                .act(&advice, &m, sarcoach_core::ActionSpace::Continuous)
        else {
            panic!("the advisor's continuous action")
        };
        assert_eq!(d.teacher, Some(from_continuous(&base, &common.uav)));
        assert_eq!(plain.act(&obs, Some(guide), true).unwrap().teacher, None);
        // A transition without the advisor's action cannot be stored by it.
        let bare = Decision { teacher: None, ..d };
        assert!(bc.observe(&obs, &bare, 0.0, &obs, false, meta()).is_err());
        // The same transitions for both, random states and executed actions, a constant reward
        // (so the critics grow and λ with them) and one advisor action T: cloning pulls the
        // actor's mean toward T, plain SAC has no reason to go there.
        let t = [0.6f32, -0.4];
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let draw = |rng: &mut ChaCha8Rng| -> Vec<f32> {
            (0..42).map(|_| rng.random_range(-1.0..1.0)).collect()
        };
        let mut s = draw(&mut rng);
        for _ in 0..1500 {
            let s2 = draw(&mut rng);
            let a = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            let d = Decision {
                action: Action::Continuous(to_continuous(a, &common.uav)),
                encoded: a,
                component: None,
                teacher: Some(t),
            };
            plain.observe(&s, &d, 5.0, &s2, false, meta()).unwrap();
            bc.observe(&s, &d, 5.0, &s2, false, meta()).unwrap();
            s = s2;
        }
        assert_eq!(bc.replay().len(), plain.replay().len());
        let distance = |agent: &Agent, rng: &mut ChaCha8Rng| {
            (0..50)
                .map(|_| {
                    let a = agent.act_frozen(&draw(rng), None, rng).unwrap().encoded;
                    f64::from((a[0] - t[0]).hypot(a[1] - t[1]))
                })
                .sum::<f64>()
                / 50.0
        };
        let (to_bc, to_plain) = (distance(&bc, &mut rng), distance(&plain, &mut rng));
        assert!(to_bc < 0.3 * to_plain, "{to_bc} vs {to_plain}");
    }

    /// Every key has a declared interval, and a value just outside it is refused by name.
    #[test]
    fn every_guidance_key_has_an_interval_that_is_enforced() {
        let p = coaching();
        p.validate().unwrap();
        let json = serde_yaml_ng::to_value(&p).unwrap();
        let mut fields: Vec<String> = json
            .as_mapping()
            .unwrap()
            .iter()
            .flat_map(|(g, v)| {
                let g = g.as_str().unwrap().to_string();
                v.as_mapping()
                    .unwrap()
                    .keys()
                    .map(move |k| format!("{g}.{}", k.as_str().unwrap()))
            })
            .collect();
        let mut declared: Vec<String> = p.bounds().iter().map(|b| b.key.to_string()).collect();
        fields.sort();
        declared.sort();
        assert_eq!(declared, fields);
        for b in p.bounds() {
            for v in b.just_outside().into_iter().filter(|v| !v.is_nan()) {
                let mut j = json.clone();
                let (g, k) = b.key.split_once('.').unwrap();
                j[g][k] = serde_yaml_ng::Value::from(v);
                let edited: GuidanceParams = serde_yaml_ng::from_value(j).unwrap();
                let e = edited.validate().unwrap_err().to_string();
                assert!(
                    e.contains(&format!("{} = ", b.key)) && e.contains("must be in"),
                    "{e}"
                );
            }
        }
    }
}
