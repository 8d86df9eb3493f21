# The rule-based advisor's advice for one step (paper §III-B..D, eqs. 5-9).

uint8 EMERGENCY=0
uint8 AVOIDANCE=1
uint8 NOMINAL=2

std_msgs/Header header
# Step of the episode the advice is for (the step number of the measurements it used).
uint32 step
# EMERGENCY, AVOIDANCE or NOMINAL.
uint8 regime
# Minimum LiDAR range, m.
float64 d_min
# Advised heading psi_adv in the map frame, rad (eq. 6).
float64 advised_heading
# Speed cap v_max^adv, m/s (eqs. 7-8 and the near-goal cap).
float64 speed_cap
# Half-width of the tolerated sector around the advised heading, rad.
float64 sector_half_width
# Active goal g_t in the map frame (eq. 5, or the observed target).
geometry_msgs/Point active_goal
# Recommended and avoided discrete action ids (direction index * levels + speed level).
uint8[] recommended
uint8[] avoided
# Arbitration weights (eq. 9).
float64 w_avoid
float64 w_rec
float64 w_exp
# Features (section III-C), map frame: bearing of the nearest LiDAR return, goal bearing (rad) and
# distance (m), free-space heading psi_free and repulsive heading psi_rep (rad).
float64 nearest_bearing
float64 goal_bearing
float64 goal_distance
float64 free_heading
float64 repulsive_heading
# The speed cap as the discrete action set applies it (docs/design.md A5), m/s:
# max(speed_cap, the slowest moving level v_max/(levels - 1) = 1 m/s), since a cap below that
# level would leave only hovering. Discrete actions faster than it are in A_avoid.
float64 discrete_speed_cap
# Active goal: delivery goal index; -1: the terminal destination; -2: the moving target.
int32 active_goal_index
# Whether the stuck detector has switched to the next-best goal (T_cool).
bool goal_switched
# The clearance geometry A_avoid was computed under (docs/design.md A4, A8), so that a learner
# applies the advisor's own test to a continuous action with none of its parameters: the
# stopping distance r_stop (m), the half-width of the rays judged together for one direction
# (rad), and the radius of the swept disk, airframe plus contact margin (m).
float64 r_stop
float64 clearance_window_half_width
float64 swept_radius
# The argument of mode-aware replay's risk weight (section III-E, docs/design.md L4), decided
# here: clamp((r_avoid - d_min) / (r_avoid - r_stop), 0, 1).
float64 risk
