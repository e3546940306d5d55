"""The reference model against the closed-form damped spring-mass, and its start-time limits."""

import math

import pytest
import torch
from point_mass import PointMassEnv
from torchrl.envs import Compose, TransformedEnv
from torchrl.envs.utils import check_env_specs

from facet_trl.transforms import FixedCommand, ImpedanceCommand, ImpedanceCommandConfig, ImpedanceReference
from facet_trl.transforms.impedance_math import critical_damping, reference_advance, reference_step

ANGULAR = torch.tensor([False])


def closed_form(kp, kd, m, f, offset, t):
    """x(t) of m x'' = kp (0 - x) - kd x' + f with x(0) = -offset, x'(0) = 0 (matrix exponential)."""
    a = torch.tensor([[0.0, 1.0], [-kp / m, -kd / m]], dtype=torch.float64)
    eq = f / kp
    y0 = torch.tensor([-offset - eq, 0.0], dtype=torch.float64)
    return (torch.linalg.matrix_exp(a * t) @ y0)[0] + eq


def integrate(kp, kd, m, f, offset, seconds, dt, substeps=4):
    x = torch.tensor([[-offset]], dtype=torch.float64)
    v = torch.zeros_like(x)
    errors = []
    kp_t, kd_t, m_t, f_t = (torch.tensor([[val]], dtype=torch.float64) for val in (kp, kd, m, f))
    zero, follow = torch.zeros_like(x), torch.zeros_like(x, dtype=torch.bool)
    for k in range(round(seconds / dt)):
        for _ in range(substeps):
            x, v, _ = reference_step(x, v, zero, zero, follow, kp_t, kd_t, m_t, f_t, dt / substeps, ANGULAR)
        errors.append(abs(float(x) - float(closed_form(kp, kd, m, f, offset, (k + 1) * dt))))
    return max(errors)


@pytest.mark.parametrize("kp", [4.0, 12.0, 32.0])
@pytest.mark.parametrize("mass", [1.0, 2.0, 4.0])
def test_semi_implicit_euler_converges_to_the_closed_form(kp, mass):
    kd = float(critical_damping(torch.tensor(kp), 2.0))
    f = 10.0
    coarse = integrate(kp, kd, mass, f, 1.0, 2.0, 0.02)  # the default: 4 substeps per 20 ms
    fine = integrate(kp, kd, mass, f, 1.0, 2.0, 0.01)
    assert coarse < 0.03, coarse
    assert 1.8 < coarse / fine < 2.2  # first order: halving dt halves the error
    assert integrate(kp, kd, mass, f, 1.0, 2.0, 0.02, substeps=1) < 0.05  # the authors' one step per control step


def _point_mass_env(offsets, n=4, ext=(0.0, 0.0, 0.0), command=None, substeps=4):
    env = PointMassEnv(num_envs=n, ext=ext)
    cmd = ImpedanceCommand(ImpedanceCommandConfig(resample_steps=(20, 40)), quat_key=None, seed=3)
    if command is not None:
        cmd.set_fixed(command)
    return TransformedEnv(env, Compose(cmd, ImpedanceReference(offsets, substeps=substeps)))


def _manual_lane(td_start, tds, f):
    """Integrate once from the state in ``td_start`` through the commands of ``tds`` (4 substeps each)."""
    pos, vel = td_start["impedance", "pos"].clone(), td_start["impedance", "vel"].clone()
    angular = torch.tensor([False, False, True])
    for td in tds:
        c = td["impedance"]
        for _ in range(4):
            pos, vel, _ = reference_step(pos, vel, c["setpoint"], c["vel_target"], c["follow"], c["kp"], c["kd"], c["mass"], f, 0.005, angular)
    return pos, vel


def _wander(env, steps, seed=0):
    gen = torch.Generator().manual_seed(seed)
    td = env.reset()
    history = [td]
    for _ in range(steps):
        td["action"] = torch.randn(env.batch_size[0], 3, generator=gen)
        td = env.step(td)["next"]
        history.append(td)
    return history


def test_open_loop_integrates_once_from_the_episode_start():
    ext = (3.0, -2.0, 0.5)
    env = _point_mass_env((0,), ext=ext)
    history = _wander(env, 30)
    pos, vel = _manual_lane(history[0], history[:-1], torch.tensor(ext).expand(4, 1, 3))
    assert torch.allclose(history[-1]["impedance", "ref_pos"][:, 0], pos, atol=1e-5)
    assert torch.allclose(history[-1]["impedance", "ref_vel"][:, 0], vel, atol=1e-5)


def test_closed_loop_is_one_step_from_the_current_state():
    env = _point_mass_env((1,))
    history = _wander(env, 12)
    pos, vel = _manual_lane(history[-2], history[-2:-1], torch.zeros(4, 1, 3))
    assert torch.allclose(history[-1]["impedance", "ref_pos"][:, 0], pos, atol=1e-6)
    assert torch.allclose(history[-1]["impedance", "ref_vel"][:, 0], vel, atol=1e-6)


def test_smoothed_targets_are_integrated_from_their_start_times():
    env = _point_mass_env((2, 5))
    history = _wander(env, 12)
    for k, d in enumerate((2, 5)):
        pos, vel = _manual_lane(history[-1 - d], history[-1 - d : -1], torch.zeros(4, 1, 3))
        assert torch.allclose(history[-1]["impedance", "ref_pos"][:, k], pos, atol=1e-5)
        assert torch.allclose(history[-1]["impedance", "ref_vel"][:, k], vel, atol=1e-5)


def _follow(env, steps):
    """A perfect follower: applies the reference's own acceleration from its state."""
    td = env.reset()
    out = []
    for _ in range(steps):
        c = td["impedance"]
        angular = torch.tensor([False, False, True])
        _, _, acc = reference_step(c["pos"], c["vel"], c["setpoint"], c["vel_target"], c["follow"], c["kp"], c["kd"],
                                   c["mass"], torch.zeros_like(c["pos"]), 0.02, angular)
        td["action"] = acc[:, 0]  # constant over the step: the body and a 1-substep reference coincide
        td = env.step(td)["next"]
        out.append(td)
    return out


def test_robot_on_the_reference_makes_smoothed_equal_open_loop():
    env = _point_mass_env((0, 8, 16, 32), command=FixedCommand("position", kp=12.0, offset=(1.0, -0.5), yaw_offset=0.7), substeps=1)
    out = _follow(env, 60)
    ref = out[-1]["impedance", "ref_pos"]
    for k in range(1, 4):
        assert torch.allclose(ref[:, k], ref[:, 0], atol=1e-4)
    assert torch.allclose(ref[:, 0], out[-1]["impedance", "pos"], atol=1e-4)


def test_partial_reset_restarts_only_the_reset_lanes():
    env = _point_mass_env("smoothed")
    td = _wander(env, 40)[-1]
    before = td["impedance", "lanes_pos"].clone()
    td["_reset"] = torch.tensor([True, False, True, False])[:, None]
    after = env.reset(td)["impedance", "lanes_pos"]
    assert torch.equal(after[[1, 3]], before[[1, 3]])
    fresh = after[[0, 2]]  # [2, B, D, T]
    assert torch.equal(fresh, fresh[..., :1].expand_as(fresh))  # every lane at the robot's state


def test_fixed_velocity_reference_settles_at_the_target_velocity():
    env = _point_mass_env((1,), command=FixedCommand("velocity", kp=16.0, mass=2.0, velocity=(0.8, 0.3)))
    out = _follow(env, 300)
    vel = out[-1]["impedance", "ref_vel"][:, 0, 0]
    yaw = out[0]["impedance", "pos"][:, 0, 2]
    expected = torch.stack([0.8 * torch.cos(yaw) - 0.3 * torch.sin(yaw), 0.8 * torch.sin(yaw) + 0.3 * torch.cos(yaw)], -1)
    assert torch.allclose(vel[:, :2], expected, atol=1e-3)


def test_compliant_reference_drifts_at_f_over_kd():
    force = (6.0, -3.0, 0.0)
    env = _point_mass_env((0,), ext=force, command=FixedCommand("compliant", kp=16.0, mass=1.0))
    out = _wander(env, 300)
    kd = float(critical_damping(torch.tensor(16.0), 2.0))
    vel = out[-1]["impedance", "ref_vel"][:, 0, 0, :2]
    assert torch.allclose(vel, torch.tensor(force[:2]).expand(4, 2) / kd, atol=1e-3)


def test_specs_on_a_non_legged_env():
    check_env_specs(_point_mass_env("smoothed"))


def test_unknown_start_time_preset_is_named():
    from facet_trl.config import ConfigError

    with pytest.raises(ConfigError, match="unknown start-time preset 'smooth'"):
        ImpedanceReference("smooth")


@pytest.mark.parametrize("substeps", [1, 4])
def test_linear_map_equals_substepped_integration(substeps):
    g = torch.Generator().manual_seed(0)
    n, lanes = 6, 5
    pos, vel = torch.randn(n, lanes, 1, 3, generator=g), torch.randn(n, lanes, 1, 3, generator=g)
    pos[..., 2] = 3.0  # near the yaw wrap
    cmd = {
        "setpoint": torch.randn(n, 1, 1, 3, generator=g) * 2, "vel_target": torch.randn(n, 1, 1, 3, generator=g),
        "follow": torch.rand(n, 1, 1, 3, generator=g) < 0.5, "kp": 4 + 28 * torch.rand(n, 1, 1, 3, generator=g),
        "mass": torch.tensor([1.0, 2.0, 4.0, 1.0, 2.0, 4.0]).reshape(n, 1, 1, 1).expand(n, 1, 1, 3),
    }
    cmd["kd"] = critical_damping(cmd["kp"], 2.0)
    force = torch.randn(n, 1, 1, 3, generator=g) * 20
    angular = torch.tensor([False, False, True])
    args = (cmd["setpoint"], cmd["vel_target"], cmd["follow"], cmd["kp"], cmd["kd"], cmd["mass"], force)
    p, v, first = pos, vel, None
    for _ in range(substeps):
        p, v, a = reference_step(p, v, *args, 0.02 / substeps, angular)
        first = a if first is None else first
    p2, v2, a2 = reference_advance(pos, vel, *args, 0.02, substeps, angular)
    assert torch.allclose(torch.remainder(p2 - p + torch.pi, 2 * torch.pi) - torch.pi, torch.zeros_like(p), atol=1e-5)
    assert torch.allclose(v2, v, atol=1e-5) and torch.allclose(a2, first, atol=1e-4)


def test_impedance_rewards_are_maximal_for_a_point_mass_on_the_reference():
    from facet_trl.transforms import FacetRewards

    terms = {"impedance_pos": 1.0, "impedance_vel": 1.0, "impedance_yaw_pos": 1.0, "impedance_yaw_vel": 1.0}
    command = FixedCommand("position", kp=12.0, offset=(1.0, 0.5), yaw_offset=1.0)

    def env():
        base = _point_mass_env("smoothed", command=command, substeps=1)
        base.append_transform(FacetRewards(terms))
        return base

    follower = _follow(env(), 80)
    assert all(torch.allclose(td["reward"], torch.full((4, 1), 4.0), atol=1e-4) for td in follower)
    idle = env()
    td = idle.reset()
    rewards = []
    for _ in range(80):
        td["action"] = torch.zeros(4, 3)
        td = idle.step(td)["next"]
        rewards.append(td["reward"])
    assert torch.stack(rewards)[40:].mean() < 3.5


def test_optional_force_saturation_and_speed_clamp():
    from facet_trl.transforms.impedance_math import log_saturate

    f = torch.tensor([[120.0, 0.0], [0.0, -1200.0], [1e-3, 0.0]])
    out = log_saturate(f, 120.0)
    assert torch.allclose(out[0, 0], torch.tensor(120.0 * math.log(2.0)))
    assert torch.allclose(torch.linalg.vector_norm(out[1]), torch.tensor(120.0 * math.log(11.0)))
    assert torch.allclose(out[2], f[2], rtol=1e-3)  # linear for small forces
    clamped = _point_mass_env((0,), ext=(400.0, 0.0, 0.0), command=FixedCommand("compliant", kp=4.0))
    clamped.transform[1].max_speed = 2.4
    vel = _wander(clamped, 50)[-1]["impedance", "ref_vel"][:, 0, 0, :2]
    assert torch.allclose(torch.linalg.vector_norm(vel, dim=-1), torch.full((4,), 2.4), atol=1e-4)


def test_a_second_reference_body_integrates_independently():
    from tensordict import TensorDict

    ref = ImpedanceReference((1, 3), num_bodies=2, substeps=1)
    n = 3
    g = torch.Generator().manual_seed(0)
    state = {"pos": torch.randn(n, 2, 3, generator=g), "vel": torch.randn(n, 2, 3, generator=g), "force": torch.zeros(n, 2, 3)}
    kp = torch.tensor([[8.0, 8.0, 8.0], [20.0, 20.0, 20.0]]).expand(n, 2, 3)
    cmd = {"setpoint": torch.zeros(n, 2, 3), "vel_target": torch.zeros(n, 2, 3), "follow": torch.zeros(n, 2, 3, dtype=torch.bool),
           "kp": kp, "kd": critical_damping(kp, 2.0), "mass": torch.ones(n, 2, 3)}
    td = TensorDict({("impedance", k): v for k, v in {**state, **cmd}.items()}, batch_size=[n])
    td = ref._reset(None, td)
    nxt = TensorDict({("impedance", k): v for k, v in state.items()}, batch_size=[n])
    out = ref._step(td, nxt)
    assert out["impedance", "ref_pos"].shape == (n, 2, 2, 3) and out["impedance", "lanes_pos"].shape == (n, 2, 3, 3)
    for body in range(2):
        p, _v, _ = reference_step(state["pos"][:, body], state["vel"][:, body], *(c[:, body] for c in cmd.values()),
                                 torch.zeros(n, 3), 0.02, torch.tensor([False, False, True]))
        assert torch.allclose(out["impedance", "ref_pos"][:, 0, body], p, atol=1e-6)  # the closed-loop target per body
