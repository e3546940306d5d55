"""Export of a trained student: ONNX and TorchScript reproduce the policy; the JSON describes it."""

import json

import torch
from conftest import requires_go2, train_tiny

from facet_trl.cli import main
from facet_trl.export import DeployedPolicy, onnx_parity


@requires_go2
def test_student_export_round_trips_through_onnxruntime(student_run, tmp_path):
    ckpt = student_run / "checkpoints" / "final.pt"
    assert main(["export", str(ckpt), "--out", str(tmp_path)]) == 0
    meta = json.loads((tmp_path / "final.json").read_text())
    assert meta["onnx"]["meta"]["in_keys"] == ["command", "policy", "is_init", "estimator_hx"]
    assert meta["onnx"]["meta"]["in_shapes"] == [[[1, 27], [1, 117], [1], [1, 1, 256]]]
    assert meta["stage"] == "student" and meta["privileged_inputs"] == []
    assert len(meta["joint_names"]) == 12 and meta["action_scale"] == 0.5 and meta["stiffness"] == 25.0
    assert onnx_parity(ckpt, tmp_path / "final.onnx", steps=30) <= 1e-5

    from facet_trl.eval import load_policy

    policy = load_policy(ckpt)
    scripted = torch.jit.load(str(tmp_path / "final.ts"))
    deployed = DeployedPolicy(policy.module).eval()
    inputs = [torch.randn(3, 27), torch.randn(3, 117), torch.tensor([True, False, False]), torch.randn(3, 1, 256)]
    for a, b in zip(scripted(*inputs), deployed(*inputs)):
        torch.testing.assert_close(a, b)


@requires_go2
def test_velocity_baseline_export_names_its_simulator_inputs(tmp_path):
    ckpt = train_tiny("robust", tmp_path) / "checkpoints" / "final.pt"
    assert main(["export", str(ckpt), "--out", str(tmp_path / "out")]) == 0
    meta = json.loads((tmp_path / "out" / "final.json").read_text())
    assert meta["onnx"]["meta"]["in_keys"] == ["command_vel", "policy", "vel"]
    assert meta["privileged_inputs"] == ["vel"]  # the true base velocity: simulation only
    assert onnx_parity(ckpt, tmp_path / "out" / "final.onnx", steps=10) <= 1e-5


@requires_go2
def test_export_of_a_missing_checkpoint_fails_clearly(tmp_path):
    assert main(["export", str(tmp_path / "none.pt")]) == 2


@requires_go2
def test_policy_checkpoint_acts_like_the_run_checkpoint_and_cannot_resume(student_run, tmp_path):
    from facet_trl.eval import load_policy, rollout
    from facet_trl.training.checkpoint import load_checkpoint

    ckpt = student_run / "checkpoints" / "final.pt"
    assert main(["export", str(ckpt), "--out", str(tmp_path), "--name", "shipped", "--no-torchscript"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shipped.json", "shipped.onnx", "shipped.pt"]
    slim = load_checkpoint(tmp_path / "shipped.pt")
    assert slim["policy_only"] and not {"optimizers", "rng", "env"} & set(slim)
    assert slim["modules"].keys() == load_checkpoint(ckpt)["modules"].keys()
    assert json.loads((tmp_path / "shipped.json").read_text())["checkpoint"] == "shipped.pt"

    actions = []
    for path in (ckpt, tmp_path / "shipped.pt"):
        policy = load_policy(path)
        env = policy.make_env(4, seed=3)
        actions.append(rollout(policy, env, 10)["action"])
        env.close()
    torch.testing.assert_close(actions[0], actions[1], rtol=0, atol=0)

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yaml").write_text((student_run / "config.yaml").read_text())
    (tmp_path / "shipped.pt").rename(run / "checkpoints" / "latest.pt")
    assert main(["train", "--resume", str(run)]) == 2


@requires_go2
def test_a_student_trains_from_a_policy_checkpoint_of_its_teacher(teacher_run, tmp_path):
    from conftest import train_tiny

    assert main(["export", str(teacher_run / "checkpoints" / "final.pt"), "--out", str(tmp_path), "--name", "teacher",
                 "--no-torchscript"]) == 0
    train_tiny("facet_student", tmp_path / "runs", f"train.teacher_checkpoint={tmp_path / 'teacher.pt'}")
    assert (tmp_path / "runs" / "facet_student" / "checkpoints" / "final.pt").is_file()
