"""The authors' soft-contact termination: gamma * exp(-n / B) per step, through TorchRL's GAE."""

import math

import pytest
import torch
from conftest import TINY, requires_go2
from tensordict import TensorDict
from torchrl.objectives.value import GAE

from facet_trl.config import ConfigError
from facet_trl.training import PPOConfig
from facet_trl.training.ppo import contact_discount_steps


def manual_gae(reward, value, next_value, terminated, gammas, lmbda):
    """Hand-written GAE over the last time dim with a per-step gamma (no episode ends inside)."""
    adv = torch.zeros_like(reward)
    running = torch.zeros_like(reward[:, 0])
    for t in reversed(range(reward.shape[1])):
        not_term = (~terminated[:, t]).float()
        delta = reward[:, t] + gammas[:, t] * not_term * next_value[:, t] - value[:, t]
        running = delta + gammas[:, t] * lmbda * not_term * running
        adv[:, t] = running
    return adv


def test_steps_make_torchrl_gae_discount_each_step_by_exp_minus_n_over_b():
    gen = torch.Generator().manual_seed(0)
    n, t, b, gamma, lmbda = 3, 6, 9, 0.99, 0.95
    contact = torch.rand(n, t, b, generator=gen) < 0.2
    reward, value, next_value = (torch.randn(n, t, 1, generator=gen) for _ in range(3))
    no = torch.zeros(n, t, 1, dtype=torch.bool)
    td = TensorDict({"state_value": value, "steps_to_next_obs": contact_discount_steps(contact, gamma),
                     "next": {"reward": reward, "state_value": next_value, "done": no, "terminated": no}},
                    batch_size=[n, t])
    GAE(gamma=gamma, lmbda=lmbda, value_network=None, average_gae=False)(td)
    gammas = gamma * torch.exp(-contact.float().sum(-1, keepdim=True) / b)
    torch.testing.assert_close(td["advantage"], manual_gae(reward, value, next_value, no, gammas, lmbda))
    # nothing touching: the plain discount
    assert torch.equal(contact_discount_steps(torch.zeros(2, b, dtype=torch.bool), gamma), torch.ones(2, 1))
    assert math.isclose(gamma ** float(contact_discount_steps(torch.ones(1, b, dtype=torch.bool), gamma)),
                        gamma * math.exp(-1.0), rel_tol=1e-5)


def test_contact_discount_needs_gamma_below_one():
    with pytest.raises(ConfigError, match=r"contact_discount"):
        PPOConfig(gamma=1.0, contact_discount=True)


@requires_go2
def test_ppo_update_discounts_the_steps_where_the_go2_touches_the_ground(tmp_path):
    from facet_trl.training import Trainer, load_recipe

    trainer = Trainer(load_recipe("facet_teacher", [*TINY, "ppo.contact_discount=true"]), tmp_path / "run")
    try:
        batch = trainer._collect()
        contact = batch["next", "undesired_contact"]
        contact.zero_()
        contact[0, 1, 0] = True  # only env 0's base touches, at step 1
        plain = batch.clone()
        with torch.no_grad():
            trainer.ppo.advantage(plain)  # the PPO's own (shifted) GAE without the discount
        trainer.ppo.update(batch)
        steps = batch["steps_to_next_obs"]
        expected = torch.ones_like(steps)
        expected[0, 1] = contact_discount_steps(contact[0, 1], trainer.recipe.ppo.gamma)
        torch.testing.assert_close(steps, expected)
        # the GAE used it: env 0's advantages up to the touch change, everything after it and every other env not
        adv, ref = batch["advantage"], plain["advantage"]
        assert (adv[0, :2] != ref[0, :2]).all()
        torch.testing.assert_close(adv[0, 2:], ref[0, 2:])
        torch.testing.assert_close(adv[1:], ref[1:])
    finally:
        trainer.close()
