"""A GRU over ``[B, T]`` sequences that restart at ``is_init``, for truncated BPTT on CPU.

:class:`SequenceGRUModule` is TorchRL's :class:`~torchrl.modules.GRUModule` (same
parameters, state keys, single-step mode and primer) whose recurrent mode runs
:func:`gru_sequence`: the input projection of every step in one matrix product, a per-step
loop with one product per step forward and one backward (a hand-written backward: the
weight gradients are products over all steps at the end). TorchRL's recurrent
backends with resets cost more on a CPU: ``pad`` splits and pads the trajectories,
``scan`` runs six gate products per step through a scan operator or checkpointed
recompute. The result is the ``scan`` backend's, within float rounding
(``tests/test_gru_sequence.py``).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import dispatch
from torch.autograd.function import once_differentiable
from torchrl.modules import GRUModule


class _GRUSequence(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x, initial, reset_hidden, is_init, w_ih, w_hh, b_ih, b_hh):
        steps, batch, _ = x.shape
        hidden = initial.shape[-1]
        gates_x = torch.addmm(b_ih, x.reshape(steps * batch, -1), w_ih.t()).view(steps, batch, 3 * hidden)
        out = x.new_empty(steps, batch, hidden)
        previous = x.new_empty(steps, batch, hidden)  # the state each step starts from (after a reset)
        gates_h = x.new_empty(steps, batch, 3 * hidden)  # the recurrent products
        rz = x.new_empty(steps, batch, 2 * hidden)  # reset and update gates
        new = x.new_empty(steps, batch, hidden)  # the candidate state
        h = initial
        for t in range(steps):
            h = torch.where(is_init[t].unsqueeze(-1), reset_hidden[t], h, out=previous[t])
            torch.addmm(b_hh, h, w_hh.t(), out=gates_h[t])
            torch.sigmoid(torch.add(gates_x[t, :, : 2 * hidden], gates_h[t, :, : 2 * hidden]), out=rz[t])
            torch.tanh(torch.addcmul(gates_x[t, :, 2 * hidden:], rz[t, :, :hidden], gates_h[t, :, 2 * hidden:]),
                       out=new[t])
            h = torch.addcmul(new[t], rz[t, :, hidden:], h - new[t], out=out[t])
        ctx.save_for_backward(x, is_init, w_ih, w_hh, previous, rz, new, gates_h)
        return out

    @staticmethod
    @once_differentiable
    def backward(ctx, grad_out):
        x, is_init, w_ih, w_hh, previous, rz, new, gates_h = ctx.saved_tensors
        steps, batch, hidden = previous.shape
        d_gates_x = grad_out.new_empty(steps, batch, 3 * hidden)
        d_h_n = grad_out.new_empty(steps, batch, hidden)  # the recurrent products' gradient: d_gates_x's, but this third
        d_reset = torch.zeros_like(previous) if ctx.needs_input_grad[2] else None
        carry = grad_out.new_zeros(batch, hidden)
        w_rz, w_n = w_hh[: 2 * hidden], w_hh[2 * hidden:]
        for t in reversed(range(steps)):
            d_h = grad_out[t] + carry
            r, z, n = rz[t, :, :hidden], rz[t, :, hidden:], new[t]
            d_n = torch.mul(d_h * (1 - z), 1 - n * n, out=d_gates_x[t, :, 2 * hidden:])
            torch.mul(d_h * (previous[t] - n), z * (1 - z), out=d_gates_x[t, :, hidden: 2 * hidden])
            torch.mul(d_n * gates_h[t, :, 2 * hidden:], r * (1 - r), out=d_gates_x[t, :, :hidden])
            torch.mul(d_n, r, out=d_h_n[t])
            d_previous = torch.addmm(torch.addmm(d_h * z, d_gates_x[t, :, : 2 * hidden], w_rz), d_h_n[t], w_n)
            init = is_init[t].unsqueeze(-1)
            if d_reset is not None:
                torch.mul(d_previous, init, out=d_reset[t])
            carry = torch.where(init, 0.0, d_previous)
        flat_x, flat_n = d_gates_x.view(steps * batch, -1), d_h_n.view(steps * batch, -1)
        flat_previous = previous.view(steps * batch, -1)
        d_x = (flat_x @ w_ih).view_as(x) if ctx.needs_input_grad[0] else None
        d_w_ih = flat_x.t() @ x.reshape(steps * batch, -1)
        d_w_hh = torch.cat([flat_x[:, : 2 * hidden].t() @ flat_previous, flat_n.t() @ flat_previous])
        d_b_ih = flat_x.sum(0)
        d_b_hh = torch.cat([d_b_ih[: 2 * hidden], flat_n.sum(0)])
        return d_x, carry, d_reset, None, d_w_ih, d_w_hh, d_b_ih, d_b_hh


def gru_sequence(x: torch.Tensor, initial: torch.Tensor, reset_hidden: torch.Tensor, is_init: torch.Tensor,
                 w_ih: torch.Tensor, w_hh: torch.Tensor, b_ih: torch.Tensor, b_hh: torch.Tensor) -> torch.Tensor:
    """One GRU layer (``torch.nn.GRU``'s gates and parameters) over time-major ``x`` [T, B, I].

    The state starts at ``initial`` [B, H]; where ``is_init`` [T, B] is set, the step starts from
    ``reset_hidden`` [T, B, H] instead of the previous step's state (TorchRL's recurrent-mode
    convention). Returns every step's state [T, B, H]."""
    return _GRUSequence.apply(x, initial, reset_hidden, is_init, w_ih, w_hh, b_ih, b_hh)


class SequenceGRUModule(GRUModule):
    """TorchRL's ``GRUModule`` (one layer, with bias) whose recurrent mode runs :func:`gru_sequence`.

    Single steps (collection, export) and every other configuration are ``GRUModule``'s. Outputs in
    recurrent mode as TorchRL's: each step's state, and the next state where a trajectory ends (the
    batch's last step or before an ``is_init``), zero elsewhere."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        gru = self.gru
        if gru.num_layers != 1 or not gru.bias or gru.bidirectional or gru.dropout or not gru.batch_first:
            raise ValueError("SequenceGRUModule supports one unidirectional batch-first layer with bias, no dropout")

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not self.recurrent_mode or torch.is_autocast_enabled(tensordict.device.type if tensordict.device else "cpu"):
            return super().forward(tensordict)
        shape = tensordict.shape
        if tensordict.ndim == 0:
            raise ValueError("SequenceGRUModule in recurrent mode needs a time dimension")
        if tensordict.ndim == 1:
            td = tensordict.unsqueeze(0)
        elif tensordict.ndim == 2:
            td = tensordict
        else:
            td = tensordict.flatten(0, -2)
        value_key, hidden_key, init_key = self.in_keys
        x = td.get(value_key)
        batch, steps = x.shape[:2]
        is_init = td.get(init_key).squeeze(-1)
        hidden_in = td.get(hidden_key, None)
        hidden_in = x.new_zeros(batch, steps, self.gru.hidden_size) if hidden_in is None else hidden_in[..., 0, :]
        time_major = hidden_in.transpose(0, 1)
        gru = self.gru
        out = gru_sequence(x.transpose(0, 1), time_major[0], time_major, is_init.t(),
                           gru.weight_ih_l0, gru.weight_hh_l0, gru.bias_ih_l0, gru.bias_hh_l0).transpose(0, 1)
        ends = torch.ones_like(is_init)
        ends[:, :-1] = is_init[:, 1:]
        td.set(self.out_keys[0], out)
        td.set(self.out_keys[1], torch.where(ends.unsqueeze(-1), out, 0.0).unsqueeze(-2))
        if td is not tensordict:
            tensordict.update(td.reshape(shape))
        return tensordict
