"""``ImpedanceCommand``: samples and holds the impedance command u = (x_des, Kp, Kd, m).

Three modes (paper appendix "Command"), per env:

* ``position`` (fixed target position): a world setpoint near the robot, held;
* ``velocity`` (fixed target velocity): the setpoint rides at ``x + (Kd/Kp) v_target``,
  so the spring pulls with ``Kd v_target`` and the reference velocity relaxes to
  ``v_target``; the reference lanes use that spring (``follow``), the observation the
  moving setpoint;
* ``compliant``: the planar setpoint follows the robot and Kp = 0 (a pure mass-damper
  driven by external forces); yaw keeps its spring.

Yaw always has a target heading. ``Kd = c sqrt(Kp)`` (``damping_ratio`` c: paper 2.0,
authors 1.8); the virtual mass comes from a set (paper {1, 2, 4} kg), the yaw inertia is
fixed. Commands are resampled per env after a random number of steps.

Keys under ``prefix`` (``[N, 1, 3]``, coordinates ``x, y, yaw``, read by
``ImpedanceReference``): ``setpoint``, ``vel_target``, ``follow``, ``kp``, ``kd``,
``mass``; plus ``mode`` [N] (0 compliant, 1 velocity, 2 position), ``timer`` and
``step`` [N]. Policy inputs: ``command`` [N, 27] (15 impedance terms + 12 gait-oscillator
terms, the layout of the authors' released policies) and ``command_vel`` [N, 16] (the
velocity baselines' ``[v_b, e_yaw, 0, oscillator]``).

The robot's state is read from ``(prefix, "pos")`` (x, y, yaw; see ``PlanarBaseState``)
and its orientation from ``quat_key`` (full quaternion, as the authors' observation) or,
when ``quat_key`` is None, from the yaw alone.

A fixed command (:class:`FixedCommand`, set with :meth:`ImpedanceCommand.set_fixed`)
replaces sampling for evaluation, the viewer and deployment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs.transforms import Transform

from facet_trl.config import ConfigError, check_range
from facet_trl.math import quat_from_yaw, quat_rotate_inverse, wrap_to_pi
from facet_trl.transforms._state import reset_ids, reset_rows, scatter_state
from facet_trl.transforms.impedance_math import critical_damping

COMPLIANT, VELOCITY, POSITION = 0, 1, 2
MODES = {"compliant": COMPLIANT, "velocity": VELOCITY, "position": POSITION}


@dataclass
class ImpedanceCommandConfig:
    """Sampling of impedance commands (defaults: the paper, then the authors' Go2 code).

    Attributes:
        mode_probs: probabilities of (position, velocity, compliant) at each resample.
        kp_range: linear stiffness Kp (N/m).
        kp_yaw_range: yaw stiffness (N m/rad); None uses the linear Kp.
        damping_ratio: c in Kd = c sqrt(Kp).
        masses: virtual masses (kg), drawn uniformly.
        yaw_inertia: virtual yaw inertia (kg m^2); the authors use the base's Izz + 1.2.
        position_offset: |offset| of a new position setpoint along x and y (random signs), m.
        velocity_range: target speed, m/s.
        velocity_direction: where a velocity-mode target points: ``world_x`` (the authors'
            FACET sampling: the robot may face any way, so it has to walk sideways or
            backwards too) or ``target_yaw`` (along the command's new target heading: the
            robot turns to it and walks forward; the velocity baselines).
        yaw_offset: new target yaw relative to the current heading, rad.
        resample_steps: steps (inclusive range) a command is held before the next draw.
        max_setpoint_distance: the observed setpoint offset is clipped to this norm (m).
        oscillator_omega: gait-oscillator frequency (rad/s).
        oscillator_phase: initial phases of the feet (FL, FR, RL, RR).
    """

    mode_probs: tuple[float, float, float] = (0.4, 0.5, 0.1)
    kp_range: tuple[float, float] = (4.0, 32.0)
    kp_yaw_range: tuple[float, float] | None = (4.0, 24.0)
    damping_ratio: float = 2.0
    masses: tuple[float, ...] = (1.0, 2.0, 4.0)
    yaw_inertia: float = 1.3
    position_offset: tuple[float, float] = (0.6, 1.2)
    velocity_range: tuple[float, float] = (0.4, 1.5)
    velocity_direction: Literal["world_x", "target_yaw"] = "world_x"
    yaw_offset: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    resample_steps: tuple[int, int] = (100, 200)
    max_setpoint_distance: float = 2.0
    oscillator_omega: float = 4 * math.pi
    oscillator_phase: tuple[float, float, float, float] = (math.pi, 0.0, 0.0, math.pi)

    def __post_init__(self) -> None:
        if any(p < 0 for p in self.mode_probs) or sum(self.mode_probs) <= 0:
            raise ConfigError(f"command.mode_probs must be non-negative with a positive sum, got {self.mode_probs}")
        check_range("command.kp_range", self.kp_range, 0.0)
        if self.kp_yaw_range is not None:
            check_range("command.kp_yaw_range", self.kp_yaw_range, 0.0)
        check_range("command.position_offset", self.position_offset, 0.0)
        check_range("command.velocity_range", self.velocity_range)
        check_range("command.yaw_offset", self.yaw_offset, -math.pi, math.pi)
        check_range("command.resample_steps", self.resample_steps, 1)
        if not self.masses or min(self.masses) <= 0:
            raise ConfigError(f"command.masses must be positive, got {self.masses}")
        if self.yaw_inertia <= 0 or self.damping_ratio < 0:
            raise ConfigError("command.yaw_inertia must be positive and damping_ratio non-negative")


@dataclass(frozen=True)
class FixedCommand:
    """A command held for every env, expressed in each robot's heading frame when applied.

    Attributes:
        mode: ``position``, ``velocity`` or ``compliant``.
        kp / kp_yaw: stiffness (``kp_yaw`` None: same as ``kp``).
        mass: virtual mass.
        velocity: target velocity (forward, left) in the robot's heading frame (velocity mode).
        offset: setpoint offset (forward, left) from the robot (position mode).
        yaw_offset: target yaw relative to the heading when applied.
    """

    mode: str = "velocity"
    kp: float = 16.0
    kp_yaw: float | None = None
    mass: float = 1.0
    velocity: tuple[float, float] = (1.0, 0.0)
    offset: tuple[float, float] = (0.0, 0.0)
    yaw_offset: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError(f"unknown command mode {self.mode!r} (known: {', '.join(MODES)})")
        if self.mass <= 0 or self.kp < 0:
            raise ConfigError("FixedCommand needs mass > 0 and kp >= 0")
        if self.mode == "velocity" and self.kp <= 0:
            raise ConfigError("velocity mode needs kp > 0 (the setpoint rides at x + (Kd/Kp) v)")


def oscillator_features(step: torch.Tensor, dt: float, omega: float, phase0: torch.Tensor) -> torch.Tensor:
    """``[sin phi (4), cos phi (4), omega (4)]`` with ``phi = omega t + phase0``; step [N] -> [N, 12]."""
    phi = omega * dt * step.to(phase0.dtype).unsqueeze(-1) + phase0.to(step.device)
    return torch.cat([torch.sin(phi), torch.cos(phi), torch.full_like(phi, omega)], -1)


class ImpedanceCommand(Transform):
    """Impedance command sampling and the policy's command inputs (see module docstring).

    Args:
        cfg: sampling configuration.
        dt: control period (s), for the oscillator.
        quat_key: orientation key of the robot (None: yaw-only frame).
        prefix: key prefix shared with ``ImpedanceReference``.
        seed: seed of the transform's generator.
    """

    def __init__(
        self, cfg: ImpedanceCommandConfig | None = None, dt: float = 0.02, quat_key: str | None = "base_quat_w",
        prefix: str = "impedance", seed: int = 0,
    ):
        self.cfg = cfg or ImpedanceCommandConfig()
        self.dt = dt
        self.quat_key = quat_key
        self.prefix = prefix
        self.fixed: FixedCommand | None = None
        self._pending_fixed = False
        self.state_names = ("setpoint", "vel_target", "follow", "kp", "kd", "mass", "mode", "timer", "step")
        in_keys = [(prefix, "pos")] + ([quat_key] if quat_key else [])
        super().__init__(in_keys=in_keys, out_keys=[(prefix, k) for k in self.state_names] + ["command", "command_vel"])
        self.generator = torch.Generator().manual_seed(seed)
        # sampling tables stay on the CPU with the generator (not buffers: they must not follow .to(device))
        self.phase0 = torch.tensor(self.cfg.oscillator_phase, dtype=torch.float32)
        self.mode_probs = torch.tensor(self.cfg.mode_probs, dtype=torch.float32)
        self.masses = torch.tensor(self.cfg.masses, dtype=torch.float32)

    def key(self, name: str) -> tuple[str, str]:
        return (self.prefix, name)

    def seed(self, seed: int) -> None:
        self.generator.manual_seed(seed)

    def set_fixed(self, command: FixedCommand | None) -> None:
        """Hold ``command`` in every env from the next step on (None: sample again from the next reset)."""
        self.fixed = command
        self._pending_fixed = command is not None

    # ------------------------------------------------------------------ sampling
    def _uniform(self, lo: float, hi: float, shape: tuple[int, ...]) -> torch.Tensor:
        return lo + (hi - lo) * torch.rand(shape, generator=self.generator)

    def _sample(self, pos: torch.Tensor, mode: int | None = None) -> dict[str, torch.Tensor]:
        """A fresh random command for every env given the robot state ``pos`` [N, 1, 3] (``mode``: force one).

        Sampling runs on the CPU generator; the result moves to ``pos``'s device.
        """
        device, pos = pos.device, pos.cpu()
        cfg, n = self.cfg, pos.shape[0]
        mode_index = torch.multinomial(self.mode_probs, n, replacement=True, generator=self.generator)
        modes = torch.tensor([POSITION, VELOCITY, COMPLIANT])[mode_index]
        mode = modes if mode is None else torch.full_like(modes, mode)
        kp_lin = self._uniform(*cfg.kp_range, (n,))
        kp_yaw = self._uniform(*cfg.kp_yaw_range, (n,)) if cfg.kp_yaw_range is not None else kp_lin.clone()
        mass = self.masses[torch.randint(len(self.masses), (n,), generator=self.generator)]
        sign = torch.where(torch.rand((n, 2), generator=self.generator) < 0.5, -1.0, 1.0)
        offset = sign * self._uniform(*cfg.position_offset, (n, 2))
        speed = self._uniform(*cfg.velocity_range, (n,))
        yaw_target = wrap_to_pi(pos[:, 0, 2] + self._uniform(*cfg.yaw_offset, (n,)))
        timer = torch.randint(cfg.resample_steps[0], cfg.resample_steps[1] + 1, (n,), generator=self.generator)
        if cfg.velocity_direction == "target_yaw":
            velocity = speed.unsqueeze(-1) * torch.stack([torch.cos(yaw_target), torch.sin(yaw_target)], -1)
        else:
            velocity = torch.stack([speed, torch.zeros_like(speed)], -1)
        return self._assemble(pos, mode, kp_lin, kp_yaw, mass, offset, velocity, yaw_target, timer, device)

    def _from_fixed(self, pos: torch.Tensor) -> dict[str, torch.Tensor]:
        device, pos = pos.device, pos.cpu()
        f, n = self.fixed, pos.shape[0]
        yaw = pos[:, 0, 2]
        heading = torch.stack([torch.cos(yaw), torch.sin(yaw)], -1)
        left = torch.stack([-torch.sin(yaw), torch.cos(yaw)], -1)

        def in_world(v: tuple[float, float]) -> torch.Tensor:
            return v[0] * heading + v[1] * left

        full = torch.full((n,), 1.0)
        return self._assemble(
            pos, torch.full((n,), MODES[f.mode]), f.kp * full, (f.kp if f.kp_yaw is None else f.kp_yaw) * full,
            f.mass * full, in_world(f.offset), in_world(f.velocity), wrap_to_pi(yaw + f.yaw_offset),
            torch.full((n,), torch.iinfo(torch.int64).max // 2), device,
        )

    def _assemble(
        self, pos, mode, kp_lin, kp_yaw, mass, offset, velocity, yaw_target, timer, device
    ) -> dict[str, torch.Tensor]:
        cfg = self.cfg
        compliant = mode == COMPLIANT
        kd_lin = critical_damping(kp_lin, cfg.damping_ratio)
        kp_lin = torch.where(compliant, 0.0, kp_lin)
        kd_yaw = critical_damping(kp_yaw, cfg.damping_ratio)
        is_vel = (mode == VELOCITY).unsqueeze(-1)
        setpoint_xy = pos[:, 0, :2] + torch.where((mode == POSITION).unsqueeze(-1), offset, 0.0)
        vel_xy = torch.where(is_vel, velocity, 0.0)
        zeros = torch.zeros_like(kp_lin)
        out = {
            "setpoint": torch.cat([setpoint_xy, yaw_target.unsqueeze(-1)], -1),
            "vel_target": torch.cat([vel_xy, zeros.unsqueeze(-1)], -1),
            "follow": torch.cat([is_vel.expand(-1, 2), torch.zeros_like(is_vel)], -1),
            "kp": torch.stack([kp_lin, kp_lin, kp_yaw], -1),
            "kd": torch.stack([kd_lin, kd_lin, kd_yaw], -1),
            "mass": torch.stack([mass, mass, torch.full_like(mass, cfg.yaw_inertia)], -1),
        }
        out = {k: v.unsqueeze(-2).to(device) for k, v in out.items()}
        out["mode"] = mode.to(device, torch.int64)
        out["timer"] = timer.to(device, torch.int64)
        return out

    # ------------------------------------------------------------------ observations
    def _track_robot(self, state: dict[str, torch.Tensor], pos: torch.Tensor) -> None:
        """Velocity mode: setpoint at x + (Kd/Kp) v; compliant mode: setpoint at the robot (xy)."""
        mode = state["mode"].reshape(-1, 1, 1)
        kp, kd = state["kp"][..., :2], state["kd"][..., :2]
        riding = pos[..., :2] + kd / kp.clamp_min(1e-6) * state["vel_target"][..., :2]
        xy = torch.where(mode == VELOCITY, riding, torch.where(mode == COMPLIANT, pos[..., :2], state["setpoint"][..., :2]))
        state["setpoint"] = torch.cat([xy, state["setpoint"][..., 2:]], -1)

    def _observations(self, td: TensorDictBase, state: dict[str, torch.Tensor], pos: torch.Tensor) -> None:
        cfg = self.cfg
        quat = td.get(self.quat_key) if self.quat_key is not None else quat_from_yaw(pos[:, 0, 2])
        delta = state["setpoint"][:, 0, :2] - pos[:, 0, :2]
        delta = torch.cat([delta, torch.zeros_like(delta[:, :1])], -1)
        s = quat_rotate_inverse(quat, delta)[:, :2]
        norm = torch.linalg.vector_norm(s, dim=-1, keepdim=True).clamp_min(1e-9)
        s = s * torch.clamp(cfg.max_setpoint_distance / norm, max=1.0)
        e_yaw = wrap_to_pi(state["setpoint"][:, 0, 2:] - pos[:, 0, 2:])
        kp, kd, m = state["kp"][:, 0], state["kd"][:, 0], state["mass"][:, 0, :1]
        kp_lin, kd_lin, kp_yaw = kp[:, :1], kd[:, :1], kp[:, 2:]
        osc = oscillator_features(state["step"], self.dt, cfg.oscillator_omega, self.phase0)
        impedance = torch.cat(
            [s, e_yaw, kp_lin * s, kd_lin.expand(-1, 3), kp_yaw * e_yaw, m, kp_lin * s / m, (kd_lin / m).expand(-1, 3)], -1
        )
        vel = torch.cat([state["vel_target"][:, 0, :2], torch.zeros_like(e_yaw)], -1)
        vel_b = quat_rotate_inverse(quat, vel)[:, :2]
        td.set("command", torch.cat([impedance, osc], -1))
        td.set("command_vel", torch.cat([vel_b, e_yaw, torch.zeros_like(e_yaw), osc], -1))

    def _write(self, td: TensorDictBase, state: dict[str, torch.Tensor], pos: torch.Tensor) -> TensorDictBase:
        self._track_robot(state, pos)
        for name, value in state.items():
            td.set(self.key(name), value)
        self._observations(td, state, pos)
        return td

    # ------------------------------------------------------------------ hooks
    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        ids = reset_ids(tensordict, tensordict_reset.batch_size, tensordict_reset.device)
        rows = reset_rows(tensordict_reset, self.in_keys, ids)  # only the reset envs are computed
        pos = rows.get(self.key("pos"))
        # episodes start in position mode, as the authors' training
        fresh = self._from_fixed(pos) if self.fixed is not None else self._sample(pos, mode=POSITION)
        fresh["step"] = torch.zeros(len(ids), dtype=torch.int64, device=pos.device)
        self._write(rows, fresh, pos)
        for key in [self.key(name) for name in self.state_names] + ["command", "command_vel"]:
            scatter_state(tensordict, tensordict_reset, key, ids, rows.get(key))
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        pos = next_tensordict.get(self.key("pos"))
        state = {name: tensordict.get(self.key(name)) for name in self.state_names}
        state["step"] = state["step"] + 1
        state["timer"] = state["timer"] - 1
        if self._pending_fixed:
            state.update(self._from_fixed(pos))
            self._pending_fixed = False
        expired = (state["timer"] <= 0).nonzero().squeeze(-1)
        if self.fixed is None and len(expired):
            for name, value in self._sample(pos[expired]).items():
                state[name] = state[name].clone()
                state[name][expired] = value
        return self._write(next_tensordict, state, pos)

    # ------------------------------------------------------------------ specs
    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        batch, device = observation_spec.shape, observation_spec.device
        for name in ("setpoint", "vel_target", "kp", "kd", "mass"):
            observation_spec[self.key(name)] = Unbounded(shape=(*batch, 1, 3), dtype=torch.float32, device=device)
        observation_spec[self.key("follow")] = Unbounded(shape=(*batch, 1, 3), dtype=torch.bool, device=device)
        for name in ("mode", "timer", "step"):
            observation_spec[self.key(name)] = Unbounded(shape=batch, dtype=torch.int64, device=device)
        observation_spec["command"] = Unbounded(shape=(*batch, 27), dtype=torch.float32, device=device)
        observation_spec["command_vel"] = Unbounded(shape=(*batch, 16), dtype=torch.float32, device=device)
        return observation_spec
