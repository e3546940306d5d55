"""PPO with our modules learns the impedance-tracking task of a point mass."""

import pytest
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


def test_the_adaptive_rate_follows_the_kl_within_its_bounds():
    from facet_trl.config import ConfigError
    from facet_trl.training.ppo import adaptive_kl_lr

    assert adaptive_kl_lr(3e-5, kl=0.05, desired_kl=0.01) == pytest.approx(2e-5, rel=1e-12)  # above 2 x desired: / 1.5
    assert adaptive_kl_lr(3e-5, kl=0.001, desired_kl=0.01) == 3e-5 * 1.5  # below half: x 1.5
    assert adaptive_kl_lr(3e-5, kl=0.01, desired_kl=0.01) == 3e-5  # within: unchanged
    assert adaptive_kl_lr(1.2e-5, kl=0.05, desired_kl=0.01) == 1e-5  # rsl_rl's floor
    assert adaptive_kl_lr(1.2e-5, kl=0.05, desired_kl=0.01, lr_min=1e-6) == pytest.approx(1.2e-5 / 1.5, rel=1e-12)
    assert adaptive_kl_lr(9e-3, kl=0.0, desired_kl=0.01) == 1e-2  # and ceiling

    torch.manual_seed(0)  # a PPO update whose minibatches after the first overshoot a tiny KL target ends at the floor
    env = _env(n=16)
    small = NetworkConfig(hidden=(16,))
    cfg = ActorCriticConfig(actor=small, critic=small, actor_keys=("command", "body_vel"), critic_keys=("command", "body_vel"))
    actor, critic = make_actor(env.observation_spec, env.action_spec, cfg), make_critic(env.observation_spec, cfg)
    ppo = PPO(actor, critic, PPOConfig(steps_per_env=8, epochs=8, minibatches=4, lr=1e-3, lr_schedule="adaptive_kl",
                                       desired_kl=1e-12, lr_min=2e-4))
    with torch.no_grad():
        batch = env.rollout(8, actor, break_when_any_done=False)
    out = ppo.update(batch)
    assert out["lr"] == 2e-4  # every minibatch but the first overshoots the tiny target: the floor holds it
    # the rate of each optimiser step: the first minibatch's KL is zero (the policy has not moved yet), so the second
    # step's rate is 1.5 x; every later minibatch overshoots (the KL is the policy's drift since the rollout)
    steps = [1e-3] + [max(2e-4, 1.5e-3 / 1.5**k) for k in range(31)]
    assert out["lr_mean"] == pytest.approx(sum(steps) / 32, rel=1e-9)
    for bad in (0.0, 2e-3):
        with pytest.raises(ConfigError, match=r"ppo\.lr_min must be in"):
            PPOConfig(lr=1e-3, lr_min=bad)
