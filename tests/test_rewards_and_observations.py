"""Reward terms and observation groups."""

import pytest
import torch
from conftest import requires_go2
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from facet_trl import make_facet_env, make_velocity_env
from facet_trl.config import ConfigError
from facet_trl.math import quat_from_yaw
from facet_trl.transforms import TERMS, FacetRewards
from facet_trl.transforms.observation_groups import reference_lag, reference_targets

TRACKING = ("impedance_pos", "impedance_vel", "impedance_yaw_pos", "impedance_yaw_vel", "impedance_acc")


def _fake_step(n=5, k=3, seed=0):
    g = torch.Generator().manual_seed(seed)

    def r(*shape):
        return torch.randn(*shape, generator=g)

    return TensorDict({
        ("impedance", "pos"): r(n, 1, 3), ("impedance", "vel"): r(n, 1, 3), ("impedance", "ref_pos"): r(n, k, 1, 3),
        ("impedance", "ref_vel"): r(n, k, 1, 3), ("impedance", "ref_acc"): r(n, 1, 3), ("impedance", "step"): torch.arange(n),
        "base_lin_acc_w": r(n, 3), "command_vel": r(n, 16), "base_lin_vel_b": r(n, 3), "base_ang_vel_w": r(n, 3),
        "base_ang_vel_b": r(n, 3), "base_height": r(n, 1), "joint_torque": r(n, 12), "joint_vel": r(n, 12),
        "joint_acc": 100 * r(n, 12), "last_action": r(n, 12), "prev_action": r(n, 12),
        "feet_first_contact": r(n, 4) > 0, "feet_last_air_time": r(n, 4).abs(), "undesired_contact": r(n, 9) > 0,
        "feet_height": r(n, 4).abs(), "feet_contact_force_w": 50 * r(n, 4, 3),
    }, batch_size=[n])


def _on_reference(td):
    td = td.clone()
    k = td["impedance", "ref_pos"].shape[1]
    td["impedance", "ref_pos"] = td["impedance", "pos"].unsqueeze(1).expand(-1, k, -1, -1).clone()
    td["impedance", "ref_vel"] = td["impedance", "vel"].unsqueeze(1).expand(-1, k, -1, -1).clone()
    td["impedance", "ref_acc"] = torch.cat([td["base_lin_acc_w"][:, None, :2], td["impedance", "ref_acc"][..., 2:]], -1)
    return td


def test_perfect_tracking_maximises_every_tracking_term():
    td = _fake_step()
    perfect = _on_reference(td)
    for name in TRACKING:
        term = TERMS[name]
        best = term.fn(perfect, **term.defaults)
        assert torch.allclose(best, torch.ones_like(best)), name  # exp(0) - 0 = 1, the maximum
        assert (term.fn(td, **term.defaults) < best).all(), name


def test_velocity_tracking_quadratic_cost_keeps_a_slope_at_large_errors():
    term = TERMS["track_lin_vel_xy"]
    td = _fake_step(n=4)
    td["command_vel"] = torch.zeros(4, 16)
    td["command_vel"][:, 0] = 1.5
    td["base_lin_vel_b"] = torch.tensor([[1.5, 0, 0], [1.0, 0, 0], [0.5, 0, 0], [0.0, 0, 0]])
    plain = term.fn(td, sigma=0.25, quadratic=0.0)
    cost = term.fn(td, sigma=0.25, quadratic=0.5)
    err2 = torch.tensor([0.0, 0.25, 1.0, 2.25])
    torch.testing.assert_close(plain, torch.exp(-err2 / 0.25))
    torch.testing.assert_close(cost, plain - 0.5 * err2)
    assert plain[3] - plain[2] > -0.02 and cost[3] - cost[2] < -0.6  # standing vs 0.5 m/s at a 1.5 m/s command


def test_oscillator_pays_a_trot_in_phase_and_nothing_for_standing():
    # one step per env over a gait cycle (25 steps at 2 Hz, 50 Hz control); FL and RR swing while sin(phase) > 0
    term = TERMS["oscillator"]
    step = torch.arange(25)
    phase = term.defaults["omega"] * term.defaults["dt"] * step[:, None] + torch.tensor(term.defaults["phase"])
    swing = torch.sin(phase) > 0
    weight = term.defaults["weight"]

    def reward(height, load):
        td = TensorDict({("impedance", "step"): step, "feet_height": height,
                         "feet_contact_force_w": torch.stack([torch.zeros_like(load)] * 2 + [load], -1)}, batch_size=[25])
        return term.fn(td, **term.defaults)

    stand = reward(torch.zeros(25, 4), torch.full((25, 4), weight / 4))
    trot = reward(0.08 * swing.float(), weight / 2 * (~swing).float())
    anti = reward(0.08 * (~swing).float(), weight / 2 * swing.float())
    torch.testing.assert_close(stand, torch.zeros(25), atol=1e-6, rtol=0)  # diagonal pairs cancel
    assert (trot >= 0).all() and trot.mean() > 0.5  # (0.08 m + 0.4 load) x |sin| summed over the feet
    torch.testing.assert_close(anti, -trot)


def test_every_term_is_finite_for_random_inputs():
    for seed in range(5):
        td = _fake_step(seed=seed)
        for name, term in TERMS.items():
            assert torch.isfinite(term.fn(td, **term.defaults)).all(), name


def test_weights_and_params_come_from_the_config():
    td = _fake_step()
    rewards = FacetRewards({"survival": 2.5, "base_height_l1": {"weight": 3.0, "target": 0.3}})
    out = rewards._call(td.clone())
    assert torch.allclose(out["reward_terms", "survival"], torch.full((5, 1), 2.5))
    assert torch.allclose(out["reward_terms", "base_height_l1"], -3.0 * (td["base_height"] - 0.3).abs())
    assert torch.allclose(out["reward"], out["reward_terms", "survival"] + out["reward_terms", "base_height_l1"])
    assert FacetRewards(clip_min=0.0)._call(td.clone())["reward"].min() >= 0


@pytest.mark.parametrize(
    "terms, message",
    [({"impedance_poz": 1.0}, "unknown reward term 'impedance_poz'"),
     ({"base_height_l1": {"weight": 1.0, "taget": 0.3}}, "reward term 'base_height_l1': unknown parameter"),
     ({"survival": "a lot"}, "reward term 'survival': weight must be a number")],
)
def test_bad_reward_config_is_named(terms, message):
    with pytest.raises(ConfigError, match=message):
        FacetRewards(terms)


@requires_go2
def test_missing_reward_input_fails_with_the_term_name():
    from torchrl.envs import TransformedEnv

    from facet_trl.envs import LeggedEnv

    env = TransformedEnv(LeggedEnv(num_envs=2), FacetRewards({"impedance_acc": 1.0}))  # no reference model
    with pytest.raises(ConfigError, match="reward term 'impedance_acc' needs"):
        _ = env.observation_spec


@requires_go2
@pytest.mark.parametrize("make", [make_facet_env, make_velocity_env])
def test_specs_of_the_full_envs(make):
    check_env_specs(make({"env": {"num_envs": 4, "randomization": {"enabled": True}},
                          "forces": {"impulse_prob": 0.2}}))


@requires_go2
def test_policy_group_layout_and_history():
    env = make_facet_env({"env": {"num_envs": 3}, "observations": {"noise": False}})
    td = env.reset()
    gen = torch.Generator().manual_seed(0)
    steps = []
    for _ in range(4):
        td["action"] = torch.randn(3, 12, generator=gen)
        td = env.step(td)["next"]
        steps.append(td)
    policy = td["policy"]
    assert policy.shape == (3, 117)
    for i in range(3):  # newest first
        old = steps[-1 - i]
        assert torch.allclose(policy[:, 3 * i : 3 * i + 3], old["projected_gravity"])
        assert torch.allclose(policy[:, 9 + 12 * i : 21 + 12 * i], old["joint_pos"])
        assert torch.allclose(policy[:, 45 + 12 * i : 57 + 12 * i], old["joint_vel"])
        assert torch.allclose(policy[:, 81 + i : 117 : 3], old["filtered_action"])  # joint-major
    assert td["priv"].shape == (3, 3 + 3 + 3 + 4 + 12 + 24) and td["ext"].shape == (3, 6)


def random_action_steps(extra_groups: dict, n: int, forces: dict | None = None):
    """A 3-env noise-free FACET env with the policy group plus ``extra_groups``, and its reset and ``n`` steps of
    random actions (the ``next`` tensordicts, oldest first)."""
    groups = {"policy": ["gravity", "joint_pos", "joint_vel", "actions"], **extra_groups}
    env = make_facet_env({"env": {"num_envs": 3}, "observations": {"noise": False, "groups": groups},
                          "forces": forces or {}})
    td = env.reset()
    gen = torch.Generator().manual_seed(0)
    steps = [td]
    for _ in range(n):
        td["action"] = 0.5 * torch.randn(3, 12, generator=gen)
        td = env.step(td)["next"]
        steps.append(td)
    return env, steps


@requires_go2
def test_accel_term_is_the_finite_difference_of_the_base_velocity_in_the_base_frame():
    from facet_trl.math import quat_rotate_inverse

    env, steps = random_action_steps({"imu": ["accel"]}, 5, {"impulse_prob": 0.3})
    imu = steps[-1]["imu"]
    assert imu.shape == (3, 9)
    dt = env.base_env.core.dt
    for i in range(3):  # newest first
        new, old = steps[-1 - i], steps[-2 - i]
        acc_w = (new["base_lin_vel_w"] - old["base_lin_vel_w"]) / dt
        assert torch.allclose(imu[:, 3 * i : 3 * i + 3], quat_rotate_inverse(new["base_quat_w"], acc_w), atol=1e-3)
    assert imu.abs().max() > 0.5  # the random actions shake the base


@requires_go2
def test_torque_term_is_the_history_of_the_applied_joint_torques():
    _, steps = random_action_steps({"motor": ["torque"]}, 4)
    td = steps[-1]
    assert td["motor"].shape == (3, 36)
    for i in range(3):  # newest first
        assert torch.equal(td["motor"][:, 12 * i : 12 * i + 12], steps[-1 - i]["joint_torque"].float())
    assert td["motor"].abs().max() > 1.0  # the PD loop works against gravity and the random actions


@requires_go2
def test_observation_noise_is_bounded_and_gravity_stays_unit():
    env = make_facet_env({"env": {"num_envs": 64}})
    td = env.reset()
    td["action"] = torch.zeros(64, 12)
    td = env.step(td)["next"]
    g = td["policy"][:, :3]
    assert torch.allclose(torch.linalg.vector_norm(g, dim=-1), torch.ones(64), atol=1e-5)
    noise = td["policy"][:, 9:21] - td["joint_pos"]
    assert 0.02 < noise.std() < 0.08 and noise.abs().max() <= 0.15 + 1e-5


@requires_go2
def test_term_noise_sets_one_terms_sigma():
    groups = {"policy": ["gravity", "joint_pos", "joint_vel", "actions"], "imu": ["accel"]}
    envs = [make_facet_env({"env": {"num_envs": 64}, "observations": {"noise": noise, "groups": groups,
                                                                       "term_noise": {"accel": 3.0}}})
            for noise in (False, True)]
    clean, noisy = [env.reset() for env in envs]
    for _ in range(2):
        clean["action"] = noisy["action"] = torch.zeros(64, 12)
        clean, noisy = envs[0].step(clean)["next"], envs[1].step(noisy)["next"]
    accel = noisy["imu"] - clean["imu"]
    joint_pos = noisy["policy"][:, 9:21] - clean["policy"][:, 9:21]
    assert 2.7 < accel.std() < 3.2 and accel.abs().max() <= 9.0 + 1e-4  # clipped at 3 sigma
    assert 0.04 < joint_pos.std() < 0.06  # the other terms keep their default
    with pytest.raises(ConfigError, match="term_noise: 'accell'"):
        make_facet_env({"observations": {"term_noise": {"accell": 1.0}}})
    with pytest.raises(ConfigError, match="term_noise: 'accel'"):
        make_facet_env({"observations": {"term_noise": {"accel": -1.0}}})


@requires_go2
def test_ext_group_is_the_wrench_in_the_base_frame_normalised():
    from facet_trl.math import quat_rotate_inverse
    from facet_trl.transforms import ScriptedForce

    env = make_facet_env({"env": {"num_envs": 2}, "observations": {"noise": False}})
    forces = next(t for t in env.transform if type(t).__name__ == "ExternalForces")
    forces.set_script(ScriptedForce("constant", start=0.0, duration=1.0, vector=(30.0, -10.0, 5.0), offset=(0.1, 0.0, 0.05)))
    td = env.reset()
    for _ in range(3):
        td["action"] = torch.zeros(2, 12)
        td = env.step(td)["next"]
    core = env.base_env.core
    quat = td["base_quat_w"]
    force_b = quat_rotate_inverse(quat, td["applied_ext_force"]) / (core.total_mass * 9.81)
    torque_b = quat_rotate_inverse(quat, td["applied_ext_torque"]) / torch.tensor(core.trunk_inertia)
    assert torch.allclose(td["ext"], torch.cat([force_b, torque_b], -1), atol=1e-5)
    assert td["applied_ext_force"].abs().sum() > 0 and all(0.01 < i < 0.2 for i in core.trunk_inertia)


@requires_go2
def test_partial_reset_of_the_facet_env_keeps_the_other_envs_state():
    env = make_facet_env({"env": {"num_envs": 6}, "forces": {"impulse_prob": 0.3}})
    td = env.reset()
    gen = torch.Generator().manual_seed(1)
    for _ in range(30):
        td["action"] = 0.3 * torch.randn(6, 12, generator=gen)
        td = env.step(td)["next"]
    before = td.clone()
    td["_reset"] = torch.tensor([True, False, True, False, False, True])[:, None]
    after = env.reset(td)
    keep = [1, 3, 4]
    for key in before.keys(True, True):
        if key in ("done", "terminated", "truncated"):
            continue
        assert torch.equal(after[key][keep], before[key][keep]), key
    assert (after["impedance", "step"][[0, 2, 5]] == 0).all() and (after["forces", "kind"][[0, 2, 5]] == 0).all()
    assert torch.equal(after["history", "joint_pos"][[0, 2, 5]][:, 0], after["history", "joint_pos"][[0, 2, 5]][:, 2])


@requires_go2
def test_facet_env_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="unknown key 'comand'"):
        make_facet_env({"comand": {}})
    with pytest.raises(ConfigError, match=r"unknown key 'command\.kp_rnage'"):
        make_facet_env({"command": {"kp_rnage": [1.0, 2.0]}})


@requires_go2
def test_set_seed_fixes_commands_forces_and_noise_too():
    def rollout(build_seed):
        env = make_facet_env({"seed": build_seed, "env": {"num_envs": 3}, "forces": {"impulse_prob": 0.2}})
        env.set_seed(11)
        gen = torch.Generator().manual_seed(0)
        td = env.reset()
        out = []
        for _ in range(15):
            td["action"] = 0.3 * torch.randn(3, 12, generator=gen)
            _, td = env.step_and_maybe_reset(td)
            out.append(torch.cat([td["command"], td["policy"], td["forces", "vector"]], -1))
        return torch.stack(out)

    assert torch.equal(rollout(0), rollout(5))


def test_reference_lag_is_the_targets_lead_over_the_robot_in_the_base_frame():
    k = 3
    ref_pos = torch.tensor([[[[1.0, 2.0, 0.1]], [[1.5, 2.0, 0.2]], [[2.0, 2.0, 0.3]]]])  # [1, K, 1, 3]
    ref_vel = torch.tensor([[[[1.5, 0.0, 0.4]]] * k])
    td = TensorDict({"base_quat_w": quat_from_yaw(torch.tensor([torch.pi / 2])),
                     ("impedance", "ref_pos"): ref_pos, ("impedance", "ref_vel"): ref_vel,
                     ("impedance", "pos"): torch.tensor([[[1.0, 1.0, 0.0]]]),
                     ("impedance", "vel"): torch.tensor([[[1.0, 0.0, 0.25]]])}, [1])
    targets, lag = reference_targets(td), reference_lag(td)
    assert targets.shape == lag.shape == (1, 8 * k)
    torch.testing.assert_close(lag[:, :3 * k], targets[:, :3 * k])  # the offsets are relative already
    # facing +y, a world velocity lead of +0.5 m/s along x is 0.5 m/s to the robot's right (-y in its frame)
    torch.testing.assert_close(lag[:, 3 * k:6 * k], torch.tensor([[0.0, -0.5, 0.0] * k]), atol=1e-6, rtol=0)
    torch.testing.assert_close(lag[:, 6 * k:7 * k], torch.full((1, k), 0.15))  # yaw rate less the robot's
    torch.testing.assert_close(lag[:, 7 * k:], targets[:, 7 * k:])  # the yaw errors
