"""The estimator's fine-tune on recorded scenarios: config validation, the draws, the distilled target, and a small
real run on the shipped student (recorded estimate = the estimator rerun over the sequence; the loss falls; seeded
runs repeat to the bit)."""

import dataclasses
import pathlib

import pytest
import torch
from conftest import requires_go2
from tensordict import TensorDict

from facet_trl.config import ConfigError
from facet_trl.eval.policies import load_policy
from facet_trl.modules.actor_critic import actor_mean
from facet_trl.training.checkpoint import load_checkpoint
from facet_trl.training.estimator_training import ActionMatching
from facet_trl.training.scenario_finetune import (
    ScenarioFinetuneConfig,
    WallScenarios,
    estimate,
    finetune,
    load_finetune_config,
    record_all,
    run_scenario_finetune,
    targets,
    wall_commands,
)
from facet_trl.training.trainer import load_agent_from

STUDENT = pathlib.Path(__file__).resolve().parents[1] / "checkpoints" / "go2" / "facet_student.pt"


def test_config_names_bad_keys_values_and_files():
    cfg = load_finetune_config("facet_student_wall", ["student=s.pt", "epochs=3", "walls.per_seed=2"])
    assert cfg.student == "s.pt" and cfg.epochs == 3 and cfg.walls.per_seed == 2 and cfg.distill
    with pytest.raises(ConfigError, match="student=PATH"):
        load_finetune_config("facet_student_wall")
    with pytest.raises(ConfigError, match=r"walls\.speedx"):
        load_finetune_config("facet_student_wall", ["walls.speedx=[1, 2]"])
    with pytest.raises(ConfigError, match=r"walls\.speed"):
        WallScenarios(speed=(1.5, 1.0))
    with pytest.raises(ConfigError, match="no rollouts"):
        ScenarioFinetuneConfig(student="s.pt", walls=WallScenarios(per_seed=0), force_events_per_seed=0)
    with pytest.raises(ConfigError, match=r"unknown fine-tune config 'nope'.*facet_student_wall"):
        load_finetune_config("nope")


def test_wall_commands_lie_in_their_ranges_and_repeat_per_seed():
    cfg = WallScenarios(per_seed=50)
    draws = wall_commands(cfg, 10)
    assert draws == wall_commands(cfg, 10) and draws != wall_commands(cfg, 11)
    assert len({seed for seed, _, _ in draws}) == 50
    for _, command, distance in draws:
        assert command.mode == "velocity" and 1.0 <= command.velocity[0] <= 1.5 and command.velocity[1] == 0.0
        assert 4.0 <= command.kp <= 32.0 and command.mass in cfg.masses and 0.5 <= distance <= 2.5
    assert len({c.mass for _, c, _ in draws}) == 3


def test_distilled_target_is_the_recorded_estimate_away_from_walls():
    data = TensorDict({"priv_latent": torch.ones(2, 3, 4), "policy_estimate": torch.zeros(2, 3, 4),
                       "from_wall": torch.tensor([True, False]).view(2, 1, 1).expand(2, 3, 1)}, batch_size=[2, 3])
    distilled = targets(data, distill=True)
    assert (distilled[0] == 1).all() and (distilled[1] == 0).all()
    assert (targets(data, distill=False) == 1).all()
    data["touched"] = torch.tensor([[False, True, True], [False, False, False]]).unsqueeze(-1)  # env 0 touches at t=1
    from_contact = targets(data, distill=True, wall_target="contact")
    assert (from_contact[0, 0] == 0).all() and (from_contact[0, 1:] == 1).all() and (from_contact[1] == 0).all()
    with pytest.raises(ConfigError, match="wall_target"):
        ScenarioFinetuneConfig(student="s.pt", wall_target="always")


@requires_go2
def test_finetune_records_its_own_estimate_lowers_the_loss_and_repeats(tmp_path):
    cfg = ScenarioFinetuneConfig(student=str(STUDENT), out=str(tmp_path / "tuned.pt"), seeds=(10,),
                                 walls=WallScenarios(per_seed=1, distance=(0.3, 0.4)), force_events_per_seed=1,
                                 num_envs=4, seconds=1.5, epochs=8, minibatch=4)  # the recipe's lr
    data = record_all(cfg)
    assert data.shape == (8, 75) and int(data["from_wall"][:, 0].sum()) == 4
    touched = data["touched"].squeeze(-1)
    assert touched[:4, -1].all() and not touched[:4, 0].any() and not touched[4:].any()  # walls 0.3-0.4 m ahead
    assert (touched.int().diff(dim=1) >= 0).all()  # from the first contact on
    policy = load_policy(STUDENT)
    env = policy.make_env(1, {}, seed=0)
    agent, _, _ = load_agent_from(STUDENT, env.observation_spec, env.action_spec)
    env.close()
    with torch.no_grad():  # the sequences start at the reset: rerun over them, the estimator gives what it gave
        torch.testing.assert_close(estimate(agent.estimator, data), data["policy_estimate"], atol=1e-4, rtol=1e-4)
    wall_rows = data["from_wall"][:, 0, 0]
    assert data["priv_latent"][wall_rows].sub(data["policy_estimate"][wall_rows]).abs().max() > 0.1

    torch.manual_seed(0)  # the minibatch order (the order the tests run in leaves the global generator anywhere)
    losses = finetune(agent.estimator, ActionMatching(actor_mean(agent.actor)), data, cfg)
    assert losses["loss"].iloc[-1] < 0.8 * losses["loss"].iloc[0]

    out = run_scenario_finetune(dataclasses.replace(cfg, epochs=1))
    again = run_scenario_finetune(dataclasses.replace(cfg, epochs=1, out=str(tmp_path / "again.pt")))
    state = load_checkpoint(out)
    for key, value in load_checkpoint(again)["modules"]["estimator"].items():  # seeded: the same run, to the bit
        assert torch.equal(value, state["modules"]["estimator"][key]), key
    assert state["scenario_finetune"]["walls"]["per_seed"] == 1 and state["policy_only"]
    assert out.with_suffix(".csv").is_file()
    original = load_checkpoint(STUDENT)["modules"]["estimator"]
    assert any(not torch.equal(v, original[k]) for k, v in state["modules"]["estimator"].items())
    load_policy(out)  # the written student loads for eval and play
