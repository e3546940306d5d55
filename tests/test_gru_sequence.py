"""SequenceGRUModule against TorchRL's GRUModule: the same outputs and gradients with resets mid-sequence."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.modules import GRUModule, set_recurrent_mode

from facet_trl.modules.gru_sequence import SequenceGRUModule

KEYS = {"in_keys": ["x", "hx", "is_init"], "out_keys": ["out", ("next", "hx")]}


def pair(input_size=5, hidden=7):
    torch.manual_seed(0)
    ref = GRUModule(input_size=input_size, hidden_size=hidden, recurrent_backend="scan", recurrent_recompute="full",
                    **KEYS)
    mine = SequenceGRUModule(input_size=input_size, hidden_size=hidden, **KEYS)
    mine.load_state_dict(ref.state_dict())
    return ref, mine


def sequences(batch=(6,), steps=9, input_size=5, hidden=7):
    gen = torch.Generator().manual_seed(1)
    is_init = torch.rand(*batch, steps, 1, generator=gen) < 0.2
    is_init[..., 0, 0] = torch.arange(batch[-1]) % 2 == 0  # half start a new episode, half go on from hx[:, 0]
    is_init[..., 1, 0] = ~is_init[..., 1, 0]  # a reset at step 1 in some sequences, none in others
    hx = torch.randn(*batch, steps, 1, hidden, generator=gen)  # states at the resets are used, others ignored
    x = torch.randn(*batch, steps, input_size, generator=gen)
    return TensorDict({"x": x, "hx": hx, "is_init": is_init}, [*batch, steps])


@pytest.mark.parametrize("batch", [(6,), (2, 3)])
def test_recurrent_mode_matches_torchrl_outputs_and_gradients(batch):
    ref, mine = pair()
    data = sequences(batch)
    grads, outs = [], []
    weight = torch.randn(*batch, 9, 7, generator=torch.Generator().manual_seed(2))
    for module in (ref, mine):
        td = data.clone()
        x, hx = td["x"].requires_grad_(True), td["hx"].requires_grad_(True)
        with set_recurrent_mode(True):
            out = module(td)
        (out["out"] * weight).sum().backward()
        outs.append(out)
        grads.append([p.grad for p in module.parameters()] + [x.grad, hx.grad])
    torch.testing.assert_close(outs[1]["out"], outs[0]["out"], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(outs[1]["next", "hx"], outs[0]["next", "hx"], atol=1e-5, rtol=1e-5)
    assert (outs[1]["next", "hx"] == 0).any() and (outs[1]["next", "hx"] != 0).any()
    for theirs, ours in zip(*grads, strict=True):
        torch.testing.assert_close(ours, theirs, atol=1e-5, rtol=1e-4)
    assert grads[1][-1].abs().sum() > 0  # the states at the resets receive gradient


def test_a_reset_forgets_the_history():
    _, mine = pair()
    data = sequences()
    data["is_init"][:] = False
    data["is_init"][:, 4] = True
    changed = data.clone()
    changed["x"][:, :4] += 1.0  # only steps before the reset differ
    with set_recurrent_mode(True):
        a, b = mine(data)["out"], mine(changed)["out"]
    assert not torch.allclose(a[:, :4], b[:, :4])
    torch.testing.assert_close(a[:, 4:], b[:, 4:])


def test_single_steps_are_torchrl_s():
    ref, mine = pair()
    step = sequences()[:, 0]
    torch.testing.assert_close(mine(step.clone())["out"], ref(step.clone())["out"])
    assert mine.make_tensordict_primer().primers["hx"].shape == ref.make_tensordict_primer().primers["hx"].shape


def test_unsupported_configurations_are_refused():
    with pytest.raises(ValueError, match="one unidirectional"):
        SequenceGRUModule(input_size=3, hidden_size=4, num_layers=2, **KEYS)
