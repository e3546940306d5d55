"""The estimator's truncated-BPTT regression: recurrent mode equals stepping, and memory is learned."""

import torch
from tensordict import TensorDict
from torchrl.data import Composite, Unbounded

from facet_trl.modules import EstimatorConfig, NetworkConfig, make_estimator
from facet_trl.modules.networks import ConcatMLP
from facet_trl.training.config import EstimatorTrainConfig
from facet_trl.training.estimator_training import EstimatorTrainer, explicit_target, masked_mse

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
