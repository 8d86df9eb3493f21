# The simulator node: world generation, mission, battery model and reward (eqs. 2-3, 11-13).
simulator:
  ros__parameters:
    world:
      obstacle_density: 0.2          # ρ, §IV-A (0.10 / 0.20 / 0.30); any value in [0, 0.5]
      obstacle_spacing_cells: 2      # obstacle sites every s cells (1 = unit grid), design (§D1)
      min_separation_m: 15.0         # between start, goals, terminal, target start; design (§D1)
      max_generation_attempts: 200   # obstacle maps tried before giving up
      max_point_draws: 2000          # draws per point before a map is abandoned
    scenario:
      task: moving_target            # multi_goal | moving_target, §II-C
      num_goals: 3                   # K, §IV-A
      target_speed_mps: 2.0          # v_tar, §IV-A (1 / 2 / 3)
    battery:                         # eq. 2: C = hover + coeff·v² + turn·|Δψ|/Δt; design (§D4)
      capacity: 1.0                  # b_max
      initial: 1.0                   # b_0
      hover_rate_per_s: 0.001        # 1/s
      speed_coeff_per_s_per_mps2: 0.00042  # chosen so that Δb_thr flags top speed while turning, design (§D4)
      turn_cost_per_rad: 0.0005
    reward:                          # eqs. 11-13, Table I
      step_penalty: 0.01             # λ_t
      obstacle_penalty_per_m: 0.5    # λ_o
      safe_distance_m: 2.0           # r_safe
      progress_reward_per_m: 1.0     # λ_p (not in Table I), design (§D6)
      goal_reward: 50.0              # R_goal
      mission_reward: 200.0          # R_all
      collision_penalty: 200.0       # R_col
      battery_depletion_penalty: 200.0  # R_bat
      battery_drop_threshold: 0.004  # Δb_thr
      battery_drop_penalty: 10.0     # λ_b
      near_speed_penalty_per_mps: 2.0  # λ_n (eq. 13, moving target)
