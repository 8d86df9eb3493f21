# How the node graph runs — modes, rates, queue depths, episode counts — not what it computes.
# Each node merges its block here with its block in the other files (and `/**` into every node);
# set any of these with `--ros-args -p graph.KEY:=VALUE`. Sources: "design" = docs/design.md.
/**:
  ros__parameters:
    graph:
      seed: 0                    # run seed: episode i flies world_seed(seed, i), as `sarcoach train` (§G2)
      episodes: 3                # episodes to run, then the simulator and learner exit (0: until stopped)
      first_episode: 0           # index of the first episode: to go on after `sarcoach train --episodes N`, N (§G2)
      history_depth: 1000        # KeepLast depth of every subscription; rustdds keeps 64 otherwise (§G3)
      mode: lockstep             # lockstep: one step per command stamped with that step; realtime: fixed rate, learning on its own thread (§G1, §G6)
      network_wait_s: 5.0        # wait this long at start for an interface with an IPv4 address; a participant made before has no locator (§G7)
      ingress_filter: true       # in-kernel filter on the node's UDP sockets: drops non-RTPS datagrams, foreign sources under LOCALHOST, oversized DATA_FRAG claims (§G8)
      log_every_s: 1.0           # at most one log line per this many seconds per kind of rejected input, with a count of those left out (§G9)
      resync_after_s: 1.0        # lockstep: a node that completed no step for this long takes the next complete step, whatever its stamp — back in step after forged or out-of-order steps (§G11)
      unique_check_s: 1.0        # at start, listen this long for another node of our name on the domain (ros_discovery_info) and refuse to start if there is one (§G11)
      unobserved_range_m: 2.0    # a vehicle's scan: a 10° sector no valid ray falls in (outside the field of view, only NaN) reads this, m — r_safe, so that the advisor neither flies fast into it nor brakes for it (§G17)
      sample_wait_ms: 10         # realtime: a step waits this long for the vehicle's scan/odom/battery/target of its own stamp, then takes the newest of each (drivers stamp independently) (§G20)
      stale_after_ms: 500        # realtime: a vehicle input received longer ago than this is stale; a step with a stale input is not acted on and the learner commands a hold (§G20)
      tf_wait_s: 1.0            # a step the transforms of tf_static cannot place waits this long for tf_static, then the node reads the dynamic tf too (at once if tf_static came without the transform); until then tf, a message per step, is left unread (§G18)
      quiet_warn_s: 5.0          # a node that completed no step for this long logs it, naming its inputs' matched publishers (simulator or vehicle gone, or not started), again after twice as long, and so on
      left_after_s: 1.0          # the learner stops once the simulator's `mission` writer has been gone this long (the mission node: the vehicle's `scan` writer); a writer made again after a dead reader held it back is gone for a moment (§G13)
      max_sample_bytes: 65536    # largest sample a DATA_FRAG may claim past the filter, bytes, at most 1 MiB: the 100×100 map is ~10 kB (the simulator refuses a map larger); a LaserScan takes 4 bytes per ray, 8 with intensities; drops are logged (§G8)
simulator:
  ros__parameters:
    graph:
      rate_hz: 20.0              # realtime step rate, Hz
      watchdog_ms: 250           # realtime: no valid command for this long → hold position, log it (§G4)
      resend_ms: 200             # lockstep: republish the current step when no command has come (§G1)
      startup_timeout_s: 30.0    # lockstep: give up if no command ever comes
      min_mission_readers: 0     # lockstep: before step 0 also wait (up to startup_timeout_s) for this many readers of `mission` (mission.sh --bag sets advisor + learner + recorder = 3, so the bag starts at step 0)
      odom_in_map: [0.0, 0.0, 0.0]  # where the simulated odometry frame sits in the map, x m, y m, yaw deg (tf_static map → odom); non-zero acts out a vehicle whose odometry is offset from the map (§G18)
      wall_stamps: false         # realtime: stamp each message with the wall clock as it goes out, as a vehicle's independent drivers do (the scan, odometry and battery of a step then differ; the mission goes with the scan) (§G20)
      laser_yaw_deg: 0.0         # the simulated laser's yaw on the body, deg, a multiple of 360/N_θ; non-zero: scans in frame `laser`, tf_static base_link → laser (§G18)
advisor:
  ros__parameters:
    graph:
      markers: true              # publish `markers` (visualization_msgs/MarkerArray, latched) beside each advice: goals, target, advised heading and sector, A_rec/A_avoid, regime (§G21)
      marker_arrow_m: 4.0        # advised-heading arrow length and tolerated-sector radius, m (display only)
      marker_line_m: 0.2         # marker line width, m (display only)
      marker_text_m: 1.2         # regime text height, m (display only)
learner:
  ros__parameters:
    graph:
      method: hsac               # dqn | hdqn | hdqn-no-maer | sac | hsac | hsac-no-maer | advisor-only; beyond the paper: sac-shield | dqn-shield | hsac-soft-cap | hdqn-soft-cap | sac-jsrl | dqn-jsrl | sac-bc | sac-residual (docs/design.md §L8, §L9, §L11, §L12)
      execution: own             # how its actions are executed: own (the method's) | arbitrated | learner | collision-shield | caps-in-shield (docs/design.md §L8)
      explore: true              # ε-greedy / stochastic actions (false: greedy deployment)
      learning: true             # online updates
      save_every_episodes: 0     # also checkpoint every this many episodes (0: only at shutdown)
mission:
  ros__parameters:
    graph:                       # sarcoach-mission: the mission of a vehicle that is not our simulator (§G15, §G16)
      task: multi_goal           # multi_goal | moving_target (the target comes on `target`)
      goals_m: [10.0, 10.0]      # delivery goals g_1..g_K in the map frame, x, y pairs, m (multi-goal)
      terminal_m: [20.0, 20.0]   # terminal destination g_f in the map frame, x, y, m (multi-goal)
      collision_range_m: 0.3     # a scan return this close counts as a collision: the airframe disk (uav.body_radius_m 0.25) plus a margin for the 10° ray spacing (§G16)
      watchdog_ms: 250           # realtime: the newest command is what the vehicle flew if it is younger than this, else it held position
recorder:
  ros__parameters:
    graph:
      chunk_bytes: 262144        # MCAP chunk size, bytes (uncompressed); a chunk reaches the file whole or not at all (§G13)
      flush_every_s: 1.0         # end the chunk and flush at least this often: a recorder killed with SIGKILL loses at most this many seconds, `--reindex` recovers the rest (§G13)
