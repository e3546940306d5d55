"""``PolicySwitch``: a rollout policy that runs one of two policies (DAgger's mixing with β = 1 or 0).

FACET's student can collect its first estimator-training batches with the privileged
teacher (β = 1: the states a good policy visits, while the estimate is still poor) and
then with itself (β = 0: the states its own estimate leads to). Both policies read the
same tensordict; what the first writes and the second does not (the teacher's
``priv_latent``) is dropped, so every batch has the same keys.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase


class PolicySwitch(TensorDictModuleBase):
    """Runs ``first`` while ``use_first`` is set, ``second`` otherwise.

    ``use_first`` is a buffer, so it travels with the state dict (to collector workers).
    """

    def __init__(self, first: TensorDictModuleBase, second: TensorDictModuleBase, use_first: bool = True):
        super().__init__()
        self.first, self.second = first, second
        self.in_keys = list(dict.fromkeys([*first.in_keys, *second.in_keys]))
        self.out_keys = list(second.out_keys)
        self._extra = [k for k in first.out_keys if k not in second.out_keys]
        self.register_buffer("use_first", torch.tensor(use_first))

    def set_first(self, use_first: bool) -> None:
        self.use_first.fill_(use_first)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not bool(self.use_first):
            return self.second(tensordict)
        out = self.first(tensordict)
        for key in self._extra:
            out.del_(key)
        return out
