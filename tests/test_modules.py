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


@requires_go2
def test_student_starts_equal_to_the_teacher():
    from torchrl.data import Unbounded
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from facet_trl import make_facet_env
    from facet_trl.modules import ActorCriticConfig, make_actor
    from facet_trl.modules.estimator import make_priv_encoder, student_from_teacher

    env = make_facet_env({"env": {"num_envs": 4}})
    td = env.reset()
    make_priv_encoder(env.observation_spec)(td)
    spec = env.observation_spec.clone()
    spec["priv_latent"] = Unbounded((4, 128))
    teacher = make_actor(spec, env.action_spec, ActorCriticConfig(actor_keys=("command", "policy", "priv_latent")))
    student = student_from_teacher(teacher, env.action_spec)
    assert student.in_keys == ["command", "policy", "priv_estimate"]
    own = dict(student.named_parameters())
    for name, value in teacher.named_parameters():
        assert torch.equal(own[name], value) and own[name].data_ptr() != value.data_ptr()  # equal copies
    student_td = td.exclude("priv_latent")
    student_td["priv_estimate"] = td["priv_latent"]
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        assert torch.equal(teacher(td.clone())["action"], student(student_td)["action"])


@requires_go2
def test_estimator_state_is_carried_and_reset_at_episode_start():
    from torchrl.envs import InitTracker

    from facet_trl import make_facet_env
    from facet_trl.modules.estimator import estimator_primer, make_estimator

    env = make_facet_env({"env": {"num_envs": 3}})
    estimator = make_estimator(env.observation_spec)
    env.append_transform(InitTracker())
    env.append_transform(estimator_primer(256))
    td = env.reset()
    assert td["estimator_hx"].shape == (3, 1, 256) and not td["estimator_hx"].any()
    for _ in range(4):
        td["action"] = torch.zeros(3, 12)
        estimator(td)
        td = env.step(td)["next"]
    carried = td["estimator_hx"].clone()
    assert carried.abs().sum() > 0  # the GRU state travels through the env's tensordict
    td["is_init"] = torch.tensor([[True], [False], [False]])
    first = estimator(td.clone())
    fresh = td.clone()
    fresh["estimator_hx"] = torch.zeros_like(carried)
    fresh["is_init"] = torch.ones(3, 1, dtype=torch.bool)
    from_zero = estimator(fresh)
    assert torch.allclose(first["priv_estimate"][0], from_zero["priv_estimate"][0], atol=1e-6)  # reset where is_init
    assert not torch.allclose(first["priv_estimate"][1], from_zero["priv_estimate"][1])
