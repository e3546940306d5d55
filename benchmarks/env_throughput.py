"""Env throughput against the physics ceiling and against TorchRL's stock per-world path.

For each contact preset and N, it times ``LeggedEnv`` stepping a random policy (resets
included, as in training), records every step's initial states, controls and warm
starts, and replays exactly those through ``mujoco.rollout`` with the same models and
threads: that replay is the physics ceiling (control steps/s = physics steps/s ÷ substeps).
Env steps and their replays are interleaved step by step, so both see the same machine
conditions. The full FACET env (every transform, ``make_facet_env``) is measured the
same way.
The stock path is TorchRL's ``GymWrapper`` over a lean single-world gymnasium Go2 env
(plain ``mj_step`` on the same model and contact preset), serial and in
``ParallelEnv(2)``; the best of the two is the reference.

    python benchmarks/env_throughput.py                  # the README's table
    python benchmarks/env_throughput.py --presets pgs --sizes 1024 --steps 50 --facet-sizes 1024
"""

from __future__ import annotations

import argparse
import functools
import logging
import time

import gymnasium as gym
import mujoco
import numpy as np
import torch

from facet_trl import make_facet_env
from facet_trl.envs import LeggedEnv, get_robot
from facet_trl.envs.contact import get_contact_preset
from facet_trl.envs.model_builder import build_model

_CONTROL = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED)


def _make(preset: str, n: int, threads: int, facet: bool):
    if facet:
        return make_facet_env({"env": {"num_envs": n, "num_threads": threads, "contact": preset}})
    env = LeggedEnv(num_envs=n, num_threads=threads, contact=preset)
    env.set_seed(0)
    return env


def time_env(
    preset: str, n: int, steps: int, threads: int, warmup: int = 20, facet: bool = False, action_std: float = 1.0
) -> tuple[float, float]:
    """(env steps/s, ceiling control steps/s) for one preset and batch size.

    Each timed env step is followed at once by a replay of exactly its physics inputs
    (initial states, controls, warm starts) through ``mujoco.rollout`` on the same
    models and thread pool, into separate buffers. Interleaving puts both measurements
    under the same machine conditions, which on a shared machine drift by ±15 % within
    minutes.
    """
    env = _make(preset, n, threads, facet)
    gen = torch.Generator().manual_seed(0)
    td = env.reset()
    for _ in range(warmup):
        td["action"] = action_std * torch.randn(n, 12, generator=gen)
        _, td = env.step_and_maybe_reset(td)
    sim = (env.base_env if facet else env).core.sim
    recorded = []
    original_step = sim.step

    def recording_step():
        recorded.append((sim.state.copy(), sim.control.copy(), sim.warmstart.copy()))
        original_step()

    sim.step = recording_step
    out_state, out_sensor = np.empty_like(sim.out_state), np.empty_like(sim.out_sensor)
    env_time = ceiling_time = 0.0
    resets = 0
    for _ in range(steps):
        td["action"] = action_std * torch.randn(n, 12, generator=gen)
        start = time.perf_counter()
        out, td = env.step_and_maybe_reset(td)
        middle = time.perf_counter()
        resets += int(out["next", "done"].sum())
        state, control, warmstart = recorded.pop()
        sim._pool.rollout(
            sim.models, sim._datas, state, control, control_spec=_CONTROL, skip_checks=True,
            nstep=sim.substeps, initial_warmstart=warmstart, state=out_state, sensordata=out_sensor,
        )
        env_time += middle - start
        ceiling_time += time.perf_counter() - middle
    env.close()
    logging.getLogger(__name__).info("%s N=%d: %.1f resets per step", preset, n, resets / steps)
    return n * steps / env_time, n * steps / ceiling_time


class SingleGo2(gym.Env):
    """A lean single-world gymnasium Go2 (what a stock per-world env does): 4 ``mj_step`` per
    control step on the same model, flat (qpos, qvel) observation, reset when fallen."""

    def __init__(self, preset: str = "pgs"):
        robot = get_robot("go2")
        self.model, index = build_model(robot, get_contact_preset(preset))
        self.data = mujoco.MjData(self.model)
        self.q0 = np.asarray(robot.default_joint_pos)
        self.qadr = index.joint_qpos
        n = self.model.nq + self.model.nv
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float64)
        self.action_space = gym.spaces.Box(-np.inf, np.inf, (12,), np.float32)

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.data.qpos, self.data.qvel])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[2] = 0.4
        self.data.qpos[self.qadr] = self.q0
        return self._obs(), {}

    def step(self, action):
        self.data.ctrl[:] = self.q0 + 0.5 * np.asarray(action)
        for _ in range(4):
            mujoco.mj_step(self.model, self.data)
        fallen = bool(self.data.qpos[2] < 0.15)
        return self._obs(), 0.0, fallen, False, {}


def time_stock(steps: int, preset: str) -> dict[str, float]:
    """Env steps/s of TorchRL's GymWrapper over one world, serial and ParallelEnv(2)."""
    from torchrl.envs import GymWrapper, ParallelEnv

    results = {}
    serial = GymWrapper(SingleGo2(preset))
    serial.rollout(10)
    start = time.perf_counter()
    serial.rollout(steps, break_when_any_done=False)
    results["GymWrapper serial"] = steps / (time.perf_counter() - start)
    serial.close()

    parallel = ParallelEnv(2, functools.partial(_wrapped, preset))
    parallel.rollout(10)
    start = time.perf_counter()
    parallel.rollout(steps, break_when_any_done=False)
    results["ParallelEnv(2)"] = 2 * steps / (time.perf_counter() - start)
    parallel.close()
    return results


def _wrapped(preset: str):
    from torchrl.envs import GymWrapper

    return GymWrapper(SingleGo2(preset))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--presets", nargs="+", default=["pgs", "mjx", "menagerie"])
    parser.add_argument("--sizes", nargs="+", type=int, default=[256, 1024])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--facet-sizes", nargs="*", type=int, default=[1024], help="N for the full FACET env (first preset)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--stock-steps", type=int, default=3000)
    parser.add_argument("--action-std", type=float, default=1.0, help="std of the random policy's Gaussian actions")
    parser.add_argument("--torch-threads", type=int, default=1, help="torch intra-op threads for the env's tensor work")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    torch.set_num_threads(args.torch_threads)

    rows = []
    for preset in args.presets:
        for n in args.sizes:
            env_sps, ceiling_sps = time_env(preset, n, args.steps, args.threads, action_std=args.action_std)
            rows.append((preset, n, env_sps, ceiling_sps))
            print(f"{preset:10s} N={n:5d}  LeggedEnv {env_sps:9.0f} steps/s   ceiling {ceiling_sps:9.0f} "
                  f"control steps/s ({ceiling_sps * 4:9.0f} physics steps/s)   ratio {env_sps / ceiling_sps:.2f}", flush=True)
    facet_rows = []
    for n in args.facet_sizes:
        env_sps, ceiling_sps = time_env(args.presets[0], n, args.steps, args.threads, facet=True, action_std=args.action_std)
        facet_rows.append((args.presets[0], n, env_sps, ceiling_sps))
        print(f"FACET env ({args.presets[0]}) N={n:5d}  {env_sps:9.0f} steps/s   ceiling {ceiling_sps:9.0f}   "
              f"ratio {env_sps / ceiling_sps:.2f}", flush=True)
    stock = time_stock(args.stock_steps, args.presets[0])
    best = max(stock.values())
    for name, sps in stock.items():
        print(f"stock ({args.presets[0]}) {name:18s} {sps:9.0f} steps/s")
    print()
    print("| preset | N | LeggedEnv steps/s | ceiling control steps/s | ratio | × stock |")
    print("|---|---|---|---|---|---|")
    for preset, n, env_sps, ceiling_sps in rows:
        print(f"| {preset} | {n} | {env_sps:,.0f} | {ceiling_sps:,.0f} | {env_sps / ceiling_sps:.2f} | {env_sps / best:.1f} |")
    for preset, n, env_sps, ceiling_sps in facet_rows:
        print(f"| FACET env, {preset} | {n} | {env_sps:,.0f} | {ceiling_sps:,.0f} | {env_sps / ceiling_sps:.2f} | {env_sps / best:.1f} |")
    print(f"\nstock path (best of serial / ParallelEnv(2)): {best:,.0f} steps/s")


if __name__ == "__main__":
    main()
