"""PolicySwitch: the teacher's rollouts first, then the student's, with the same keys either way."""

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn

from facet_trl.modules import PolicySwitch


def test_switch_runs_the_selected_policy_and_drops_what_only_the_first_writes():
    torch.manual_seed(0)
    teacher = TensorDictSequential(TensorDictModule(nn.Linear(3, 2), ["priv"], ["priv_latent"]),
                                   TensorDictModule(nn.Linear(2, 1), ["priv_latent"], ["action"]))
    student = TensorDictModule(nn.Linear(3, 1), ["policy"], ["action"])
    switch = PolicySwitch(teacher, student)
    td = TensorDict({"priv": torch.randn(4, 3), "policy": torch.randn(4, 3)}, [4])
    assert set(switch.in_keys) == {"priv", "policy"} and switch.out_keys == ["action"]

    out = switch(td.clone())
    torch.testing.assert_close(out["action"], teacher(td.clone())["action"])
    assert "priv_latent" not in out.keys()

    switch.set_first(False)
    out = switch(td.clone())
    torch.testing.assert_close(out["action"], student(td.clone())["action"])
    # the choice is a buffer: a copy made from the state dict (a collector worker) follows it
    copy = PolicySwitch(teacher, student)
    copy.load_state_dict(switch.state_dict())
    assert not bool(copy.use_first)
