"""The estimator's truncated-BPTT regression: recurrent mode equals stepping, memory is learned, the action term."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Composite, Unbounded
from torchrl.modules import set_recurrent_mode

from facet_trl.modules import ActorCriticConfig, EstimatorConfig, NetworkConfig, actor_mean, make_actor, make_estimator
from facet_trl.modules.networks import ConcatMLP
from facet_trl.training.config import EstimatorTrainConfig
from facet_trl.training.estimator_training import (
    ActionMatching,
    EstimatorTrainer,
    LatentProbe,
    Target,
    compact,
    expand,
    explicit_target,
)
from facet_trl.training.losses import masked_mse

N, T, D = 16, 12, 3


def _estimator(hidden=32):
    spec = Composite(policy=Unbounded((N, D)), target=Unbounded((N, D)), shape=(N,))
    cfg = EstimatorConfig(history_keys=("policy",), targets=("target",), features=NetworkConfig(hidden=(32,)),
                          feature_dim=16, hidden=hidden)
    return make_estimator(spec, cfg)


def _sequences(seed=0, reset_prob=0.15):
    """Random inputs; the target is the previous step's input (needs one step of memory), 0 after a reset."""
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(N, T, D, generator=g)
    is_init = torch.rand(N, T, 1, generator=g) < reset_prob
    is_init[:, 0] = True
    prev = torch.cat([torch.zeros(N, 1, D), x[:, :-1]], 1)
    target = torch.where(is_init, torch.zeros_like(prev), prev)
    return TensorDict({"policy": x, "target": target, "is_init": is_init,
                       "estimator_hx": torch.zeros(N, T, 1, 32)}, [N, T])


def test_recurrent_loss_equals_the_step_by_step_rollout_with_resets():
    torch.manual_seed(0)
    estimator = _estimator()
    seq = _sequences()
    trainer = EstimatorTrainer(estimator, explicit_target(("target",)), EstimatorTrainConfig())
    recurrent = trainer.loss(seq)

    hx = torch.zeros(N, 1, 32)
    preds = []
    with torch.no_grad():
        for t in range(T):
            td = TensorDict({"policy": seq["policy"][:, t], "is_init": seq["is_init"][:, t], "estimator_hx": hx}, [N])
            out = estimator(td)
            preds.append(out["priv_estimate"])
            hx = out["next", "estimator_hx"]
    stepped = masked_mse(torch.stack(preds, 1), seq["target"], ~seq["is_init"])
    torch.testing.assert_close(recurrent.detach(), stepped, rtol=1e-5, atol=1e-6)


def test_bptt_learns_a_target_that_needs_memory():
    torch.manual_seed(0)
    estimator = _estimator()
    trainer = EstimatorTrainer(estimator, explicit_target(("target",)), EstimatorTrainConfig(lr=3e-3, epochs=1, minibatches=2))
    test = _sequences(seed=99)
    before = trainer.evaluate(test)
    for k in range(300):
        trainer.update(_sequences(seed=k))
    after = trainer.evaluate(test)
    # without memory the best prediction is 0 (loss = E[x^2] = 1); BPTT through the GRU must do much better
    assert before > 0.8 and after < 0.25, (before, after)


def test_concat_mlp_leaves_produced_inputs_unnormalised():
    net = ConcatMLP([3, 2], 4, NetworkConfig(hidden=(8,)), normalize=[True, False])
    assert net.normalizer.mean.shape == (3,)
    obs, latent = torch.randn(5, 3) * 10 + 4, torch.randn(5, 2)
    net.normalizer.update(net.inputs(obs, latent))
    expected = net.mlp(torch.cat([net.normalizer(obs), latent], -1))
    torch.testing.assert_close(net(obs, latent), expected)


def test_action_matching_is_zero_on_the_latent_and_trains_only_the_estimate():
    spec = Composite(policy=Unbounded((N, D)), priv_estimate=Unbounded((N, 4)), shape=(N,))
    actor = make_actor(spec, Unbounded((N, 2)), ActorCriticConfig(actor=NetworkConfig(hidden=(8,)),
                                                                 actor_keys=("policy", "priv_estimate")))
    matching = ActionMatching(actor_mean(actor))
    seq = TensorDict({"policy": torch.randn(N, T, D)}, [N, T])
    latent = torch.randn(N, T, 4)
    assert matching(seq, latent, latent).abs().max() == 0
    estimate = (latent + 0.1 * torch.randn(N, T, 4)).requires_grad_(True)
    err = matching(seq, estimate, latent)
    assert err.shape == (N, T, 2) and err.sum() > 0
    err.sum().backward()
    assert estimate.grad.abs().sum() > 0
    assert all(p.grad is None for p in matching.net.parameters())
    # a copy: training the actor later leaves the reference untouched
    with torch.no_grad():
        next(actor.parameters()).add_(1.0)
    assert matching(seq, latent, latent).abs().max() == 0


def test_trainer_adds_the_weighted_action_term():
    torch.manual_seed(0)
    estimator = _estimator()
    spec = Composite(policy=Unbounded((N, D)), priv_estimate=Unbounded((N, D)), shape=(N,))
    actor = make_actor(spec, Unbounded((N, 2)), ActorCriticConfig(actor=NetworkConfig(hidden=(8,)),
                                                                 actor_keys=("policy", "priv_estimate")))
    cfg = EstimatorTrainConfig(action_weight=2.5)
    trainer = EstimatorTrainer(estimator, explicit_target(("target",)), cfg, ActionMatching(actor_mean(actor)))
    losses = trainer.losses(_sequences())
    torch.testing.assert_close(losses["estimator_loss"],
                               losses["estimator_latent_loss"] + 2.5 * losses["estimator_action_loss"])
    assert losses["estimator_action_loss"] > 0
    # the action term is the mean fourth power of the action difference (the module's docstring), masked at resets
    seq = _sequences()
    with torch.no_grad(), set_recurrent_mode(True):
        pred = trainer.trained(seq.select(*trainer.trained.in_keys).clone(False))["priv_estimate"]
        diff = trainer.action_matching.action(seq, pred) - trainer.action_matching.action(seq, seq["target"])
    valid = ~seq["is_init"]
    fourth = (diff.pow(4).mean(-1, keepdim=True) * valid).sum() / valid.sum()
    torch.testing.assert_close(trainer.losses(seq)["estimator_action_loss"].detach(), fourth, rtol=1e-4, atol=1e-9)
    assert set(trainer.update(_sequences(seed=1))) == {"estimator_loss", "estimator_latent_loss", "estimator_action_loss"}
    with pytest.raises(ValueError, match="action_weight > 0 needs the teacher actor"):
        EstimatorTrainer(estimator, explicit_target(("target",)), cfg)


def _probed(seed=0):
    """A latent [N, T, 6] whose first two directions carry a quantity (two varying dimensions and a constant one)."""
    g = torch.Generator().manual_seed(seed)
    latent = torch.randn(N, T, 6, generator=g)
    q = torch.stack([3.0 * latent[..., 0] + 1.0, 0.5 * latent[..., 1], torch.zeros(N, T)], -1)
    valid = torch.ones(N, T, 1, dtype=torch.bool)
    return TensorDict({"q": q}, [N, T]), latent, valid


def test_the_probe_counts_the_error_where_the_latent_carries_the_quantity():
    seq, latent, valid = _probed()
    probe = LatentProbe(Target(("q",), lambda td: td["q"]), ridge=1e-6)
    w = probe.fit(seq, latent, valid)
    # standardised readout: 1/std of each latent direction on the varying dimensions, the constant one dropped
    assert w.shape == (6, 2)
    torch.testing.assert_close(w[:2], torch.diag(1.0 / latent[..., :2].flatten(0, 1).std(0)), atol=2e-2, rtol=2e-2)
    assert w[2:].abs().max() < 0.05
    off = latent.clone()
    off[..., 2:] += 1.0  # an error in directions that carry nothing
    assert probe(seq, off, latent, valid) < 1e-3
    along = latent.clone().requires_grad_(True)
    shifted = along + torch.tensor([0.5, 0, 0, 0, 0, 0])  # half a std along the first quantity
    loss = probe(seq, shifted, latent, valid)
    torch.testing.assert_close(loss, torch.tensor(0.5**2 / 2), atol=2e-2, rtol=5e-2)  # mean over the 2 dimensions
    loss.backward()
    assert along.grad.abs().sum() > 0


def test_trainer_adds_the_weighted_reference_term():
    torch.manual_seed(0)
    seq = _sequences()
    seq["q"] = seq["target"][..., :2] * 2.0
    probe = LatentProbe(Target(("q",), lambda td: td["q"]))
    trainer = EstimatorTrainer(_estimator(), explicit_target(("target",)), EstimatorTrainConfig(reference_weight=3.0), probe=probe)
    losses = trainer.losses(seq)
    torch.testing.assert_close(losses["estimator_loss"],
                               losses["estimator_latent_loss"] + 3.0 * losses["estimator_reference_loss"])
    assert losses["estimator_reference_loss"] > 0
    assert "q" in trainer.kept_keys
    with pytest.raises(ValueError, match="reference_weight > 0 needs the quantity"):
        EstimatorTrainer(_estimator(), explicit_target(("target",)), EstimatorTrainConfig(reference_weight=3.0))


def test_the_average_follows_the_trained_copy_at_its_rate():
    torch.manual_seed(0)
    estimator = _estimator()
    start = [p.detach().clone() for p in estimator.parameters()]
    trainer = EstimatorTrainer(estimator, explicit_target(("target",)), EstimatorTrainConfig(ema_rate=0.25))
    assert trainer.trained is not estimator and trainer.networks() == [trainer.trained]
    assert {id(p) for p in trainer.optimizer.param_groups[0]["params"]} == {id(p) for p in trainer.trained.parameters()}
    # statistics gathered on the agent's (averaged) estimator reach the trained copy before it trains
    estimator[0].module.normalizer.update(torch.randn(64, D) * 3 + 1)
    trainer.update(_sequences(seed=1))
    for mine, theirs in zip(trainer.trained.buffers(), estimator.buffers(), strict=True):
        assert torch.equal(mine, theirs)
    for p0, average, trained in zip(start, estimator.parameters(), trainer.trained.parameters(), strict=True):
        torch.testing.assert_close(average, p0 + 0.25 * (trained - p0))
    assert any(not torch.equal(p0, t) for p0, t in zip(start, trainer.trained.parameters()))


def test_an_average_at_rate_one_is_plain_training():
    runs = []
    for rate in (0.0, 1.0):
        torch.manual_seed(0)
        estimator = _estimator()
        trainer = EstimatorTrainer(estimator, explicit_target(("target",)), EstimatorTrainConfig(ema_rate=rate))
        losses = [trainer.update(_sequences(seed=k))["estimator_loss"] for k in range(3)]
        runs.append((losses, [p.detach().clone() for p in estimator.parameters()]))
    assert runs[0][0] == runs[1][0]
    for a, b in zip(runs[0][1], runs[1][1], strict=True):
        torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)


def test_aggregation_trains_on_the_new_batch_and_the_kept_ones():
    torch.manual_seed(0)
    trainer = EstimatorTrainer(_estimator(), explicit_target(("target",)),
                               EstimatorTrainConfig(aggregate=3, epochs=2, minibatches=4))
    assert trainer.kept_keys == ["estimator_hx", "is_init", "policy", "target"]
    batches = [_sequences(seed=k) for k in range(4)]
    seen = []
    losses = trainer.losses
    trainer.losses = lambda seq: (seen.append(seq["policy"][:, 0]), losses(seq))[1]
    for batch in batches[:3]:
        trainer.update(batch)
    # the window holds the last two batches (the losses' keys only, the recurrent state at the first step), oldest first
    assert len(trainer.kept) == 2 and trainer.state_keys == ["estimator_hx"]
    assert set(trainer.kept[0]["steps"].keys()) == set(trainer.kept_keys) - {"estimator_hx"}
    assert trainer.kept[0]["first", "estimator_hx"].shape == (N, 1, 32)
    assert torch.equal(trainer.kept[0]["steps", "policy"], batches[1]["policy"])
    assert torch.equal(trainer.kept[1]["steps", "policy"], batches[2]["policy"])
    seen.clear()
    trainer.update(batches[3])
    assert torch.equal(trainer.kept[-1]["steps", "policy"], batches[3]["policy"])
    # each epoch draws one batch's worth of sequences, without repeats, from the new batch and the two kept ones
    drawn = torch.cat(seen)
    assert drawn.shape[0] == 2 * N
    source = [torch.stack([(row == b["policy"][:, 0]).all(-1).any() for b in batches[1:]]).nonzero().squeeze(-1)
              for row in drawn]
    assert all(len(s) == 1 for s in source)
    assert {int(s) for s in source} == {0, 1, 2}
    for epoch in drawn.split(N):
        assert torch.unique(epoch, dim=0).shape[0] == N


def test_no_aggregation_keeps_nothing_and_the_kept_state_round_trips():
    plain = EstimatorTrainer(_estimator(), explicit_target(("target",)), EstimatorTrainConfig())
    plain.update(_sequences())
    assert len(plain.kept) == 0 and plain.kept_state() == []
    windowed = EstimatorTrainer(_estimator(), explicit_target(("target",)), EstimatorTrainConfig(aggregate=2))
    windowed.update(_sequences(seed=3))
    other = EstimatorTrainer(_estimator(), explicit_target(("target",)), EstimatorTrainConfig(aggregate=2))
    other.load_kept_state(windowed.kept_state())
    assert torch.equal(other.kept[0]["steps", "policy"], _sequences(seed=3)["policy"])
    # a checkpoint of full [N, T] batches (written before the state was kept once per sequence) is compacted
    full = _sequences(seed=4).select(*windowed.kept_keys)
    other.load_kept_state([full])
    assert torch.equal(other.kept[0]["steps", "policy"], full["policy"]) and "estimator_hx" not in other.kept[0]["steps"]
    with pytest.raises(ValueError, match=r"more than estimator_training\.aggregate - 1 = 0"):
        plain.load_kept_state(windowed.kept_state())


def test_a_kept_batch_holds_the_recurrent_state_once_per_sequence_and_trains_the_same():
    torch.manual_seed(0)
    trainer = EstimatorTrainer(_estimator(), explicit_target(("target",)), EstimatorTrainConfig(aggregate=2))
    seq = _sequences(seed=5)
    seq["is_init"][: N // 2, 0] = False  # half the sequences start mid-episode: their first state is read
    # the state at every step, as collected: zero where an episode starts (the primer's reset)
    seq["estimator_hx"] = torch.randn(N, T, 1, 32) * ~seq["is_init"][..., None]
    kept = compact(seq, trainer.state_keys)
    assert kept.shape == (N,) and "estimator_hx" not in kept["steps"].keys()
    rebuilt = expand(kept, trainer.state_keys)
    assert torch.equal(rebuilt["estimator_hx"][:, 0], seq["estimator_hx"][:, 0])
    assert not rebuilt["estimator_hx"][:, 1:].any()
    # the recurrent scan reads the state at the first step only (and zeros at resets): the same loss
    torch.testing.assert_close(trainer.loss(rebuilt), trainer.loss(seq), rtol=0, atol=0)
    # ... and that first state matters
    rebuilt["estimator_hx"][:, 0] = 0
    assert not torch.allclose(trainer.loss(rebuilt), trainer.loss(seq))
    # a state the scan would read at a reset cannot be dropped
    seq["estimator_hx"][seq["is_init"].squeeze(-1)] = 1.0
    with pytest.raises(ValueError, match="'estimator_hx' is not zero at an is_init step"):
        compact(seq, trainer.state_keys)
