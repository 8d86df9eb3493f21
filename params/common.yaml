# Parameters shared by every sarcoach node (ROS 2 wildcard block). Units are in the key suffix.
# Sources: "paper" = Ramezani & Voos, "Rule-based High-Level Coaching for Goal-Conditioned RL in
# Search-and-Rescue UAV Missions Under Limited-Simulation Training", section or Table I; "design" = a
# decision recorded in docs/design.md.
/**:
  ros__parameters:
    uav:
      v_max_mps: 4.0             # v_max, Table I
      yaw_change_max_deg: 30.0   # |Δψ|max = π/6, Table I
      time_step_s: 0.5           # Δt, design (§D2)
      body_radius_m: 0.25        # airframe disk radius, design (§D3); must be < 0.5 (one cell)
      discrete_speed_levels: 5   # v_cmd ∈ {0,1,2,3,4}, §II-A
    lidar:
      num_rays: 36               # N_θ, §II-A
      max_range_m: 10.0          # R_max, §II-A
    mission:
      workspace_size_m: 100.0    # 100×100 workspace of 1 m cells, §IV-A
      capture_radius_m: 1.5      # d_cap, design (§D5)
      near_goal_distance_m: 3.0  # d_near, Table I (advisor cap and eq. 13)
      near_goal_speed_mps: 1.0   # v_near, Table I (advisor cap and eq. 13)
      max_steps: 800             # T_max, §IV-A
