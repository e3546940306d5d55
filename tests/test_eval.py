"""The evaluation suite's physics and measurements, small sizes."""

import logging
import math

import pandas as pd
import pytest
import torch
from conftest import REFERENCE_POLICIES, requires_go2, requires_reference_policies

from facet_trl.eval.compliance import steady_speed
from facet_trl.eval.impedance_id import fit_impedance
from facet_trl.eval.wall import approach_speed, collision_impulse
from facet_trl.transforms.virtual_wall import wall_force

FACET_ONNX = REFERENCE_POLICIES / "facet_go2.onnx"


def _mass_spring_damper(m, kd, kp, force, dt=0.02, substeps=20):
    """Exact-enough integration of m x'' + kd x' + kp x = F(t) for force [N, T]; returns x [N, T]."""
    x = torch.zeros(force.shape[0], dtype=torch.float64)
    v = torch.zeros_like(x)
    out = []
    for t in range(force.shape[1]):
        for _ in range(substeps):
            a = (force[:, t] - kd * v - kp * x) / m
            v = v + a * dt / substeps
            x = x + v * dt / substeps
        out.append(x.clone())
    return torch.stack(out, 1)


def test_wall_force_is_the_spring_damper_model_when_penetrating():
    pos = torch.tensor([[2.1, 0.0, 0.3], [1.9, 0.0, 0.3], [0.0, 3.05, 0.3]])
    vel = torch.tensor([[1.0, 0.5, 0.0], [1.0, 0.0, 0.0], [0.2, 0.4, 0.0]])
    origin = torch.tensor([[2.0, 0.0], [2.0, 0.0], [0.0, 3.0]])
    normal = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    f = wall_force(pos, vel, origin, normal, stiffness=700.0, damping=4.0)
    torch.testing.assert_close(f[0], torch.tensor([-(700 * 0.1 + 4 * 1.0), 0.0, 0.0]))
    torch.testing.assert_close(f[1], torch.zeros(3))  # not yet at the wall
    torch.testing.assert_close(f[2], torch.tensor([0.0, -(700 * 0.05 + 4 * 0.4), 0.0]), rtol=1e-4, atol=1e-4)


def test_collision_impulse_integrates_the_window_after_first_contact():
    force = torch.zeros(2, 100, 3)
    force[0, 10:60, 0] = -50.0  # 1 s of contact: only the first 0.5 s count
    impulse = collision_impulse(force, dt=0.02, window=0.5)
    assert impulse[0].item() == pytest.approx(25.0) and math.isnan(impulse[1].item())


def test_approach_speed_is_the_mean_normal_velocity_over_the_window_before_first_contact():
    dt, T = 0.02, 100
    velocity = torch.zeros(3, T, 3)
    velocity[0, :, 0] = torch.linspace(0.0, 2.0, T)  # accelerating along x
    velocity[1, :, :2] = torch.tensor([0.6, 0.8])  # 1 m/s at 53 degrees to x
    velocity[2, :, 0] = 1.0
    normal = torch.tensor([[1.0, 0.0], [0.6, 0.8], [1.0, 0.0]])
    force = torch.zeros(3, T, 3)
    force[0, 60:, 0] = -10.0  # first contact at step 60: the window is steps 35..59
    force[1, 80:82, 1] = -1.0
    speed = approach_speed(velocity, normal, force, dt, window=0.5)
    assert speed[0].item() == pytest.approx(velocity[0, 35:60, 0].mean().item())
    assert speed[1].item() == pytest.approx(1.0)
    assert math.isnan(speed[2].item())  # never touched


def test_compliance_measurement_recovers_f_over_kd_of_a_point_mass():
    force = torch.full((3, 300), 8.0, dtype=torch.float64)
    kd = torch.tensor([4.0, 8.0, 11.0], dtype=torch.float64)
    x = _mass_spring_damper(torch.tensor([1.0, 2.0, 4.0], dtype=torch.float64), kd, 0.0, force)
    xy = torch.stack([x, torch.zeros_like(x)], -1)
    speed = steady_speed(xy, torch.tensor([[1.0, 0.0]] * 3, dtype=torch.float64), 0.02, since=150)
    torch.testing.assert_close(speed, 8.0 / kd, rtol=0.02, atol=0.0)


def test_impedance_fit_recovers_mass_damping_and_stiffness():
    g = torch.Generator().manual_seed(0)
    force = torch.zeros(4, 350, dtype=torch.float64)
    force[:, 50:200] = 15.0
    m, kd, kp = torch.tensor([1.0, 2.0, 1.0, 4.0]), torch.tensor([6.0, 8.0, 10.0, 11.0]), torch.tensor([8.0, 16.0, 24.0, 32.0])
    x = _mass_spring_damper(m.double(), kd.double(), kp.double(), force)
    x = x + 1e-4 * torch.randn(x.shape, generator=g, dtype=torch.float64)  # gait-like jitter, small
    fit = fit_impedance(x, force, dt=0.02)
    torch.testing.assert_close(fit[:, 2], kp.double(), rtol=0.05, atol=0.0)
    torch.testing.assert_close(fit[:, 1], kd.double(), rtol=0.1, atol=0.0)
    torch.testing.assert_close(fit[:, 0], m.double(), rtol=0.15, atol=0.0)


@requires_go2
def test_virtual_wall_force_reaches_the_physics_as_the_model_says():
    from facet_trl import make_facet_env
    from facet_trl.eval.wall import WallConfig, add_wall

    env = make_facet_env({"env": {"num_envs": 4}, "forces": {"constant_prob": 0.0, "impulse_prob": 0.0}})
    add_wall(env, WallConfig(distance=0.0, stiffness=700.0, damping=4.0))
    td = env.reset()
    touched = 0
    for _ in range(30):
        td["action"] = torch.zeros(4, 12)
        expected = wall_force(td["base_pos_w"], td["base_lin_vel_w"], td["wall", "origin"], td["wall", "normal"], 700.0, 4.0)
        td = env.step(td)
        torch.testing.assert_close(td["next", "applied_ext_force"], expected)
        touched += int((expected.abs().sum(-1) > 0).sum())
        td = td["next"]
    assert touched > 0  # the robots sag and drift: the wall at their start position acts


@requires_go2
@requires_reference_policies
def test_impulse_integral_is_half_peak_times_duration_and_facet_survives(tmp_path):
    from facet_trl.eval import load_policy
    from facet_trl.eval.impulse import ImpulseConfig, impulse_experiment

    policy = load_policy(FACET_ONNX)
    cfg = ImpulseConfig(peaks=(100.0, 200.0), num_envs=4, seconds=4.0, duration=0.4)
    table = impulse_experiment([policy], cfg, tmp_path)
    survived = table["success_rate"] == 1.0
    assert survived.any(), table
    expected = 0.5 * table["peak_N"] * table["duration_s"]
    assert ((table["impulse_integral_Ns"] - expected).abs()[survived] < 0.01 * expected[survived]).all(), table
    assert (tmp_path / "impulse.png").stat().st_size > 10_000
    assert list(pd.read_csv(tmp_path / "impulse.csv")["peak_N"]) == [100.0, 200.0]
    touched = table[[c for c in table.columns if c.startswith("touched_")]]
    assert list(touched.columns) == ["touched_base", *(f"touched_{leg}_{part}" for part in ("thigh", "calf")
                                                       for leg in ("FL", "FR", "RL", "RR"))]
    # an env in which any body touched the ground is not a success
    assert (table["success_rate"] <= 1.0 - touched.max(axis=1) + 1e-9).all(), table


@requires_go2
@requires_reference_policies
def test_experiment_step_counts_follow_the_envs_control_period(tmp_path, caplog):
    import dataclasses

    from facet_trl.envs.robots import GO2, register_robot
    from facet_trl.eval import load_policy
    from facet_trl.eval.walk import WalkConfig, walk_experiment

    policy = load_policy(FACET_ONNX)
    assert policy.dt == policy.make_env(1).base_env.dt == 0.02 and policy.steps(1.5) == 75
    register_robot(dataclasses.replace(GO2, name="go2_2substeps", sim=dataclasses.replace(GO2.sim, substeps=2)),
                   overwrite=True)
    fast = dataclasses.replace(policy, env_cfg=dataclasses.replace(
        policy.env_cfg, env=dataclasses.replace(policy.env_cfg.env, robot="go2_2substeps")))
    assert fast.dt == policy.dt / 2 == fast.make_env(1).base_env.dt and fast.steps(1.5) == 150
    # an experiment of 1.5 s rolls out 1.5 s of control steps at either period
    with caplog.at_level(logging.INFO, logger="facet_trl"):
        walk_experiment([policy, fast], WalkConfig(num_envs=2, seconds=1.5, since=0.5, velocities=(0.5,)), tmp_path)
    steps = [int(m.split(": ")[-1].split(" steps")[0]) for m in caplog.messages if " steps x " in m]
    assert steps == [75, 150], caplog.messages


def test_bodies_touched_counts_each_body_from_the_start_step_and_explains_failure_free():
    from tensordict import TensorDict

    from facet_trl.eval.scenes import bodies_touched, failure_free

    contact = torch.zeros(4, 5, 3, dtype=torch.bool)  # [envs, steps, bodies]
    contact[0, 1, 0] = True      # before start=2: not counted
    contact[1, 3, 2] = True
    contact[2, 2, 2] = True
    contact[2, 4, 1] = True
    out = TensorDict({"next": {"undesired_contact": contact, "terminated": torch.zeros(4, 5, 1, dtype=torch.bool)}},
                     batch_size=[4, 5])
    assert bodies_touched(out, start=2).tolist() == [0.0, 0.25, 0.5]
    assert bodies_touched(out).tolist() == [0.25, 0.25, 0.5]
    assert failure_free(out, start=2).tolist() == [True, False, False, True]


@requires_go2
@requires_reference_policies
def test_walk_follows_the_command_and_force_events_are_the_training_ones(tmp_path, caplog):
    from facet_trl.cli import main

    for forces in ("false", "true"):
        out = tmp_path / forces
        with caplog.at_level(logging.INFO, logger="facet_trl.eval"):
            assert main(["eval", "walk", "--policy", f"FACET={FACET_ONNX}", "--policy", str(REFERENCE_POLICIES / "vanilla_go2.onnx"),
                         "--num-envs", "4", "--out", str(out), "--set", "seconds=4.0", "--set", "since=1.5",
                         "--set", "velocities=[0.5,1.0]", "--set", f"forces={forces}"]) == 0
        assert "FACET walk 1 m/s: 200 steps x 4 envs" in caplog.text  # each rollout is logged as it ends
        table = pd.read_csv(out / "walk" / "walk.csv")
        assert (out / "walk" / "walk.png").stat().st_size > 10_000
        assert list(table["command_mps"]) == [0.5, 1.0, 0.5, 1.0]
        if forces == "false":
            assert (table["impulse_received_Ns"] == 0).all() and (table["survival_rate"] == 1.0).all(), table
            # both walk forward, faster at the faster command (the released FACET tracks ~0.7 of it, see docs)
            fast, slow = table[table["command_mps"] == 1.0], table[table["command_mps"] == 0.5]
            assert (fast["forward_speed_mps"].to_numpy() > slow["forward_speed_mps"].to_numpy() + 0.15).all(), table
            assert (fast["forward_speed_mps"] > 0.55).all(), table
        else:
            assert (table["impulse_received_Ns"] > 5.0).all(), table  # 4 s of the training distribution at full rate


@requires_go2
@requires_reference_policies
def test_eval_cli_runs_every_experiment_on_a_reference_policy(tmp_path):
    from facet_trl.cli import main

    # every experiment at 2 envs, on fewer or shorter conditions than its defaults (the wall keeps its four gains)
    shorter = {"wall": "seconds=3.0", "compliance": "kds=[8]", "pull": "pulls=[40,100]", "impedance-id": "kps=[8,32]"}
    for experiment, setting in shorter.items():
        assert main(["eval", experiment, "--policy", f"FACET={FACET_ONNX}", "--num-envs", "2", "--out", str(tmp_path),
                     "--set", setting]) == 0
        files = list((tmp_path / experiment).glob("*"))
        assert any(f.suffix == ".png" for f in files) and any(f.suffix == ".csv" for f in files), files
    wall = pd.read_csv(tmp_path / "wall" / "wall.csv")
    assert set(wall["kp"]) == {8.0, 16.0, 24.0, 32.0} and (wall["policy"] == "FACET").all()
    assert main(["eval", "wall", "--policy", f"FACET={FACET_ONNX}", "--num-envs", "2", "--out", str(tmp_path / "sweep"),
                 "--set", "kps=[16]", "--set", "velocities=[0.5,1.5]"]) == 0
    sweep = pd.read_csv(tmp_path / "sweep" / "wall" / "wall.csv")
    assert list(sweep["command_mps"]) == [0.5, 1.5]
    touched = sweep[sweep["touched"] > 0]
    assert (touched["median_approach_speed_mps"] > 0.1).all(), sweep  # walking into the wall
    assert main(["eval", "pull", "--policy", str(REFERENCE_POLICIES / "vanilla_go2.onnx"), "--num-envs", "2"]) == 2
    assert main(["eval", "wall", "--policy", str(tmp_path / "missing.pt")]) == 2
    assert main(["eval", "impulse", "--policy", str(FACET_ONNX), "--set", "peak=100"]) == 2  # unknown setting
    assert main(["eval", "walk", "--policy", str(FACET_ONNX), "--set", "seconds=2.0"]) == 2  # no time after `since`
    assert main(["eval", "walk", "--policy", str(FACET_ONNX), "--policy", str(FACET_ONNX)]) == 2  # one label twice
    assert main(["eval", "impulse", "--policy", str(FACET_ONNX), "--num-envs", "2", "--out", str(tmp_path),
                 "--set", "peaks=[100]", "--set", "duration=0.4", "--set", "seconds=3.0"]) == 0
    impulse = pd.read_csv(tmp_path / "impulse" / "impulse.csv")
    assert list(impulse["peak_N"]) == [100.0] and (impulse["duration_s"] == 0.4).all()


@requires_go2
def test_second_reference_with_out_prefix_reproduces_the_training_targets():
    from facet_trl import make_facet_env
    from facet_trl.transforms import ImpedanceReference, VirtualWall

    # no terminations: a reset restarts every lane, and the open-loop lane differs only in episodes past step 32
    env = make_facet_env({"env": {"num_envs": 3, "contact_termination_time": 10.0, "tilt_termination": 1.0}})
    env.append_transform(ImpedanceReference((8, 16, 32, 0), dt=env.base_env.dt, out_prefix="metrics"))
    out = env.rollout(40, break_when_any_done=False)
    assert not out["next", "done"].any()
    for key in ("ref_pos", "ref_vel"):
        torch.testing.assert_close(out["next", "metrics", key][..., :3, :, :], out["next", "impedance", key])
    assert not torch.equal(out["next", "metrics", "ref_pos"][..., 3, :, :], out["next", "impedance", "ref_pos"][..., 2, :, :])
    assert env.transform_of(ImpedanceReference) is env.transform[env.index_of(ImpedanceReference)]
    with pytest.raises(ValueError, match="no VirtualWall transform"):
        env.index_of(VirtualWall)


def test_ablation_errors_are_the_papers_sums_of_squares_over_the_steps_the_robot_is_up():
    from tensordict import TensorDict

    from facet_trl.eval.ablation import OFFSETS, tracking_errors

    n, t, k = 2, 3, len(OFFSETS)
    ref_pos = torch.zeros(n, t, k, 1, 3)
    ref_pos[..., 0] = torch.arange(1.0, k + 1).view(1, 1, k, 1)  # offset j is j + 1 m away along x
    ref_vel = torch.zeros(n, t, k, 1, 3)
    ref_vel[..., 1] = 2.0  # 2 m/s off along y at every offset
    ref_acc = torch.zeros(n, t, 1, 3)
    ref_acc[..., 0] = 3.0
    ref_acc[..., 1] = 4.0  # 5 m/s² off
    alive = torch.tensor([[True, True, True], [True, False, False]])
    ref_pos[1, 1:] = 100.0  # after the fall: must not count
    nxt = TensorDict({"impedance": {"pos": torch.zeros(n, t, 1, 3), "vel": torch.zeros(n, t, 1, 3)},
                      "metrics": {"ref_pos": ref_pos, "ref_vel": ref_vel},
                      "closed": {"ref_acc": ref_acc}, "base_lin_acc_w": torch.zeros(n, t, 3)}, [n, t])
    errors = tracking_errors(TensorDict({"next": nxt}, [n, t]), alive)
    assert errors["pos_err"] == pytest.approx(sum((j + 1) ** 2 for j in range(k)))  # 1 + 4 + 9 + 16
    assert errors["vel_err"] == pytest.approx(k * 4.0)
    assert errors["acc_err"] == pytest.approx(25.0)
    assert errors["pos_dist_8dt"] == pytest.approx(1.0) and errors["pos_dist_open"] == pytest.approx(4.0)
    assert errors["acc_dist_closed"] == pytest.approx(5.0)


@requires_go2
@requires_reference_policies
def test_ablation_table_is_normalised_to_the_reference_policy(tmp_path, student_run):
    from facet_trl.eval import load_policy
    from facet_trl.eval.ablation import AblationConfig, ablation_experiment

    assert load_policy(student_run / "checkpoints" / "final.pt").name == student_run.name  # a run's checkpoint: its run
    policies = [load_policy(FACET_ONNX, "FACET"), load_policy(student_run / "checkpoints" / "final.pt", "tiny")]
    table = ablation_experiment(policies, AblationConfig(seconds=2.0, num_envs=2), tmp_path, reference="FACET")
    assert list(table["policy"]) == ["FACET", "tiny"]
    errors = table[["pos_err", "vel_err", "acc_err", "pos_dist_8dt", "acc_dist_closed"]]
    assert (errors > 0).all().all()
    normalised = pd.read_csv(tmp_path / "ablation_normalised.csv")
    assert (normalised[["pos_err", "vel_err", "acc_err"]].iloc[0] == 1.0).all()
    assert not (normalised[["pos_err", "vel_err", "acc_err"]].iloc[1] == 1.0).all()
    assert normalised["success_rate"].tolist() == pytest.approx(table["success_rate"].tolist())  # rates not normalised
    assert "| FACET |" in (tmp_path / "ablation.md").read_text()
    assert (tmp_path / "ablation.png").stat().st_size > 10_000
    assert ((table["survival_rate"] >= table["success_rate"]) & (table["mean_seconds_up"] <= 2.0 + 1e-6)).all()
