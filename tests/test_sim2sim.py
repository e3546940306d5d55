"""The authors' released Go2 policies walk in our env with our transforms building their inputs."""


import torch
from conftest import REFERENCE_POLICIES, requires_go2, requires_reference_policies

from facet_trl import make_facet_env, make_velocity_env
from facet_trl.eval.reference_policy import ReferencePolicy
from facet_trl.transforms import FixedCommand, ScriptedForce

pytestmark = [requires_go2, requires_reference_policies]

N = 16
# the released policies' deployment: EMA alpha 0.8 once per control step, Kd = 1.8 sqrt(Kp), no DR, no noise
SETTINGS = {
    "env": {"num_envs": N, "action_filter": "step", "action_alpha": 0.8},
    "command": {"damping_ratio": 1.8},
    "forces": {"constant_prob": 0.0, "impulse_prob": 0.0, "spring_prob": 0.0},
    "observations": {"noise": False},
}


def _walk(env, policy, seconds: float, command: FixedCommand, script: ScriptedForce | None = None):
    transforms = {type(t).__name__: t for t in env.transform}
    transforms["ImpedanceCommand"].set_fixed(command)
    transforms["ExternalForces"].set_script(script)
    td = env.reset()
    yaw0 = td["base_yaw"].squeeze(-1).clone()
    heading = torch.stack([torch.cos(yaw0), torch.sin(yaw0)], -1)
    alive = torch.ones(N, dtype=torch.bool)
    speeds = []
    steps = int(seconds / env.base_env.dt)
    for t in range(steps):
        td["action"] = policy(td)
        td = env.step(td)["next"]
        alive &= ~td["done"].squeeze(-1)
        if t >= steps // 2:
            speeds.append((td["base_lin_vel_w"][:, :2] * heading).sum(-1))
    return alive, torch.stack(speeds).mean(0)


def test_facet_policy_tracks_fixed_velocity():
    env = make_facet_env(SETTINGS)
    alive, speed = _walk(env, ReferencePolicy(REFERENCE_POLICIES, "facet", N), 10.0, FixedCommand("velocity", kp=16.0, mass=1.0, velocity=(1.0, 0.0)))
    assert alive.sum() >= 15
    assert speed[alive].mean() >= 0.55, speed


def test_vanilla_policy_tracks_velocity():
    env = make_velocity_env(SETTINGS)
    alive, speed = _walk(env, ReferencePolicy(REFERENCE_POLICIES, "vanilla", N), 10.0, FixedCommand("velocity", kp=16.0, velocity=(1.0, 0.0)))
    assert alive.all()
    assert speed.mean() >= 0.80, speed


def test_facet_policy_survives_lateral_push():
    env = make_facet_env(SETTINGS)
    push = ScriptedForce("impulse", start=2.0, duration=0.5, vector=(0.0, 200.0, 0.0))
    alive, _ = _walk(env, ReferencePolicy(REFERENCE_POLICIES, "facet", N), 5.0, FixedCommand("velocity", kp=12.0, mass=2.0, velocity=(1.5, 0.0)), push)
    assert alive.sum() >= 14
