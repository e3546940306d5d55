"""Network modules: normaliser statistics, actor and critic built from the env's specs."""

import torch

from facet_trl.modules.normalizer import EmpiricalNormalizer


def test_normalizer_matches_batch_statistics_and_freezes():
    g = torch.Generator().manual_seed(0)
    data = [3.0 + 2.0 * torch.randn(n, 4, 5, generator=g) for n in (7, 30, 1)]
    norm = EmpiricalNormalizer(5)
    for batch in data:
        norm.update(batch)
    flat = torch.cat([d.reshape(-1, 5) for d in data])
    assert torch.allclose(norm.mean, flat.mean(0), atol=1e-5)
    assert torch.allclose(norm.var, flat.var(0, unbiased=False), atol=1e-4)
    assert int(norm.count) == flat.shape[0]
    out = norm(flat)
    assert torch.allclose(out.mean(0), torch.zeros(5), atol=1e-4) and torch.allclose(out.std(0, unbiased=False), torch.ones(5), atol=1e-3)
    norm.freeze()
    before = norm.state_dict()
    norm.update(100.0 + torch.randn(50, 5))
    assert all(torch.equal(before[k], v) for k, v in norm.state_dict().items())
    restored = EmpiricalNormalizer(5)
    restored.load_state_dict(norm.state_dict())
    assert bool(restored.frozen) and torch.equal(restored(flat), norm(flat))


def test_forward_does_not_change_the_statistics():
    norm = EmpiricalNormalizer(3)
    norm.update(torch.randn(10, 3))
    mean = norm.mean.clone()
    norm.train()
    norm(torch.randn(10, 3) + 5.0)
    assert torch.equal(norm.mean, mean)


from conftest import requires_go2  # noqa: E402


@requires_go2
def test_actor_and_critic_from_the_facet_env_specs():
    import pytest

    from facet_trl import make_facet_env
    from facet_trl.config import ConfigError
    from facet_trl.modules import ActorCriticConfig, make_actor, make_critic

    env = make_facet_env({"env": {"num_envs": 4}})
    actor, critic = make_actor(env.observation_spec, env.action_spec), make_critic(env.observation_spec)
    rollout = env.rollout(5, actor, break_when_any_done=False)
    assert rollout["action"].shape == (4, 5, 12) and rollout["action_log_prob"].shape == (4, 5)
    assert torch.allclose(rollout["scale"], torch.ones(4, 5, 12))  # exp(0): state-independent initial std
    values = critic(rollout.exclude("next"))["state_value"]
    assert values.shape == (4, 5, 1) and torch.isfinite(values).all()
    net = actor.module[0][0].module  # the ConcatMLP behind "loc"
    keys = ActorCriticConfig().actor_keys
    net.normalizer.update(net.inputs(*[rollout[k] for k in keys]))
    assert int(net.normalizer.count) == 20 and net.normalizer.mean.shape == (27 + 117 + 49 + 6,)
    with pytest.raises(ConfigError, match=r"actor inputs \['estimate'\]"):
        make_actor(env.observation_spec, env.action_spec, ActorCriticConfig(actor_keys=("policy", "estimate")))
