"""``ImpedanceReference``: the virtual mass-spring-damper, integrated from several start times.

Temporal smoothing (paper §4.2): the target at time t for start offset d is the
reference integrated for d control steps from the *robot's* state at t - d·Δt. All
offsets share one ring of T = max(d) integrator lanes: lane k was restarted from the
robot state k steps ago. Every step integrates all lanes at once, reads the targets,
then shifts the ring and restarts lane 0 from the current robot state: a fixed number
of torch ops per step, whatever the offsets, with no loop over envs or offsets.
Offset 0 means the episode start (open loop): a separate lane that is never restarted.

Presets: ``smoothed`` (8, 16, 32; the paper), ``open_loop`` (0,), ``closed_loop`` (1,).

Keys (``prefix`` = ``impedance`` by default), all ``[N, B, D]`` with B reference bodies
(1 for a legged base; an arm's end-effector would be a second) and D coordinates
(``x, y, yaw`` for a base):

* reads the robot state ``pos``, ``vel`` and the applied generalised external force
  ``force`` from the step's output, and the command ``setpoint``, ``vel_target``,
  ``follow``, ``kp``, ``kd``, ``mass`` (written by ``ImpedanceCommand``) in effect
  during the step;
* writes ``ref_pos`` / ``ref_vel`` ``[N, K, B, D]`` (one per offset, in the order given),
  ``ref_acc`` ``[N, B, D]`` (the one-step, closed-loop lane's acceleration: the target of
  the acceleration-tracking variant), and its state ``lanes_pos`` / ``lanes_vel``
  ``[N, B, D, T]`` (lane index last, so the per-env command broadcasts along contiguous
  memory; and ``open_pos`` / ``open_vel`` with offset 0), all declared in the observation
  spec and reset per env.

The targets produced at step t+1 are those the rewards of that step compare with the
robot state at t+1 (the authors' order: rewards see the targets for the current time).
Angular targets are continuous (not wrapped to ±pi): compare them through wrapped differences.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs.transforms import Transform

from facet_trl.config import ConfigError
from facet_trl.transforms._state import reset_ids, scatter_state
from facet_trl.transforms.impedance_math import log_saturate, reference_advance, reference_step

START_TIME_PRESETS: dict[str, tuple[int, ...]] = {
    "smoothed": (8, 16, 32),
    "open_loop": (0,),
    "closed_loop": (1,),
}

COMMAND_KEYS = ("setpoint", "vel_target", "follow", "kp", "kd", "mass")


class ImpedanceReference(Transform):
    """Reference targets of the impedance model for a set of start times (see module docstring).

    Args:
        start_offsets: control-step offsets d of the start times t - d·Δt (0: the
            episode start), or a preset name (``smoothed``, ``open_loop``, ``closed_loop``).
        dt: control period (s).
        angular: per coordinate, whether it is an angle (errors wrapped); default ``x, y, yaw``.
        num_bodies: reference bodies B.
        substeps: semi-implicit Euler steps per control step. The default 4 integrates at
            the physics rate (as the authors' B1Z1 reference); one step per control step
            (their Go2 code) errs by up to 3.6 cm against the closed-form spring-mass over
            2 s with Kp 4-32, m 1-4 (``tests/test_impedance_reference.py``), 4 steps by 0.9 cm.
        max_speed: optional clamp of the reference's linear speed (authors: 2.4 m/s). Off by default.
        force_saturation: optional log-saturation scale of the external force (authors: 120 N). Off by default.
        prefix: key prefix of every key read and written.
        out_prefix: where the targets and lanes go, if not under ``prefix`` (a second reference
            with other start times beside the training one, e.g. for evaluation metrics).
    """

    def __init__(
        self,
        start_offsets: Sequence[int] | str = "smoothed",
        dt: float = 0.02,
        angular: Sequence[bool] = (False, False, True),
        num_bodies: int = 1,
        substeps: int = 4,
        max_speed: float | None = None,
        force_saturation: float | None = None,
        prefix: str = "impedance",
        out_prefix: str | None = None,
    ):
        if isinstance(start_offsets, str):
            if start_offsets not in START_TIME_PRESETS:
                raise ConfigError(f"unknown start-time preset {start_offsets!r} (known: {', '.join(START_TIME_PRESETS)})")
            start_offsets = START_TIME_PRESETS[start_offsets]
        offsets = tuple(int(d) for d in start_offsets)
        if not offsets or any(d < 0 for d in offsets):
            raise ConfigError(f"start_offsets must be non-negative integers, got {start_offsets}")
        if dt <= 0 or substeps < 1:
            raise ConfigError(f"dt must be positive and substeps >= 1, got dt={dt}, substeps={substeps}")
        self.substeps = substeps
        self.prefix = prefix
        self.out_prefix = prefix if out_prefix is None else out_prefix
        self.offsets = offsets
        self.dt = dt
        self.num_bodies = num_bodies
        self.dims = len(angular)
        self.max_speed = max_speed
        self.force_saturation = force_saturation
        self.ring = max(offsets)
        self.open_loop = 0 in offsets
        in_keys = [(prefix, k) for k in ("pos", "vel", "force", *COMMAND_KEYS)]
        out_keys = [(self.out_prefix, k) for k in ("ref_pos", "ref_vel", "ref_acc", "lanes_pos", "lanes_vel")]
        if self.open_loop:
            out_keys += [(self.out_prefix, "open_pos"), (self.out_prefix, "open_vel")]
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.angular = torch.tensor(angular, dtype=torch.bool)
        # lane index of each offset's target after integration (offset d: lane d - 1); -1 = open loop
        self.target_lane = torch.tensor([d - 1 for d in offsets], dtype=torch.int64)

    def key(self, name: str) -> tuple[str, str]:
        return (self.out_prefix, name)

    def in_key(self, name: str) -> tuple[str, str]:
        return (self.prefix, name)

    # ------------------------------------------------------------------ specs
    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        batch = observation_spec.shape
        device = observation_spec.device
        b, d, k = self.num_bodies, self.dims, len(self.offsets)
        shapes = {
            "ref_pos": (k, b, d),
            "ref_vel": (k, b, d),
            "ref_acc": (b, d),
            "lanes_pos": (b, d, max(self.ring, 1)),
            "lanes_vel": (b, d, max(self.ring, 1)),
        }
        if self.open_loop:
            shapes.update(open_pos=(b, d), open_vel=(b, d))
        for name, shape in shapes.items():
            observation_spec[self.key(name)] = Unbounded(shape=(*batch, *shape), dtype=torch.float32, device=device)
        return observation_spec

    # ------------------------------------------------------------------ reset
    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        ids = reset_ids(tensordict, tensordict_reset.batch_size, tensordict_reset.device)
        pos = tensordict_reset.get(self.in_key("pos"))[ids]
        vel = tensordict_reset.get(self.in_key("vel"))[ids]
        lanes = max(self.ring, 1)
        fresh = {
            "lanes_pos": pos.unsqueeze(-1).expand(*pos.shape, lanes),
            "lanes_vel": vel.unsqueeze(-1).expand(*vel.shape, lanes),
            "ref_pos": pos.unsqueeze(-3).expand(*pos.shape[:-2], len(self.offsets), *pos.shape[-2:]),
            "ref_vel": vel.unsqueeze(-3).expand(*vel.shape[:-2], len(self.offsets), *vel.shape[-2:]),
            "ref_acc": torch.zeros_like(pos),
        }
        if self.open_loop:
            fresh.update(open_pos=pos, open_vel=vel)
        for name, value in fresh.items():
            scatter_state(tensordict, tensordict_reset, self.key(name), ids, value)
        return tensordict_reset

    # ------------------------------------------------------------------ step
    def _command(self, tensordict: TensorDictBase) -> dict[str, torch.Tensor]:
        try:
            return {k: tensordict.get(self.in_key(k)) for k in COMMAND_KEYS}
        except KeyError as err:
            raise KeyError(f"ImpedanceReference needs the impedance command keys {COMMAND_KEYS} under "
                           f"{self.prefix!r} (append ImpedanceCommand before it): {err}") from None

    def _integrate(self, pos, vel, cmd, force, lanes: bool):
        """``substeps`` reference steps over one control period; the acceleration is the first one's.

        With ``lanes`` the state is ``[N, B, D, T]`` (lane index last, so the per-env command
        broadcasts along contiguous memory) and the command/force are ``[N, B, D, 1]``.
        """
        if self.max_speed is None:  # linear: all substeps as one map
            return reference_advance(
                pos, vel, cmd["setpoint"], cmd["vel_target"], cmd["follow"], cmd["kp"], cmd["kd"], cmd["mass"], force,
                self.dt, self.substeps, self.angular[:, None] if lanes else self.angular,
            )
        if lanes:  # the speed clamp works on the coordinate dimension: put it last, contiguous (a norm over
            # a strided last dimension is ~30x slower on CPU; the result is bit-identical)
            def last(x: torch.Tensor) -> torch.Tensor:
                return x.movedim(-1, -3).contiguous()

            pos, vel, acc = self._integrate(
                last(pos), last(vel), {k: last(v) for k, v in cmd.items()}, last(force), lanes=False,
            )
            return pos.movedim(-3, -1), vel.movedim(-3, -1), acc.movedim(-3, -1)
        first_acc = None
        for _ in range(self.substeps):
            pos, vel, acc = reference_step(
                pos, vel, cmd["setpoint"], cmd["vel_target"], cmd["follow"], cmd["kp"], cmd["kd"], cmd["mass"], force,
                self.dt / self.substeps, self.angular, self.max_speed,
            )
            first_acc = acc if first_acc is None else first_acc
        return pos, vel, first_acc

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        cmd = self._command(tensordict)
        force = next_tensordict.get(self.in_key("force"))
        if self.angular.device != force.device:
            self.angular, self.target_lane = self.angular.to(force.device), self.target_lane.to(force.device)
        if self.force_saturation is not None:
            linear = ~self.angular
            saturated = log_saturate(torch.where(linear, force, 0.0), self.force_saturation)
            force = torch.where(linear, saturated, force)
        lane_cmd = {k: v.unsqueeze(-1) for k, v in cmd.items()}  # broadcast over lanes
        pos, vel, acc = self._integrate(
            tensordict.get(self.key("lanes_pos")), tensordict.get(self.key("lanes_vel")), lane_cmd, force.unsqueeze(-1),
            lanes=True,
        )
        index = self.target_lane.clamp_min(0)
        ref_pos, ref_vel = pos.index_select(-1, index).movedim(-1, -3), vel.index_select(-1, index).movedim(-1, -3)
        if self.open_loop:
            open_pos, open_vel, _ = self._integrate(
                tensordict.get(self.key("open_pos")), tensordict.get(self.key("open_vel")), cmd, force, lanes=False
            )
            is_open = (self.target_lane < 0).reshape(-1, 1, 1)
            ref_pos = torch.where(is_open, open_pos.unsqueeze(-3), ref_pos)
            ref_vel = torch.where(is_open, open_vel.unsqueeze(-3), ref_vel)
            next_tensordict.set(self.key("open_pos"), open_pos)
            next_tensordict.set(self.key("open_vel"), open_vel)
        robot_pos = next_tensordict.get(self.in_key("pos")).unsqueeze(-1)
        robot_vel = next_tensordict.get(self.in_key("vel")).unsqueeze(-1)
        # shift the ring: lane k+1 <- lane k, lane 0 <- the robot now
        next_tensordict.set(self.key("lanes_pos"), torch.cat([robot_pos, pos[..., :-1]], dim=-1))
        next_tensordict.set(self.key("lanes_vel"), torch.cat([robot_vel, vel[..., :-1]], dim=-1))
        next_tensordict.set(self.key("ref_pos"), ref_pos.contiguous())
        next_tensordict.set(self.key("ref_vel"), ref_vel.contiguous())
        next_tensordict.set(self.key("ref_acc"), acc[..., 0])
        return next_tensordict
