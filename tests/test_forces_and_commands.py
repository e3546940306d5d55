"""External-force profiles and impedance commands on the Go2 FACET env."""

import math

import pytest
import torch
from conftest import requires_go2

from facet_trl import make_facet_env
from facet_trl.config import ConfigError
from facet_trl.math import quat_rotate
from facet_trl.transforms import ExternalForcesConfig, FixedCommand, ScriptedForce
from facet_trl.transforms.force_profiles import triangle_integral, triangle_step_average

pytestmark = requires_go2

QUIET = {"forces": {"constant_prob": 0.0, "impulse_prob": 0.0, "spring_prob": 0.0, "wall_prob": 0.0},
         "observations": {"noise": False}}


def _transforms(env):
    return {type(t).__name__: t for t in env.transform}


def test_triangle_profile_integrates_to_half_peak_times_duration():
    duration = torch.tensor([0.4, 0.47, 0.53, 0.6])
    assert torch.allclose(triangle_integral(duration, duration), 0.5 * duration)
    steps = torch.arange(0, 40) * 0.02
    total = (triangle_step_average(steps[:, None], 0.02, duration) * 0.02).sum(0)
    assert torch.allclose(total, 0.5 * duration, rtol=1e-5)
    mid = triangle_step_average(0.5 * duration - 0.01, 0.02, duration)
    assert (mid > 0.95).all()  # the peak reaches the full magnitude


@pytest.mark.parametrize("duration", [0.43, 0.5, 0.59])
def test_scripted_impulse_applies_half_peak_times_duration_with_torque(duration):
    env = make_facet_env({"env": {"num_envs": 4}, **QUIET})
    t = _transforms(env)
    t["ImpedanceCommand"].set_fixed(FixedCommand("position", kp=8.0))
    offset = (0.05, -0.08, 0.03)
    t["ExternalForces"].set_script(ScriptedForce("impulse", start=0.1, duration=duration, vector=(80.0, 150.0, 10.0), offset=offset))
    td = env.reset()
    impulse = torch.zeros(4, 3)
    pushed = 0
    for _ in range(60):
        quat = td["base_quat_w"]  # the offset is rotated into the world at the start of the step
        td["action"] = torch.zeros(4, 12)
        td = env.step(td)["next"]
        force = td["applied_ext_force"]
        impulse += force * env.base_env.dt
        arm = quat_rotate(quat, torch.tensor(offset).expand(4, 3))
        assert torch.allclose(td["applied_ext_torque"], torch.linalg.cross(arm, force, dim=-1), atol=1e-4)
        pushed += int(force.abs().sum() > 0)
    assert pushed == math.ceil(duration / 0.02 - 1e-6)
    magnitude = torch.linalg.vector_norm(torch.tensor([80.0, 150.0, 10.0]))
    assert torch.allclose(torch.linalg.vector_norm(impulse, dim=-1), 0.5 * magnitude * duration, rtol=0.01)


def test_random_forces_stay_in_their_ranges():
    cfg = {"constant_prob": 0.3, "impulse_prob": 0.3, "spring_prob": 0.2, "wall_prob": 0.1}
    env = make_facet_env({"env": {"num_envs": 64}, "forces": cfg, "observations": {"noise": False}})
    td = env.reset()
    kinds, peak = set(), torch.zeros(64, 3)
    for _ in range(40):
        td["action"] = torch.zeros(64, 12)
        _, td = env.step_and_maybe_reset(td)
        kinds |= set(td["forces", "kind"].tolist())
        peak = torch.maximum(peak, td["applied_ext_force"].abs())
        vec = td["forces", "vector"]
        const = td["forces", "kind"] == 1
        assert (vec[const].abs() <= torch.tensor([40.0, 40.0, 15.0]) + 1e-5).all()
        imp = td["forces", "kind"] == 2
        assert ((vec[imp][:, :2].abs() >= 80.0 - 1e-4) & (vec[imp][:, :2].abs() <= 200.0 + 1e-4)).all()
        assert (td["forces", "offset_b"].abs() <= 0.1 + 1e-6).all()
        spring = td["forces", "kind"] == 3
        assert (torch.linalg.vector_norm(td["applied_ext_force"], dim=-1)[spring] <= 100.0 + 1e-3).all()
    assert {1, 2, 3, 4} <= kinds
    assert peak[:, :2].max() > 150.0


def test_wall_event_is_the_suites_spring_damper_wall_ahead():
    forces = {"constant_prob": 0.0, "impulse_prob": 0.0, "spring_prob": 0.0, "wall_prob": 1.0, "wall_distance": (0.3, 0.6)}
    env = make_facet_env({"env": {"num_envs": 8}, "forces": forces, "observations": {"noise": False}})
    td = env.reset()
    td["action"] = torch.zeros(8, 12)
    td = env.step(td)["next"]
    assert (td["forces", "kind"] == 4).all()
    heading = torch.stack([torch.cos(td["base_yaw"]), torch.sin(td["base_yaw"])], -1).reshape(8, 2)
    normal, origin = td["forces", "vector"], td["forces", "anchor"]
    assert torch.allclose(normal[:, :2], heading, atol=0.02) and (normal[:, 2] == 0).all()
    ahead = ((origin - td["base_pos_w"])[:, :2] * normal[:, :2]).sum(-1)
    assert ((ahead > 0.3 - 0.02) & (ahead < 0.6 + 0.02)).all()
    assert torch.equal(td["forces", "gains"], torch.tensor([[700.0, 4.0]]).expand(8, 2))
    assert (td["forces", "duration"] >= 2.0).all() and (td["forces", "duration"] <= 4.0).all()
    assert td["applied_ext_force"].abs().max() == 0  # not touched yet
    # a base 5 cm into the wall, moving into it at 0.3 m/s: pushed back with K d + D v = 35 + 1.2 N along the normal
    td["base_pos_w"] = origin + 0.05 * normal
    td["base_lin_vel_w"] = 0.3 * normal
    force, _ = _transforms(env)["ExternalForces"]._force(td)
    assert torch.allclose(force, -36.2 * normal, atol=1e-4)
    td["base_pos_w"] = origin - 0.01 * normal  # in front of it: nothing
    assert _transforms(env)["ExternalForces"]._force(td)[0].abs().max() == 0


def test_walls_with_a_min_speed_start_only_where_the_robot_walks_that_fast():
    forces = {"constant_prob": 0.0, "impulse_prob": 0.0, "spring_prob": 0.0, "wall_prob": 1.0, "wall_min_speed": 0.5}
    env = make_facet_env({"env": {"num_envs": 8}, "forces": forces, "observations": {"noise": False}})
    td = env.reset()
    td["action"] = torch.zeros(8, 12)
    td = env.step(td)["next"]
    assert (td["forces", "kind"] == 0).all()  # standing: no wall starts
    transform = _transforms(env)["ExternalForces"]
    yaw = td["base_yaw"].reshape(8)
    heading = torch.stack([torch.cos(yaw), torch.sin(yaw), torch.zeros(8)], -1)
    td["base_lin_vel_w"] = torch.tensor([0.2, 0.6, -0.6, 1.0, 0.49, 0.51, 0.0, 2.0]).unsqueeze(-1) * heading
    assert torch.allclose(transform._forward_speed(td), torch.tensor([0.2, 0.6, -0.6, 1.0, 0.49, 0.51, 0.0, 2.0]), atol=1e-5)
    out = transform._step(td.clone(), td.clone())
    assert torch.equal(out["forces", "kind"], torch.tensor([0, 4, 0, 4, 0, 4, 0, 4]))


def test_force_curriculum_ramps_start_probabilities():
    env = make_facet_env({"env": {"num_envs": 32}, "forces": {"impulse_prob": 0.5, "constant_prob": 0.0, "curriculum_steps": 32 * 1000}})
    td = env.reset()
    for _ in range(5):
        td["action"] = torch.zeros(32, 12)
        _, td = env.step_and_maybe_reset(td)
    early = (td["forces", "kind"] > 0).float().mean()
    assert early < 0.2


def test_force_config_is_validated():
    with pytest.raises(ConfigError, match=r"forces\.impulse_duration"):
        ExternalForcesConfig(impulse_duration=(0.6, 0.4))
    with pytest.raises(ConfigError, match="sum to <= 1"):
        ExternalForcesConfig(constant_prob=0.7, impulse_prob=0.5)
    with pytest.raises(ConfigError, match=r"forces\.wall_stiffness"):
        ExternalForcesConfig(wall_stiffness=-700.0)
    with pytest.raises(ConfigError, match=r"forces\.wall_distance"):
        ExternalForcesConfig(wall_distance=(1.0, 0.1))
    with pytest.raises(ConfigError, match=r"forces\.wall_min_speed"):
        ExternalForcesConfig(wall_min_speed=-1.0)


def test_command_layout_matches_the_reference_policies():
    env = make_facet_env({"env": {"num_envs": 8}, "command": {"damping_ratio": 1.8}, **QUIET})
    t = _transforms(env)
    t["ImpedanceCommand"].set_fixed(FixedCommand("velocity", kp=16.0, mass=2.0, velocity=(1.0, 0.0)))
    td = env.reset()
    for _ in range(3):
        td["action"] = torch.zeros(8, 12)
        td = env.step(td)["next"]
    cmd = td["command"]
    kd = 1.8 * 4.0
    s = cmd[:, 0:2]
    assert torch.allclose(torch.linalg.vector_norm(s, dim=-1), torch.full((8,), kd / 16.0), atol=0.02)  # |R^T (Kd/Kp) v|
    assert torch.allclose(cmd[:, 3:5], 16.0 * s) and torch.allclose(cmd[:, 5:8], torch.full((8, 3), kd))
    assert torch.allclose(cmd[:, 8], 16.0 * cmd[:, 2]) and torch.allclose(cmd[:, 9], torch.full((8,), 2.0))
    assert torch.allclose(cmd[:, 10:12], 16.0 * s / 2.0) and torch.allclose(cmd[:, 12:15], torch.full((8, 3), kd / 2.0))
    phase = 4 * math.pi * 3 * 0.02 + torch.tensor([math.pi, 0.0, 0.0, math.pi])
    assert torch.allclose(cmd[:, 15:19], phase.sin().expand(8, 4), atol=1e-5)
    assert torch.allclose(cmd[:, 19:23], phase.cos().expand(8, 4), atol=1e-5)
    assert torch.allclose(cmd[:, 23:27], torch.full((8, 4), 4 * math.pi))
    vel = td["command_vel"]
    assert torch.allclose(torch.linalg.vector_norm(vel[:, :2], dim=-1), torch.ones(8), atol=0.02)


def test_sampled_commands_follow_the_config():
    env = make_facet_env({"env": {"num_envs": 256}, "command": {"resample_steps": [1, 1]}, **QUIET})
    td = env.reset()
    modes = []
    for _ in range(4):
        td["action"] = torch.zeros(256, 12)
        _, td = env.step_and_maybe_reset(td)
        imp = td["impedance"]
        mode = imp["mode"]
        modes.append(mode)
        kp, kd, mass = imp["kp"][:, 0], imp["kd"][:, 0], imp["mass"][:, 0]
        compliant = mode == 0
        assert (kp[compliant, :2] == 0).all() and (kp[~compliant, 0] >= 4.0).all() and (kp[:, 0] <= 32.0).all()
        assert torch.allclose(kd[:, 2], 2.0 * kp[:, 2].sqrt())
        assert set(mass[:, 0].tolist()) <= {1.0, 2.0, 4.0}
        assert torch.allclose(td["command"][compliant, :2], torch.zeros(1, 2), atol=1e-5)  # setpoint follows the robot
        assert imp["follow"][mode == 1][:, 0, :2].all() and not imp["follow"][mode != 1].any()
    freq = torch.bincount(torch.cat(modes), minlength=3).float() / (4 * 256)
    assert torch.allclose(freq, torch.tensor([0.1, 0.5, 0.4]), atol=0.06)


@pytest.mark.parametrize("direction", ["world_x", "target_yaw"])
def test_velocity_targets_point_where_the_config_says(direction):
    command = {"resample_steps": [1, 1], "mode_probs": [0.0, 1.0, 0.0], "velocity_direction": direction}
    env = make_facet_env({"env": {"num_envs": 64}, "command": command, **QUIET})
    td = env.reset()
    td["action"] = torch.zeros(64, 12)
    _, td = env.step_and_maybe_reset(td)  # the first resample: velocity mode everywhere
    imp = td["impedance"]
    assert (imp["mode"] == 1).all()
    vel, target_yaw = imp["vel_target"][:, 0, :2], imp["setpoint"][:, 0, 2]
    speed = torch.linalg.vector_norm(vel, dim=-1)
    assert (speed >= 0.4 - 1e-6).all() and (speed <= 1.5 + 1e-6).all()
    heading = torch.stack([target_yaw.cos(), target_yaw.sin()], -1)
    if direction == "world_x":
        assert (vel[:, 1] == 0).all() and (vel[:, 0] > 0).all()
    else:  # along the new target heading, whatever the robot's yaw
        torch.testing.assert_close(vel, speed[:, None] * heading)
        assert (vel[:, 1] != 0).any()


def test_unknown_command_mode_is_named():
    with pytest.raises(ConfigError, match="unknown command mode 'walk'"):
        FixedCommand("walk")
