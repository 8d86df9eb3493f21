#!/usr/bin/env python3
"""The Stable-Baselines3 anchor of `cargo bench -p sarcoach-learn --bench learn`: the same
workload on torch, one thread — a Double-DQN-sized DQN update and a SAC update at batch 256 on
2×256 ReLU networks (observation 44, 20 discrete / 2 continuous actions, Adam 3e-4, τ 0.005)
from a buffer prefilled with random transitions, and `predict` on one observation. Prints the
median time of each, and updates or predictions per second.

Set-up (a virtual environment, ~6 GB with torch):
    python3 -m venv /tmp/sb3 && /tmp/sb3/bin/pip install stable-baselines3
Run, beside the candle bench in the same session:
    /tmp/sb3/bin/python crates/learn/benches/sb3_anchor.py [--updates 200] [--predicts 2000]
"""
import argparse
import statistics
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN, SAC
from stable_baselines3.common.logger import configure

OBS, ACTIONS, BATCH, BUFFER = 44, 20, 256, 50_000


class Shape(gym.Env):
    """Only the spaces: the benchmark never steps an environment."""

    def __init__(self, discrete: bool):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (OBS,), np.float32)
        self.action_space = (
            gym.spaces.Discrete(ACTIONS) if discrete else gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        )

    def reset(self, seed=None, options=None):
        return np.zeros(OBS, np.float32), {}

    def step(self, action):
        return np.zeros(OBS, np.float32), 0.0, False, False, {}


def model(kind: str):
    net = dict(net_arch=[256, 256])
    if kind == "dqn":
        m = DQN("MlpPolicy", Shape(True), learning_rate=3e-4, buffer_size=BUFFER, batch_size=BATCH,
                tau=0.005, gamma=0.99, policy_kwargs=net, device="cpu", seed=0)
    else:
        m = SAC("MlpPolicy", Shape(False), learning_rate=3e-4, buffer_size=BUFFER, batch_size=BATCH,
                tau=0.005, gamma=0.99, policy_kwargs=net, device="cpu", seed=0)
    m.set_logger(configure(None, []))
    m._current_progress_remaining = 1.0
    rng = np.random.default_rng(0)
    for _ in range(BUFFER // 10):
        obs = rng.uniform(-1, 1, (1, OBS)).astype(np.float32)
        nxt = rng.uniform(-1, 1, (1, OBS)).astype(np.float32)
        act = (np.array([[rng.integers(ACTIONS)]]) if kind == "dqn"
               else rng.uniform(-1, 1, (1, 2)).astype(np.float32))
        m.replay_buffer.add(obs, nxt, act, np.array([rng.uniform(-1, 1)]), np.array([False]), [{}])
    return m


def median_s(f, n: int) -> float:
    f()  # warm-up
    times = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--updates", type=int, default=200)
    ap.add_argument("--predicts", type=int, default=2000)
    a = ap.parse_args()
    torch.set_num_threads(1)
    obs = np.zeros(OBS, np.float32)
    for kind in ["dqn", "sac"]:
        m = model(kind)
        u = median_s(lambda: m.train(gradient_steps=1, batch_size=BATCH), a.updates)
        p = median_s(lambda: m.predict(obs, deterministic=True), a.predicts)
        print(f"{kind}_update_b256: {u * 1e3:.2f} ms ({1 / u:.0f} updates/s); "
              f"{kind}_predict_1: {p * 1e6:.0f} µs ({1 / p:.0f}/s)")
    print(f"torch {torch.__version__}, {torch.get_num_threads()} thread")


if __name__ == "__main__":
    main()
