# The learners (DQN, SAC) and mode-aware prioritized replay (§III-D..F). Sources as in common.yaml.
learner:
  ros__parameters:
    observation:
      displacement_scale_m: 100.0    # body-frame goal displacement / workspace size, design (§L1)
    network:
      hidden_units: 256              # §III-F
      hidden_layers: 2               # §III-F
    adam:                            # Adam without weight decay, §III-F (PyTorch defaults)
      beta1: 0.9
      beta2: 0.999
      epsilon: 1.0e-8
    training:
      gamma: 0.99                    # γ, §III-F
      batch_size: 256                # §III-F
      replay_capacity: 1000000       # §III-F
      grad_clip_norm: 1.0            # global norm per network, §III-F
      tau: 0.005                     # soft target update per gradient step, §III-F
    dqn:
      learning_rate: 3.0e-4          # §III-F
      epsilon_start: 1.0             # §III-F
      epsilon_end: 0.05              # §III-F
      epsilon_decay_steps: 200000    # linear, environment steps, §III-F
      schedule:                      # design (§L3): Stable-Baselines3 defaults
        learning_starts: 100
        train_frequency: 4
        gradient_steps: 1
    sac:
      actor_learning_rate: 3.0e-4    # §III-F
      critic_learning_rate: 3.0e-4   # §III-F
      alpha_learning_rate: 3.0e-4    # §III-F
      target_entropy: -2.0           # −dim(A), §III-F
      initial_alpha: 1.0             # SB3 "auto" default
      log_std_min: -20.0             # SB3 default
      log_std_max: 2.0               # SB3 default
      schedule:                      # design (§L3)
        learning_starts: 100
        train_frequency: 1
        gradient_steps: 1
    replay:                          # eq. 14, §III-F
      alpha: 0.6                     # α_per
      epsilon: 1.0e-6                # ε_per
      beta_start: 0.4                # β_per, linearly annealed
      beta_end: 1.0
      beta_anneal_steps: 200000      # environment steps, design (§L4)
      mode_weights: { emergency: 1.5, avoidance: 1.2, nominal: 1.0 }   # w_mode
      risk_weight_max: 1.5           # w_risk ∈ [1, 1.5]; mapping: design (§L4)
      avoided_action_full_risk: false  # a_t ∈ A_avoid(s_t) (§III-E flag) → w_risk = 1.5, design (§L4)
    arbitration:
      safe_turn_step_deg: 5.0        # π_safe's search step for a non-avoided yaw change, design (§L2)
      explore_outside_avoided: true  # π_exp kept out of A_avoid, design (§L2); false = the literal reading
      recommend_falls_back_to_safe: true  # π_rec's avoided projection → π_safe, design (§L2)
