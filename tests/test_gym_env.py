"""The gymnasium interfaces step the same simulation as LeggedEnv."""

import gymnasium as gym
import numpy as np
import torch
from conftest import requires_go2

from facet_trl.envs import LeggedEnv, LeggedVectorEnv

pytestmark = requires_go2


def test_vector_env_matches_torchrl_env():
    vec = LeggedVectorEnv(num_envs=3)
    env = LeggedEnv(num_envs=3)
    obs, _ = vec.reset(seed=5)
    env.set_seed(5)
    td = env.reset()
    assert vec.observation_space.contains(obs)
    gen = torch.Generator().manual_seed(0)
    for _ in range(20):
        action = 0.3 * torch.randn(3, 12, generator=gen)
        obs, reward, terminated, _truncated, _ = vec.step(action.numpy())
        td["action"] = action
        td = env.step(td)["next"]
    np.testing.assert_array_equal(obs["joint_pos"], td["joint_pos"].numpy())
    assert reward.shape == (3,) and terminated.dtype == bool


def test_vector_env_autoresets_in_the_same_step():
    vec = gym.make_vec("facet_trl/Go2-v0", num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=3)
    vec.reset(seed=0)
    for _ in range(3):
        obs, _, _terminated, truncated, info = vec.step(np.zeros((2, 12), np.float32))
    assert truncated.all() and info["_final_obs"].all()
    np.testing.assert_allclose(obs["base_height"], 0.4)  # already the next episode's first observation
    assert (info["final_obs"]["base_height"] < 0.4).all()


def test_external_wrench_reaches_the_simulation():
    vec = LeggedVectorEnv(num_envs=2)
    vec.reset(seed=0)
    vec.set_external_wrench(np.array([[50.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    for _ in range(10):
        obs, *_ = vec.step(np.zeros((2, 12), np.float32))
    np.testing.assert_allclose(obs["applied_ext_force"][0], [50.0, 0.0, 0.0])
    assert obs["base_pos_w"][0, 0] > obs["base_pos_w"][1, 0] + 0.01


def test_single_world_env():
    env = gym.make("facet_trl/Go2-v0")
    obs, _ = env.reset(seed=0)
    obs, reward, terminated, _truncated, _ = env.step(np.zeros(12, np.float32))
    assert obs["joint_pos"].shape == (12,) and reward == 0.0 and not terminated
