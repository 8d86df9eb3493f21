# The mission as the simulator (or the vehicle's mission manager) knows it at one step.

uint8 RUNNING=0
uint8 SUCCESS=1
uint8 COLLISION=2
uint8 BATTERY_DEPLETED=3
uint8 TIMEOUT=4

std_msgs/Header header
uint32 episode
uint32 step
# Delivery goals g_1..g_K in the map frame, and whether each has been visited.
geometry_msgs/Point[] goals
bool[] visited
# Terminal destination g_f.
geometry_msgs/Point terminal
# Moving-target delivery: whether a target exists, and where it is.
bool has_target
geometry_msgs/Point target
# RUNNING until the episode ends, then its outcome.
uint8 outcome
# Undiscounted return so far.
float64 episode_return
# The Gymnasium step contract: r_t of the step that led here (eqs. 11-13; 0 at step 0), and whether
# that step ended the episode in a true terminal state (success, collision, battery depletion) or
# by the horizon T_max (timeout). A learner stores (s_t, a_t, reward, s_{t+1}, terminated).
float64 reward
bool terminated
bool truncated
# How the vehicle got here from the previous step: `held` when no valid command was in force (the
# first step of an episode, the realtime watchdog), else the stamp and twist of the command it
# executed, as received. A learner learns from a step only if that command is its own.
bool held
builtin_interfaces/Time executed_stamp
geometry_msgs/Twist executed
