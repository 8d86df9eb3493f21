#!/usr/bin/env python3
"""Core-hours of `sarcoach reproduce --preset paper`, extrapolated from a finished quick preset.

Usage: python3 results/estimate_cost.py results/quick/runs.jsonl DQN_MS SAC_MS STEP_US
  DQN_MS, SAC_MS: median milliseconds of one gradient step (cargo bench -p sarcoach-learn)
  STEP_US: microseconds of one environment step including acting (advisor + inference)

Per unit kind and method it takes the mean gradient steps and environment steps per episode seen
in the quick preset, multiplies by the paper's episode counts, and prints a low estimate (episode
lengths as in the quick preset) and a high one (every training episode runs to T_max = 800 steps,
with the method's update schedule: DQN every 4 steps, SAC every step).
"""
import collections
import json
import sys

path, dqn_ms, sac_ms, step_us = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
upd_s = lambda m: (dqn_ms if "dqn" in m else sac_ms) / 1000.0
freq = lambda m: 4 if "dqn" in m else 1
deploy = collections.defaultdict(lambda: [0, 0, 0])  # method -> episodes, updates, steps
train = collections.defaultdict(lambda: [0, 0, 0])
for line in open(path):
    r = json.loads(line)
    if r["kind"] == "deploy":
        e = r["episode"]
        d = deploy[e["method"]]
        d[0] += 1; d[1] += e["updates"]; d[2] += e["steps"]
    else:
        t = train[r["method"]]
        t[0] += len(r["curve"]); t[1] += r["updates"]; t[2] += sum(c["steps"] for c in r["curve"])

# Paper counts (§IV-C) per method: deployment episodes, training episodes, frozen test episodes.
seeds, maps, n_test = 5, 50, 200
deploy_configs = {"dqn": 3, "hdqn": 3, "sac": 3 + 3, "hsac": 3 + 3, "advisor-only": 3 + 1, "hsac-no-maer": 1}
train_eps = {"dqn": 2000 + 5000, "hdqn": 2000 + 5000, "sac": 2 * 5000 + 2000, "hsac": 2 * 5000 + 2000, "hsac-no-maer": 5000}
low = high = 0.0
missing = []
for m, k in deploy_configs.items():
    n = k * seeds * maps
    learns = m != "advisor-only"
    high += n * (800 / freq(m) * (upd_s(m) if learns else 0) + 800 * step_us * 1e-6)
    eps, upd, steps = deploy[m]
    if eps == 0:
        missing.append(f"deploy {m}")
        continue
    low += n * (upd / eps * (upd_s(m) if learns else 0) + steps / eps * step_us * 1e-6)
for m, n in train_eps.items():
    runs = n * seeds
    high += runs * (800 / freq(m) * upd_s(m) + 800 * step_us * 1e-6)
    eps, upd, steps = train[m]
    if eps == 0:
        missing.append(f"train {m}")
        continue
    low += runs * (upd / eps * upd_s(m) + steps / eps * step_us * 1e-6)
if missing:
    print("warning: no quick-preset data for " + ", ".join(missing) + " (left out of the low estimate)")
print(f"paper preset: {low / 3600:.0f} core-hours (quick-preset episode lengths) to {high / 3600:.0f} core-hours (every episode to T_max)")
for m in sorted(set(deploy) | set(train)):
    d, t = deploy[m], train[m]
    print(f"  {m:14s} deploy: {d[2] / max(d[0], 1):6.1f} steps/episode, {d[1] / max(d[0], 1):6.1f} updates/episode;"
          f" training: {t[2] / max(t[0], 1):6.1f} steps/episode, {t[1] / max(t[0], 1):6.1f} updates/episode")
