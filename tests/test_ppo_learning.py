"""PPO with our modules learns the impedance-tracking task of a point mass."""

import torch
from point_mass import PointMassEnv
from torchrl.collectors import Collector
from torchrl.envs import Compose, StepCounter, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from facet_trl.modules import ActorCriticConfig, NetworkConfig, make_actor, make_critic
from facet_trl.training import PPO, PPOConfig
from facet_trl.training.ppo import normalized_nets, update_normalizers
from facet_trl.transforms import FacetRewards, ImpedanceCommand, ImpedanceCommandConfig, ImpedanceReference

TRACKING = {"impedance_pos": 1.0, "impedance_vel": 1.0, "impedance_yaw_pos": 1.0, "impedance_yaw_vel": 1.0}


def _env(n=64, seed=0):
    env = TransformedEnv(PointMassEnv(num_envs=n), Compose(
        ImpedanceCommand(ImpedanceCommandConfig(resample_steps=(40, 80)), quat_key=None, seed=seed),
        ImpedanceReference("smoothed"),
        FacetRewards(TRACKING),
        StepCounter(max_steps=100),
    ))
    env.set_seed(seed)
    return env


def _score(env, actor, steps=100):
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        return float(env.rollout(steps, actor, break_when_any_done=False)["next", "reward"].mean())


def test_ppo_learns_point_mass_impedance_tracking():
    torch.manual_seed(0)
    env = _env()
    small = NetworkConfig(hidden=(64, 64))
    cfg = ActorCriticConfig(actor=small, critic=small, actor_keys=("command", "body_vel"), critic_keys=("command", "body_vel"))
    actor, critic = make_actor(env.observation_spec, env.action_spec, cfg), make_critic(env.observation_spec, cfg)
    before = _score(_env(seed=7), actor)
    ppo = PPO(actor, critic, PPOConfig(steps_per_env=32, epochs=4, minibatches=4, lr=1e-3, entropy_coef_final=None))
    collector = Collector(env, actor, frames_per_batch=64 * 32, total_frames=40 * 64 * 32,
                          auto_register_policy_transforms=False)  # a feed-forward actor: no InitTracker needed
    nets = normalized_nets(actor, critic)
    for batch in collector:
        metrics = ppo.update(batch)
        update_normalizers(nets, batch)
    collector.shutdown()
    after = _score(_env(seed=7), actor)
    assert all(torch.isfinite(torch.tensor(v)) for v in metrics.values())
    assert after > before + 0.5, (before, after)  # four tracking terms, each at most 1
