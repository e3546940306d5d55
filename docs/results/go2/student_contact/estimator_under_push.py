"""The students' estimators under the compliance experiment's constant push (go2_students.md, "The student of the
contact-discount teacher"). Kp = 0, Kd = 8, 64 envs, seed 0, a 10 N push from t = 1 s (and none, for
comparison); over t = 3-6 s: the mean squared difference between the actor's action on the estimate and on
the teacher encoder's true latent, at the states the student reaches. For estimator-only students the
actor is the teacher's, so that is the teacher's action on the true latent.

    python docs/results/go2/student_contact/estimator_under_push.py checkpoints/go2/facet_student.pt [more.pt ...]
"""

import sys

import torch

from facet_trl.eval.policies import load_policy, rollout
from facet_trl.modules import actor_mean
from facet_trl.training.estimator_training import ActionMatching, latent_target
from facet_trl.training.trainer import load_agent_from
from facet_trl.transforms import ExternalForces, FixedCommand, ImpedanceCommand, ScriptedForce

KD, STEPS, LATE = 8.0, 300, slice(150, 300)

for path in sys.argv[1:]:
    policy = load_policy(path)
    env = policy.make_env(64, {"env": {"max_episode_steps": STEPS + 10}}, seed=0)
    agent, _, _ = load_agent_from(path, env.observation_spec, env.action_spec)
    match = ActionMatching(actor_mean(agent.actor), "priv_estimate")
    target = latent_target(agent.encoder)
    command, forces = env.transform_of(ImpedanceCommand), env.transform_of(ExternalForces)
    command.set_fixed(FixedCommand("compliant", kp=(KD / command.cfg.damping_ratio) ** 2, mass=1.0))
    for force in (0.0, 10.0):
        forces.set_script(ScriptedForce("constant", start=1.0, duration=6.0, vector=(force, 0.0, 0.0)))
        env.set_seed(0)
        out = rollout(policy, env, STEPS, f"{path} F {force:g} N")
        latent, estimate = target(out), out["priv_estimate"]
        with torch.no_grad():
            on_latent, on_estimate = match.action(out, latent)[:, LATE], match.action(out, estimate)[:, LATE]
        error = (on_estimate - on_latent).square().mean()
        print(f"{path}  F {force:4.1f} N: action MSE {float(error):.3f}, mean |action| on the latent "
              f"{float(on_latent.norm(dim=-1).mean()):.2f}, on the estimate {float(on_estimate.norm(dim=-1).mean()):.2f}")
    env.close()
