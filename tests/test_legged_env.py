"""LeggedEnv behaviour: specs, stance, terminations, resets, determinism, divergence, bad input."""

import math

import numpy as np
import pytest
import torch
from conftest import requires_go2
from torchrl.envs.utils import check_env_specs

from facet_trl.config import ConfigError
from facet_trl.envs import LeggedEnv

pytestmark = requires_go2


def _step(env, td, action):
    td["action"] = action
    return env.step(td)["next"]


@pytest.mark.parametrize("randomize", [False, True])
def test_check_env_specs(randomize):
    env = LeggedEnv(num_envs=4, randomization={"enabled": randomize})
    check_env_specs(env)


def test_zero_action_stance_settles():
    """PD about the default pose alone: the Go2 sags (Kp 25) into a still, upright stance.

    Under these gains the rear knees come to rest on the ground in every contact preset
    (measured; see the README's "Known behaviour"), so the env's knee-contact
    termination would fire: terminations are checked here for tilt and divergence, and
    ground contacts other than the feet are checked to be the rear knees only.
    """
    env = LeggedEnv(num_envs=64)
    td = env.reset()
    heights, tilted, diverged = [], False, False
    for _ in range(250):
        td = _step(env, td, torch.zeros(64, 12))
        heights.append(td["base_height"].squeeze(-1))
        tilted |= bool((td["projected_gravity"][:, :2].norm(dim=-1) >= 0.9).any())
        diverged |= bool(td["diverged"].any())
    heights = torch.stack(heights)
    last_second = heights[-50:]
    assert not tilted and not diverged
    assert (last_second > 0.18).all(), last_second.min()
    assert (last_second.amax(0) - last_second.amin(0)).max() < 0.01
    assert td["feet_contact"].all()
    weight = env.core.total_mass * 9.81
    feet_load = td["feet_contact_force_w"][..., 2].sum(-1)
    assert (feet_load > 0.8 * weight).all(), feet_load.min()
    touching = {b for b, hit in zip(env.robot.contact_bodies, td["undesired_contact"].any(0).tolist()) if hit}
    assert touching <= {"RL_calf", "RR_calf"}, touching


def test_upside_down_drop_terminates_within_one_second():
    env = LeggedEnv(num_envs=8)
    td = env.reset()
    sim = env.core.sim
    qpos = sim.state[:, sim.sl_qpos].copy()
    qpos[:, 2] = 0.4
    qpos[:, 3:7] = [0.0, 1.0, 0.0, 0.0]  # rolled over by pi about x
    sim.set_state(np.arange(8), qpos, np.zeros((8, env.core.model.nv)))
    ended = torch.zeros(8, dtype=torch.bool)
    for _ in range(int(1.0 / env.dt)):
        td = _step(env, td, torch.zeros(8, 12))
        ended |= td["terminated"].squeeze(-1)
    assert ended.all()


def test_partial_reset_leaves_other_worlds_untouched():
    env = LeggedEnv(num_envs=8)
    td = env.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(30):
        td = _step(env, td, 0.3 * torch.randn(8, 12, generator=gen))
    before = env.core.sim.state.copy()
    kept = td["joint_pos"][4:].clone()
    td["_reset"] = torch.tensor([True] * 4 + [False] * 4)[:, None]
    out = env.reset(td)
    after = env.core.sim.state
    np.testing.assert_array_equal(after[4:], before[4:])
    assert not np.allclose(after[:4], before[:4])
    assert torch.allclose(out["base_height"][:4], torch.full((4, 1), 0.4))
    assert torch.equal(out["joint_pos"][4:], kept)


def _random_rollout(seed: int, steps: int = 200):
    env = LeggedEnv(num_envs=6, randomization={"enabled": True})
    env.set_seed(seed)
    td = env.reset()
    gen = torch.Generator().manual_seed(seed)
    outs = []
    for _ in range(steps):
        td["action"] = 0.5 * torch.randn(6, 12, generator=gen)
        _, td = env.step_and_maybe_reset(td)
        outs.append(td.exclude("action").clone())
    return torch.stack(outs)


def test_same_seed_same_trajectories():
    a, b = _random_rollout(3), _random_rollout(3)
    assert (a == b).all()
    c = _random_rollout(4, steps=20)
    assert not torch.equal(a[:20]["joint_pos"], c["joint_pos"])


def test_nan_state_resets_that_world_only():
    env, ref = LeggedEnv(num_envs=4), LeggedEnv(num_envs=4)
    env.set_seed(1)
    ref.set_seed(1)
    td, td_ref = env.reset(), ref.reset()
    for _ in range(5):
        td, td_ref = _step(env, td, torch.zeros(4, 12)), _step(ref, td_ref, torch.zeros(4, 12))
    env.core.sim.state[2, env.core.sim.sl_qvel][7] = math.nan
    env.core.sim.state[2, 1 + 9] = math.nan  # a joint position
    td, td_ref = _step(env, td, torch.zeros(4, 12)), _step(ref, td_ref, torch.zeros(4, 12))
    assert td["diverged"].squeeze(-1).tolist() == [False, False, True, False]
    assert td["terminated"].squeeze(-1).tolist() == [False, False, True, False]
    assert env.divergence_count == 1
    for key, value in td.items():
        if value.dtype.is_floating_point:
            assert torch.isfinite(value).all(), key
    keep = [0, 1, 3]
    for key in ("base_pos_w", "joint_pos", "joint_vel", "feet_contact_force_w"):
        assert torch.equal(td[key][keep], td_ref[key][keep]), key
    assert torch.allclose(td["base_height"][2], torch.tensor([0.4]))  # restarted
    assert np.isfinite(env.core.sim.state).all()


def test_truncation_after_max_episode_steps():
    env = LeggedEnv(num_envs=2, max_episode_steps=5)
    td = env.reset()
    for i in range(5):
        td = _step(env, td, torch.zeros(2, 12))
        assert td["truncated"].all() == (i == 4)
    assert not td["terminated"].any() and td["done"].all()


def test_random_initial_episode_length_spreads_only_the_first_time_outs():
    """Each world's first episode starts at a random step, so they time out at spread steps; the next at 0."""
    n, steps = 32, 8
    env = LeggedEnv(num_envs=n, max_episode_steps=steps, random_initial_episode_length=True)
    td = env.reset()
    start = env.core.step_count.clone()
    assert ((start >= 0) & (start < steps)).all() and len(start.unique()) >= 5, start
    first_end = torch.full((n,), -1)
    for i in range(1, 2 * steps + 1):
        td = _step(env, td, torch.zeros(n, 12))
        assert not td["terminated"].any()
        ended = td["truncated"].squeeze(-1)
        first_end[ended & (first_end < 0)] = i
        td = env.reset(td.set("_reset", ended[:, None]).select("_reset"))
        if i == steps:  # each world's first episode lasted its remaining steps
            assert torch.equal(first_end, steps - start)
        elif i > steps:  # each second episode lasts them all
            assert torch.equal(ended, first_end + steps == i)
    assert not env.core.first_episode.any()


def test_the_evaluation_env_starts_every_episode_at_step_0():
    from facet_trl.eval.policies import EvalPolicy
    from facet_trl.facet_env import FacetEnvConfig

    cfg = FacetEnvConfig()
    cfg.env.random_initial_episode_length = True
    env = EvalPolicy("p", "facet", cfg, module=None).make_env(8)
    env.reset()
    assert not env.base_env.core.step_count.any()
    env.close()


def test_bad_actions_raise_with_the_problem_named():
    env = LeggedEnv(num_envs=3)
    td = env.reset()
    with pytest.raises(ValueError, match=r"action must have shape \[3, 12\]"):
        _step(env, td.clone(), torch.zeros(3, 11))
    bad = torch.zeros(3, 12)
    bad[1, 4] = math.nan
    with pytest.raises(ValueError, match=r"action contains NaN or Inf in env\(s\) \[1\]"):
        _step(env, td.clone(), bad)
    with pytest.raises(ConfigError, match="unknown key 'num_env'"):
        LeggedEnv(num_env=3)


def test_torques_respect_motor_limits():
    env = LeggedEnv(num_envs=4)
    td = env.reset()
    limits = torch.tensor(env.robot.torque_limits)
    saturated = False
    for _ in range(10):
        td = _step(env, td, 20.0 * torch.ones(4, 12))
        assert (td["joint_torque"].abs() <= limits + 1e-4).all()
        saturated |= bool(torch.isclose(td["joint_torque"].abs(), limits).any())
    assert saturated


def test_randomization_draws_each_term_inside_its_range():
    env = LeggedEnv(num_envs=64, randomization={"enabled": True})
    env.reset()
    core, cfg = env.core, env.cfg.randomization
    friction = np.array([m.geom_friction[core.index.foot_geoms[0], 0] for m in core.sim.models])
    kp = np.array([m.actuator_gainprm[0, 0] for m in core.sim.models])
    assert cfg.foot_friction[0] <= friction.min() < friction.max() <= cfg.foot_friction[1]
    assert 25 * cfg.kp_scale[0] <= kp.min() < kp.max() <= 25 * cfg.kp_scale[1]
    assert set(core.params.action_delay.tolist()) == {0, 1}
    offsets = core.params.joint_offset
    assert offsets.abs().max() <= 0.05 and offsets.std() > 0.01
    masses = np.array([m.body_subtreemass[core.index.trunk_body] for m in core.sim.models])
    assert masses.std() > 0.1  # subtree masses follow the randomised body masses
    assert np.allclose(
        masses, [m.body_mass[core.index.robot_bodies].sum() for m in core.sim.models]
    )


def test_action_delay_holds_the_previous_target_for_one_substep():
    env = LeggedEnv(num_envs=2, randomization={"enabled": True, "action_delay": [1, 1], "action_alpha": None})
    env.reset()
    action = torch.ones(2, 12)
    targets = env.core._pd_targets(action)
    q0 = env.core.q0 + env.core.params.joint_offset
    assert torch.allclose(targets[:, 0], q0)  # previous action (zero) still applied
    assert torch.allclose(targets[:, 1:], (q0 + 0.5)[:, None].expand(-1, 3, -1))


def test_base_frame_outputs_agree_with_mujoco():
    import mujoco

    env = LeggedEnv(num_envs=3)
    td = env.reset()
    gen = torch.Generator().manual_seed(2)
    for _ in range(15):
        td = _step(env, td, 0.5 * torch.randn(3, 12, generator=gen))
    core = env.core
    data = mujoco.MjData(core.model)
    for w in range(3):
        data.qpos[:] = core.sim.state[w, core.sim.sl_qpos]
        data.qvel[:] = core.sim.state[w, core.sim.sl_qvel]
        mujoco.mj_forward(core.model, data)
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(core.model, data, mujoco.mjtObj.mjOBJ_BODY, core.index.trunk_body, vel, 0)  # world frame
        rot = data.xmat[core.index.trunk_body].reshape(3, 3)
        np.testing.assert_allclose(td["base_ang_vel_w"][w].numpy(), vel[:3], atol=1e-4)
        np.testing.assert_allclose(td["base_lin_vel_b"][w].numpy(), rot.T @ data.qvel[:3], atol=1e-4)
        np.testing.assert_allclose(td["projected_gravity"][w].numpy(), rot.T @ [0, 0, -1], atol=1e-5)
        yaw = math.atan2(rot[1, 0], rot[0, 0])
        assert abs(td["base_yaw"][w].item() - yaw) < 1e-4
