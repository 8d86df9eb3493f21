# The rule-based advisor node (§III-B..D, eqs. 5-9, Table I).
advisor:
  ros__parameters:
    clearance:
      r_stop_m: 1.0                  # emergency threshold, Table I
      r_avoid_m: 2.0                 # avoidance threshold, Table I
      r_clear_m: 5.0                 # nominal clearance; caps the free-space score, design (§A2)
      contact_margin_m: 0.1          # body radius + this = the swept disk of A_avoid, design (§A4)
    speed:
      v_stop_mps: 0.5                # Table I
      v_avoid_mps: 2.0               # Table I
      v_clear_mps: 4.0               # Table I
    sector:                          # tolerated half-widths around ψ_adv
      emergency_half_width_deg: 30.0 # Δψ_emg = π/6, Table I
      avoidance_half_width_deg: 18.0 # Δψ_avoid = π/10, Table I
      nominal_half_width_deg: 10.0   # Δψ_nom = π/18, Table I
    free_space:
      top_k: 2                       # top-K clearance directions, Table I
      goal_alignment_weight: 0.20    # δ, Table I; meaning: design (§A2)
      window_half_width_deg: 10.0    # rays judged together for one direction, design (§A2, §A4)
    battery:
      warn: 0.25                     # b_warn, Table I
      critical: 0.05                 # b_crit, Table I
    stuck:
      window_steps: 10               # W_stuck, Table I
      min_progress_m: 1.0            # ε_prog, Table I
      cooldown_steps: 40             # T_cool, Table I
    weights:                         # (ω_avoid, ω_rec, ω_exp) per regime, eq. 9, Table I
      emergency: { avoid: 0.55, recommend: 0.35, explore: 0.10 }
      avoidance: { avoid: 0.35, recommend: 0.40, explore: 0.25 }
      nominal: { avoid: 0.15, recommend: 0.30, explore: 0.55 }
