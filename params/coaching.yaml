# Methods beyond the paper (docs/design.md §L9, §L11, §L12), read only by them (`sarcoach train`
# and `sarcoach evaluate` of sac-jsrl | dqn-jsrl | sac-bc | sac-residual): no method of the paper
# loads this file, so their parameters and fingerprints are those of the other four files alone.
# Sources: "design" = docs/design.md.
coaching:
  ros__parameters:
    jump_start:                  # the advisor flies the first h steps of each training episode, the learner the rest (Uchendu et al. 2022), design (§L9)
      initial_steps: 240         # h at the start: about the advisor's successful moving-target flight on the validation maps (210-233 steps, results/coaching)
      stages: 6                  # h falls to 0 in this many equal stages
      window_episodes: 20        # rolling success over this many episodes; the least a stage lasts
      tolerance: 0.8             # leave a stage once its rolling success reaches this fraction of the best so far
    behaviour_cloning:           # sac-bc: SAC's actor loss plus cloning toward the advisor's action where the critics value it higher (Q-filter, Nair et al. 2018), design (§L11)
      q_scale: 2.5               # cloning weight = the batch's mean |Q| / this (TD3+BC's α, Fujimoto & Gu 2021)
    residual:                    # sac-residual: executed = the advisor's action + scale × the actor's output, in the network encoding [−1, 1]² (Silver et al. 2018), design (§L12)
      scale: 0.5                 # the residual spans half the encoded range: from the advisor's pace the learner reaches full speed, or a stop
