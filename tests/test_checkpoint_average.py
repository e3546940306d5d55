"""``facet-trl average``: the mean weights of several checkpoints, as a policy checkpoint that acts."""

import copy
import logging

import torch
from conftest import requires_go2

from facet_trl.cli import main
from facet_trl.training.checkpoint import load_checkpoint, save_checkpoint


def _shifted(state, sign, shift_normalisers=False):
    """``state`` with every float weight moved by ``sign`` x a fixed pattern (normalisers too, if asked)."""
    out = copy.deepcopy(state)
    gen = torch.Generator().manual_seed(0)
    for module in out["modules"].values():
        for key, value in module.items():
            delta = torch.randn(value.shape, generator=gen) * 0.05 if torch.is_floating_point(value) else None
            if delta is not None and (shift_normalisers or ".normalizer." not in key):
                module[key] = value + sign * delta
    return out


@requires_go2
def test_the_average_holds_the_mean_weights_and_acts_as_their_mean(student_run, tmp_path, caplog):
    from facet_trl.eval import load_policy, rollout

    source = student_run / "checkpoints" / "final.pt"
    state = load_checkpoint(source)
    up, down = tmp_path / "up.pt", tmp_path / "down.pt"
    save_checkpoint(up, _shifted(state, +1, shift_normalisers=True))
    save_checkpoint(down, _shifted(state, -1))

    assert main(["average", str(tmp_path / "two.pt"), str(source), str(up)]) == 0
    two, shifted = load_checkpoint(tmp_path / "two.pt"), load_checkpoint(up)
    assert two["policy_only"] and two["stage"] == "student"
    assert [a["path"] for a in two["averaged_from"]] == [str(source), str(up)]
    for name, module in two["modules"].items():
        for key, value in module.items():
            if ".normalizer." in key:  # the last checkpoint's statistics
                assert torch.equal(value, shifted["modules"][name][key]), (name, key)
            elif torch.is_floating_point(value):
                mean = (state["modules"][name][key] + shifted["modules"][name][key]) / 2
                torch.testing.assert_close(value, mean, rtol=0, atol=1e-6)

    # the mean of w, w + d and w - d is w: the average acts as the source checkpoint does
    assert main(["average", str(tmp_path / "three.pt"), str(up), str(source), str(down)]) == 0
    actions = []
    for path in (source, tmp_path / "three.pt", down):
        policy = load_policy(path)
        env = policy.make_env(4, seed=3)
        actions.append(rollout(policy, env, 10)["action"])
        env.close()
    torch.testing.assert_close(actions[0], actions[1], rtol=0, atol=1e-5)
    assert (actions[0] - actions[2]).abs().max() > 1e-3  # a shifted checkpoint acts differently
    assert main(["export", str(tmp_path / "three.pt"), "--out", str(tmp_path / "onnx"), "--no-torchscript"]) == 0

    caplog.set_level(logging.ERROR, logger="facet_trl")
    assert main(["average", str(tmp_path / "x.pt"), str(source)]) == 2
    assert "two or more checkpoints" in caplog.text
    assert main(["average", str(tmp_path / "x.pt"), str(source), str(tmp_path / "missing.pt")]) == 2
    assert "missing.pt' does not exist" in caplog.text
    other = copy.deepcopy(state)
    other["stage"] = "teacher"
    save_checkpoint(tmp_path / "teacher.pt", other)
    assert main(["average", str(tmp_path / "x.pt"), str(source), str(tmp_path / "teacher.pt")]) == 2
    assert "their stage differs" in caplog.text
    narrow = copy.deepcopy(state)
    key = next(k for k in narrow["modules"]["actor"] if k.endswith("weight"))
    narrow["modules"]["actor"][key] = narrow["modules"]["actor"][key][:1]
    save_checkpoint(tmp_path / "narrow.pt", narrow)
    assert main(["average", str(tmp_path / "x.pt"), str(source), str(tmp_path / "narrow.pt")]) == 2
    assert f"actor.{key} has shape" in caplog.text
    assert not (tmp_path / "x.pt").exists()
