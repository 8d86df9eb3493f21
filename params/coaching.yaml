# Methods beyond the paper (docs/design.md §L9), read only by them (`sarcoach train --method
# sac-jsrl | dqn-jsrl`): no method of the paper loads this file, so their parameters and
# fingerprints are those of the other four files alone. Sources: "design" = docs/design.md.
coaching:
  ros__parameters:
    jump_start:                  # the advisor flies the first h steps of each training episode, the learner the rest (Uchendu et al. 2022), design (§L9)
      initial_steps: 240         # h at the start: about the advisor's successful moving-target flight on the validation maps (210-233 steps, results/coaching)
      stages: 6                  # h falls to 0 in this many equal stages
      window_episodes: 20        # rolling success over this many episodes; the least a stage lasts
      tolerance: 0.8             # leave a stage once its rolling success reaches this fraction of the best so far
