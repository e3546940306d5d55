"""The batched legged-robot simulation behind both the TorchRL and the gymnasium interfaces.

:class:`LeggedCore` owns the physics (:class:`~facet_trl.envs.batched_sim.BatchedSim`),
the action pipeline (delay, low-pass, PD targets), the external wrench, the bookkeeping
of contacts and air time, terminations, divergence handling and domain randomisation.
Everything per step is one rollout call plus a fixed number of torch ops over all envs.

Conventions (all tensors have a leading ``[N]`` env dimension):

* quaternions ``w, x, y, z``; ``_w`` world frame, ``_b`` base (trunk) frame;
* base position/velocity are those of the trunk frame (MuJoCo's free joint);
* joints in the robot's policy order (:attr:`RobotCfg.joint_names`);
* the external force ``ext_force`` (world frame) acts at ``ext_force_offset`` (world
  frame, from the trunk's centre of mass); it is applied in every substep as that force
  plus the torque ``offset x force`` at the trunk CoM, and is reported back as
  ``applied_ext_force`` / ``applied_ext_torque``;
* accelerations are finite differences over the control step (0 on the first step);
* contact values come from the last physics substep, contact forces are the mean over
  the control step's substeps (see the note on sensor timing in :mod:`.batched_sim`).
"""

from __future__ import annotations

import logging

import mujoco
import numpy as np
import torch

from facet_trl.envs.batched_sim import BatchedSim
from facet_trl.envs.config import LeggedEnvConfig
from facet_trl.envs.contact import get_contact_preset
from facet_trl.envs.model_builder import build_model
from facet_trl.envs.randomization import EpisodeParams, ModelRandomizer, sample_episode_params
from facet_trl.envs.robots import get_robot
from facet_trl.math import quat_from_yaw, quat_rotate_inverse, yaw_from_quat

log = logging.getLogger(__name__)

GRAVITY_W = (0.0, 0.0, -1.0)


def _as_slice(columns: np.ndarray) -> slice:
    """The sensordata columns as a slice (the model builder orders sensors so that they are contiguous)."""
    start = int(columns[0])
    if not np.array_equal(columns, np.arange(start, start + len(columns))):
        raise RuntimeError(f"sensor columns are not contiguous: {columns.tolist()}")
    return slice(start, start + len(columns))


class LeggedCore:
    """N legged robots on flat ground, stepped together.

    Args:
        cfg: the env configuration (validated).
    """

    def __init__(self, cfg: LeggedEnvConfig):
        self.cfg = cfg
        self.robot = get_robot(cfg.robot)
        self.num_envs = cfg.num_envs
        self.device = torch.device(cfg.device)
        model, self.index = build_model(self.robot, get_contact_preset(cfg.contact))
        self.model = model
        self.substeps = self.robot.sim.substeps
        self.physics_dt = float(model.opt.timestep)
        self.dt = self.physics_dt * self.substeps
        self.sim = BatchedSim(model, self.num_envs, self.substeps, cfg.num_threads)
        self.randomizer: ModelRandomizer | None = None
        if cfg.randomization.per_env_models:
            self.sim.make_private_models()
            self.randomizer = ModelRandomizer(model, self.index, self.robot)
        self.gen = torch.Generator().manual_seed(0)
        self.divergence_count = 0

        n, j, f = self.num_envs, self.robot.num_joints, self.robot.num_feet
        idx = self.index
        self.q0 = torch.tensor(self.robot.default_joint_pos, dtype=torch.float64)
        self.total_mass = float(model.body_subtreemass[idx.trunk_body])
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.body_iquat[idx.trunk_body])
        rot = rot.reshape(3, 3)
        # the trunk's inertia about its CoM, diagonal in the trunk frame (kg m^2)
        self.trunk_inertia = tuple(float(x) for x in np.diag(rot @ np.diag(model.body_inertia[idx.trunk_body]) @ rot.T))
        # contact-body membership of each watched geom: [G, B]
        nb = len(self.robot.contact_bodies)
        self.geom_to_body = torch.zeros(len(idx.watch_geom_sensor), nb, dtype=torch.float32)
        self.geom_to_body[torch.arange(len(idx.watch_geom_sensor)), torch.as_tensor(idx.watch_geom_body)] = 1.0
        self.termination_mask = torch.tensor([b in self.robot.termination_bodies for b in self.robot.contact_bodies])
        # index tensors into the flat state / sensor rows, built once
        self.ix_joint_qpos = torch.as_tensor(idx.joint_qpos, dtype=torch.int64)
        self.ix_joint_dof = torch.as_tensor(idx.joint_dof, dtype=torch.int64)
        # sensor columns read at every substep (foot contacts and forces, watched geoms) and at the last one
        self.n_feet, self.n_watch = len(idx.foot_geoms), len(idx.watch_geom_sensor)
        self.sl_substep = _as_slice(np.concatenate([idx.foot_contact_sensor.ravel(), idx.watch_geom_sensor]))
        self.sl_last = _as_slice(np.concatenate([idx.foot_pos_sensor.ravel(), idx.torque_sensor]))
        self.gravity_w = torch.tensor(GRAVITY_W, dtype=torch.float32)
        self.conjugate = torch.tensor([1.0, -1.0, -1.0, -1.0])

        f64, f32 = {"dtype": torch.float64}, {"dtype": torch.float32}
        # per-env bookkeeping: the action pipeline in float64 like the physics, the rest in float32 like the outputs
        self.step_count = torch.zeros(n, dtype=torch.int64)
        self.first_episode = torch.ones(n, dtype=torch.bool)  # not reset yet: random_initial_episode_length
        self.action_prev = torch.zeros(n, j, **f64)  # raw action of the previous step
        self.action_last = torch.zeros(n, j, **f64)  # raw action of this step
        self.action_filtered = torch.zeros(n, j, **f64)
        self.air_time = torch.zeros(n, f, **f32)
        self.last_air_time = torch.zeros(n, f, **f32)
        self.contact_duration = torch.zeros(n, nb, **f32)
        self.prev_lin_vel_w = torch.zeros(n, 3, **f32)
        self.prev_joint_vel = torch.zeros(n, j, **f32)
        self.params = sample_episode_params(cfg.randomization, self.robot, cfg.action_alpha, len(idx.robot_bodies), n, self.gen)
        self.outputs: dict[str, torch.Tensor] = {}

    # ------------------------------------------------------------------ specs
    def output_shapes(self) -> dict[str, tuple[tuple[int, ...], torch.dtype]]:
        """Per-env shape and dtype of every output key."""
        j, f, b = self.robot.num_joints, self.robot.num_feet, len(self.robot.contact_bodies)
        fl = torch.float32
        return {
            "base_pos_w": ((3,), fl),
            "base_quat_w": ((4,), fl),
            "base_yaw": ((1,), fl),
            "base_height": ((1,), fl),
            "base_lin_vel_w": ((3,), fl),
            "base_lin_vel_b": ((3,), fl),
            "base_ang_vel_w": ((3,), fl),
            "base_ang_vel_b": ((3,), fl),
            "base_lin_acc_w": ((3,), fl),
            "base_lin_acc_b": ((3,), fl),
            "projected_gravity": ((3,), fl),
            "joint_pos": ((j,), fl),
            "joint_vel": ((j,), fl),
            "joint_acc": ((j,), fl),
            "joint_torque": ((j,), fl),
            "feet_contact": ((f,), torch.bool),
            "feet_first_contact": ((f,), torch.bool),
            "feet_contact_force_w": ((f, 3), fl),
            "feet_pos_w": ((f, 3), fl),
            "feet_height": ((f,), fl),
            "feet_air_time": ((f,), fl),
            "feet_last_air_time": ((f,), fl),
            "undesired_contact": ((b,), torch.bool),
            "applied_ext_force": ((3,), fl),
            "applied_ext_torque": ((3,), fl),
            "last_action": ((j,), fl),
            "prev_action": ((j,), fl),
            "filtered_action": ((j,), fl),
            "diverged": ((1,), torch.bool),
        }

    # ------------------------------------------------------------------ snapshot
    _BUFFERS = ("step_count", "first_episode", "action_prev", "action_last", "action_filtered", "air_time",
                "last_air_time", "contact_duration", "prev_lin_vel_w", "prev_joint_vel")

    def snapshot(self) -> dict:
        """Everything that evolves: physics states and warm starts, episode parameters, bookkeeping,
        the last outputs and the generator (what an exact resume of training needs)."""
        return {
            "sim_state": self.sim.state.copy(),
            "sim_warmstart": self.sim.warmstart.copy(),
            "buffers": {name: getattr(self, name).clone() for name in self._BUFFERS},
            "params": {name: getattr(self.params, name).clone() for name in EpisodeParams.__dataclass_fields__},
            "outputs": {k: v.clone() for k, v in self.outputs.items()},
            "divergence_count": self.divergence_count,
            "gen": self.gen.get_state(),
        }

    def restore(self, snap: dict) -> None:
        """Put the core back into the state of :meth:`snapshot` (same robot, config and N)."""
        if snap["sim_state"].shape != self.sim.state.shape:
            raise ValueError(f"snapshot of {snap['sim_state'].shape[0]} worlds cannot restore {self.num_envs}")
        self.sim.state[:] = snap["sim_state"]
        self.sim.warmstart[:] = snap["sim_warmstart"]
        for name, value in snap["buffers"].items():
            getattr(self, name).copy_(value)
        for name, value in snap["params"].items():
            getattr(self.params, name).copy_(value)
        if self.randomizer is not None:
            self.randomizer.apply(self.sim.models, np.arange(self.num_envs), self.params)
        self.outputs = {k: v.clone() for k, v in snap["outputs"].items()}
        self.divergence_count = int(snap["divergence_count"])
        self.gen.set_state(snap["gen"])

    # ------------------------------------------------------------------ reset
    def seed(self, seed: int) -> None:
        self.gen.manual_seed(seed)

    def reset(self, env_ids: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """Start new episodes in ``env_ids`` (all when None); returns the outputs of every env."""
        ids = torch.arange(self.num_envs) if env_ids is None else env_ids.to("cpu", torch.int64)
        if len(ids):
            self._reset_worlds(ids)
        return self._to_device(self.outputs)

    def _reset_worlds(self, ids: torch.Tensor) -> None:
        n = len(ids)
        p = sample_episode_params(
            self.cfg.randomization, self.robot, self.cfg.action_alpha, len(self.index.robot_bodies), n, self.gen
        )
        for name in EpisodeParams.__dataclass_fields__:
            getattr(self.params, name)[ids] = getattr(p, name)
        worlds = ids.numpy()
        if self.randomizer is not None:
            self.randomizer.apply(self.sim.models, worlds, p)

        yaw = (torch.rand(n, generator=self.gen, dtype=torch.float64) * 2.0 - 1.0) * torch.pi
        qpos = torch.as_tensor(self.model.qpos0).repeat(n, 1)
        qpos[:, 2] = self.robot.init_height
        qpos[:, 3:7] = quat_from_yaw(yaw)
        qpos[:, self.ix_joint_qpos] = self.q0 * p.init_joint_pos_scale
        self.sim.set_state(worlds, qpos.numpy(), np.zeros((n, self.model.nv)))

        for buf in (self.action_prev, self.action_last, self.action_filtered, self.air_time, self.last_air_time,
                    self.contact_duration, self.prev_lin_vel_w, self.prev_joint_vel):
            buf[ids] = 0.0
        self.step_count[ids] = 0
        if self.cfg.random_initial_episode_length:
            first = ids[self.first_episode[ids]]
            self.step_count[first] = torch.randint(self.cfg.max_episode_steps, (len(first),), generator=self.gen)
        self.first_episode[ids] = False
        sensors = torch.from_numpy(self.sim.sense(worlds))[:, None]
        state = torch.from_numpy(self.sim.state[worlds]).float()
        out = self._compute_outputs(ids, state, sensors, first=True)
        out["diverged"] = torch.zeros(n, 1, dtype=torch.bool)
        self._write_outputs(ids, out)

    # ------------------------------------------------------------------ step
    def step(
        self, action: torch.Tensor, ext_force: torch.Tensor | None = None, ext_force_offset: torch.Tensor | None = None
    ) -> tuple[dict[str, torch.Tensor], torch.Tensor, torch.Tensor]:
        """Apply ``action`` [N, J] (and the external wrench) for one control step.

        Returns ``(outputs, terminated [N, 1], truncated [N, 1])``. Envs that end are not
        reset here (the caller resets them), except diverged worlds, which are reset at
        once so that no NaN reaches the outputs; they are reported terminated with
        ``diverged`` set.
        """
        n, j = self.num_envs, self.robot.num_joints
        if not self.outputs:
            raise RuntimeError("reset() must be called before step()")
        action = self._check_input("action", action, (n, j))
        force = torch.zeros(n, 3, dtype=torch.float64)
        offset = torch.zeros(n, 3, dtype=torch.float64)
        if ext_force is not None:
            force = self._check_input("ext_force", ext_force, (n, 3))
        if ext_force_offset is not None:
            offset = self._check_input("ext_force_offset", ext_force_offset, (n, 3))
        torque = torch.linalg.cross(offset, force, dim=-1)

        self.action_prev.copy_(self.action_last)
        self.action_last.copy_(action)
        targets = self._pd_targets(action)
        self.sim.ctrl_view()[:] = targets.numpy()
        wrench = self.sim.xfrc_view(self.index.trunk_body)
        wrench[:, :, :3] = force.numpy()[:, None]
        wrench[:, :, 3:] = torque.numpy()[:, None]
        self.sim.step()

        ids = slice(None)  # every env: views and in-place copies, no gathers
        state = torch.from_numpy(self.sim.state).float()
        sensors = torch.from_numpy(self.sim.out_sensor)
        self.step_count += 1
        out = self._compute_outputs(ids, state, sensors, first=False)
        out["applied_ext_force"] = force.float()
        out["applied_ext_torque"] = torque.float()

        qvel = state[:, self.sim.sl_qvel]
        finite = torch.isfinite(state).all(-1)  # sensors are functions of the state
        diverged = ~finite | (qvel.abs().nan_to_num(float("inf")).amax(-1) > self.cfg.max_joint_speed)
        tilt = torch.linalg.vector_norm(out["projected_gravity"][:, :2], dim=-1) >= self.cfg.tilt_termination
        crash = (self.contact_duration[:, self.termination_mask] > self.cfg.contact_termination_time + 1e-9).any(-1)
        terminated = (crash | tilt | diverged)[:, None]
        truncated = (self.step_count >= self.cfg.max_episode_steps)[:, None] & ~terminated
        out["diverged"] = diverged[:, None]
        self._write_outputs(ids, out)
        if diverged.any():
            bad = diverged.nonzero().squeeze(-1)
            self.divergence_count += len(bad)
            log.warning("%d world(s) diverged (ids %s); resetting them", len(bad), bad[:8].tolist())
            self._reset_worlds(bad)
            self.outputs["diverged"][bad] = True  # a copy made by the reset, not yet handed out
        return self._to_device(self.outputs), terminated.to(self.device), truncated.to(self.device)

    def _check_input(self, name: str, value: torch.Tensor, shape: tuple[int, ...]) -> torch.Tensor:
        if tuple(value.shape) != shape:
            raise ValueError(f"{name} must have shape {list(shape)}, got {list(value.shape)}")
        value = value.detach().to("cpu", torch.float64)
        bad = ~torch.isfinite(value).all(-1)
        if bad.any():
            raise ValueError(f"{name} contains NaN or Inf in env(s) {bad.nonzero().squeeze(-1)[:8].tolist()}")
        return value

    def _pd_targets(self, action: torch.Tensor) -> torch.Tensor:
        """Joint targets [N, substeps, J]: delay (substeps), low-pass, scale, default pose, offset."""
        p = self.params
        alpha = p.action_alpha[:, None]
        base = self.q0 + p.joint_offset
        scale = self.robot.action_scale
        targets = torch.empty(self.num_envs, self.substeps, self.robot.num_joints, dtype=torch.float64)
        if self.cfg.action_filter == "step":
            held = self.action_filtered.clone()
            self.action_filtered.add_(alpha * (action - self.action_filtered))
            for k in range(self.substeps):
                use_new = (p.action_delay <= k)[:, None]
                targets[:, k] = base + scale * torch.where(use_new, self.action_filtered, held)
        else:
            for k in range(self.substeps):
                use_new = (p.action_delay <= k)[:, None]
                incoming = torch.where(use_new, action, self.action_prev)
                self.action_filtered.add_(alpha * (incoming - self.action_filtered))
                targets[:, k] = base + scale * self.action_filtered
        return targets

    # ------------------------------------------------------------------ outputs
    def _compute_outputs(
        self, ids: torch.Tensor | slice, state: torch.Tensor, sensors: torch.Tensor, first: bool
    ) -> dict[str, torch.Tensor]:
        """Outputs of worlds ``ids`` from their state [n, nstate] and sensors [n, S, nsensor]."""
        qpos = state[:, self.sim.sl_qpos]
        qvel = state[:, self.sim.sl_qvel]
        pos = qpos[:, :3]  # views of ``state``, a fresh float32 copy of the physics state
        quat = qpos[:, 3:7]
        lin_vel_w = qvel[:, :3]
        ang_vel_b = qvel[:, 3:6]  # free joint: angular velocity in the body frame
        joint_pos = qpos[:, self.ix_joint_qpos]
        joint_vel = qvel[:, self.ix_joint_dof]
        if first:
            lin_acc_w = torch.zeros_like(lin_vel_w)
            joint_acc = torch.zeros_like(joint_vel)
        else:
            lin_acc_w = (lin_vel_w - self.prev_lin_vel_w[ids]) / self.dt
            joint_acc = (joint_vel - self.prev_joint_vel[ids]) / self.dt
        self.prev_lin_vel_w[ids] = lin_vel_w
        self.prev_joint_vel[ids] = joint_vel

        per_substep = sensors[..., self.sl_substep].float()
        foot = per_substep[..., : 4 * self.n_feet].unflatten(-1, (self.n_feet, 4))  # [n, S, F, (found, force)]
        contact = foot[:, -1, :, 0] > 0
        force = foot[..., 1:].mean(1)
        touching = (per_substep[..., 4 * self.n_feet :] > 0).float() @ self.geom_to_body > 0
        last = sensors[:, -1, self.sl_last].float()
        feet_pos = last[:, : 3 * self.n_feet].unflatten(-1, (self.n_feet, 3))

        # contact time: consecutive touching substeps at the end, plus the carried time if touching throughout
        trailing = touching.flip(1).cumprod(1).sum(1)
        substeps = touching.shape[1]
        self.contact_duration[ids] = torch.where(
            trailing == substeps, self.contact_duration[ids] + substeps * self.physics_dt, trailing * self.physics_dt
        )
        air = self.air_time[ids]
        first_contact = contact & (air > 0)
        self.last_air_time[ids] = torch.where(first_contact, air, self.last_air_time[ids])
        self.air_time[ids] = torch.where(contact, torch.zeros_like(air), air + (0.0 if first else self.dt))

        # one batched rotation: three world vectors into the base frame, the angular velocity out of it
        # (rotating by the conjugate quaternion's inverse is rotating by the quaternion)
        quats = torch.stack([quat, quat, quat, quat * self.conjugate], 1)
        vectors = torch.stack([lin_vel_w, lin_acc_w, self.gravity_w.expand_as(pos), ang_vel_b], 1)
        lin_vel_b, lin_acc_b, gravity_b, ang_vel_w = quat_rotate_inverse(quats, vectors).unbind(1)
        return {
            "base_pos_w": pos,
            "base_quat_w": quat,
            "base_yaw": yaw_from_quat(quat)[:, None],
            "base_height": pos[:, 2:3],
            "base_lin_vel_w": lin_vel_w,
            "base_lin_vel_b": lin_vel_b,
            "base_ang_vel_w": ang_vel_w,
            "base_ang_vel_b": ang_vel_b,
            "base_lin_acc_w": lin_acc_w,
            "base_lin_acc_b": lin_acc_b,
            "projected_gravity": gravity_b,
            "joint_pos": joint_pos,
            "joint_vel": joint_vel,
            "joint_acc": joint_acc,
            "joint_torque": last[:, 3 * self.n_feet :],
            "feet_contact": contact,
            "feet_first_contact": first_contact,
            "feet_contact_force_w": force,
            "feet_pos_w": feet_pos,
            "feet_height": feet_pos[..., 2],
            "feet_air_time": self.air_time[ids].clone(),
            "feet_last_air_time": self.last_air_time[ids].clone(),
            "undesired_contact": touching[:, -1],
            "applied_ext_force": torch.zeros_like(pos),
            "applied_ext_torque": torch.zeros_like(pos),
            "last_action": self.action_last[ids].float(),
            "prev_action": self.action_prev[ids].float(),
            "filtered_action": self.action_filtered[ids].float(),
        }

    def _write_outputs(self, ids: torch.Tensor | slice, out: dict[str, torch.Tensor]) -> None:
        """Make ``out`` the outputs of worlds ``ids``. Output tensors handed out are never
        modified afterwards: a full step replaces them, a partial reset writes into copies."""
        if isinstance(ids, slice):
            self.outputs = out
            return
        if not self.outputs:
            self.outputs = {
                k: torch.zeros((self.num_envs, *shape), dtype=dtype) for k, (shape, dtype) in self.output_shapes().items()
            }
        for k, v in out.items():
            value = self.outputs[k].clone()
            value[ids] = v
            self.outputs[k] = value

    def _to_device(self, out: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {k: v.to(self.device) for k, v in out.items()}

    def close(self) -> None:
        self.sim.close()
