"""``ObservationGroups``: the policy (student), privileged (teacher/critic) and external-force groups.

Groups are flat ``[N, d]`` tensors built from named terms (:data:`HISTORY_TERMS` and
:data:`INSTANT_TERMS`), so their contents are configurable. Defaults follow the FACET
authors' Go2 layout, which the released policies expect:

* ``policy`` (117 for Go2): 3-step histories, newest first, of projected gravity (noise
  0.05, renormalised), joint positions (noise 0.05), joint velocities (noise 0.2),
  step-major; then the last 3 smoothed actions joint-major (index ``j * 3 + i``);
* ``priv``: base linear velocity and acceleration (base frame), angular velocity, feet
  contacts, joint torques and the impedance reference targets in the base frame;
* ``ext``: the external force on the base in the base frame ÷ ``ext_force_scale`` and its
  torque ÷ ``ext_torque_scale`` (``make_facet_env``: the robot's weight m g and the
  trunk's inertia diagonal, as the authors).

The history term ``accel`` (in no default group) is the base's linear acceleration in the base
frame, the finite difference of its velocity over the last control step (noise 1.0 m/s²): what a
robot's IMU gives as its accelerometer's specific force plus gravity in the base frame, averaged
over the control period. A student's estimator can read it (``docs/results/go2/student_accel``).
The history term ``torque`` (in no default group either) is the joint torques the actuators applied
at the last physics substep (noise 0.5 N·m): what a Go2's motors report as their estimated torque
(``docs/results/go2/student_act1_torque``).

Noise is Gaussian, clipped at ±3σ, drawn from the transform's generator (``term_noise`` sets a
term's σ in place of its default); histories live
in the tensordict under ``("history", term)`` ``[N, H, d]`` and are refilled with the
current value at reset.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs.transforms import Transform

from facet_trl.config import ConfigError
from facet_trl.math import quat_rotate_inverse, wrap_to_pi
from facet_trl.transforms._state import reset_ids, reset_rows, scatter_state

IMP = "impedance"


@dataclass(frozen=True)
class HistoryTerm:
    key: str
    noise: float = 0.0
    unit: bool = False  # renormalise after noise
    joint_major: bool = False  # flatten as [d, H] instead of [H, d]


HISTORY_TERMS: dict[str, HistoryTerm] = {
    "gravity": HistoryTerm("projected_gravity", 0.05, unit=True),
    "joint_pos": HistoryTerm("joint_pos", 0.05),
    "joint_vel": HistoryTerm("joint_vel", 0.2),
    "actions": HistoryTerm("filtered_action", joint_major=True),
    "accel": HistoryTerm("base_lin_acc_b", 1.0),
    "torque": HistoryTerm("joint_torque", 0.5),
}


REFERENCE_KEYS = ("base_quat_w", (IMP, "ref_pos"), (IMP, "ref_vel"), (IMP, "pos"))


def reference_targets(td: TensorDictBase) -> torch.Tensor:
    """Hidden command: per target, position and velocity in the base frame, yaw rate, yaw error
    (from :data:`REFERENCE_KEYS`)."""
    quat = td.get("base_quat_w")
    ref_pos, ref_vel = td.get((IMP, "ref_pos"))[..., 0, :], td.get((IMP, "ref_vel"))[..., 0, :]  # [N, K, 3]
    pos = td.get((IMP, "pos"))[..., 0, :]
    zeros = torch.zeros_like(ref_pos[..., :1])
    dpos = torch.cat([ref_pos[..., :2] - pos[..., None, :2], zeros], -1)
    vel = torch.cat([ref_vel[..., :2], zeros], -1)
    rotated = quat_rotate_inverse(quat.unsqueeze(-2), torch.cat([dpos, vel], -2))  # [N, 2K, 3]
    return torch.cat([rotated.flatten(-2), ref_vel[..., 2], wrap_to_pi(ref_pos[..., 2] - pos[..., None, 2])], -1)


LAG_KEYS = (*REFERENCE_KEYS, (IMP, "vel"))


def reference_lag(td: TensorDictBase) -> torch.Tensor:
    """The reference targets' lead over the robot: :func:`reference_targets` with the robot's velocity (base frame)
    and yaw rate taken off each target's (from :data:`LAG_KEYS`)."""
    k = td.get((IMP, "ref_pos")).shape[-3]  # [N, K, 1, 3]
    vel = td.get((IMP, "vel"))[..., 0, :]  # the robot's x, y velocity and yaw rate (world)
    vel_b = quat_rotate_inverse(td.get("base_quat_w"), torch.cat([vel[..., :2], torch.zeros_like(vel[..., :1])], -1))
    yaw_rate = vel[..., 2:]
    robot = torch.cat([torch.zeros_like(vel_b)] * k + [vel_b] * k + [yaw_rate] * k + [torch.zeros_like(yaw_rate)] * k, -1)
    return reference_targets(td) - robot


def _ext_wrench(td: TensorDictBase, cfg: ObservationConfig) -> torch.Tensor:
    quat = td.get("base_quat_w")
    wrench = torch.stack([td.get("applied_ext_force"), td.get("applied_ext_torque")], -2)
    scale = torch.tensor([[cfg.ext_force_scale] * 3, list(cfg.ext_torque_scale)], device=quat.device)
    return (quat_rotate_inverse(quat.unsqueeze(-2), wrench) / scale).flatten(-2)


def _key(key: str) -> Callable[[TensorDictBase, ObservationConfig], torch.Tensor]:
    return lambda td, cfg: td.get(key).to(torch.float32)


INSTANT_TERMS: dict[str, tuple[Callable[[TensorDictBase, ObservationConfig], torch.Tensor], tuple]] = {
    "base_lin_vel_b": (_key("base_lin_vel_b"), ("base_lin_vel_b",)),
    "base_lin_acc_b": (_key("base_lin_acc_b"), ("base_lin_acc_b",)),
    "base_ang_vel_b": (_key("base_ang_vel_b"), ("base_ang_vel_b",)),
    "feet_contact": (_key("feet_contact"), ("feet_contact",)),
    "joint_torque": (_key("joint_torque"), ("joint_torque",)),
    "reference_targets": (lambda td, cfg: reference_targets(td), REFERENCE_KEYS),
    "ext_wrench": (_ext_wrench, ("base_quat_w", "applied_ext_force", "applied_ext_torque")),
}


@dataclass
class ObservationConfig:
    """Contents of each group (term names) and the history length of history terms."""

    groups: dict[str, list[str]] = field(default_factory=lambda: {
        "policy": ["gravity", "joint_pos", "joint_vel", "actions"],
        "priv": ["base_lin_vel_b", "base_lin_acc_b", "base_ang_vel_b", "feet_contact", "joint_torque", "reference_targets"],
        "ext": ["ext_wrench"],
    })
    history: int = 3
    noise: bool = True
    term_noise: dict[str, float] = field(default_factory=dict)  # history term -> noise σ, in place of its default
    ext_force_scale: float = 1.0  # the ext group's force is divided by this (make_facet_env: the robot's m g)
    ext_torque_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)  # ... its torque by this (the trunk's inertia)

    def __post_init__(self) -> None:
        for group, names in self.groups.items():
            for name in names:
                if name not in HISTORY_TERMS and name not in INSTANT_TERMS:
                    raise ConfigError(f"observation group {group!r}: unknown term {name!r} "
                                      f"(known: {', '.join(sorted([*HISTORY_TERMS, *INSTANT_TERMS]))})")
        for name, sigma in self.term_noise.items():
            if name not in HISTORY_TERMS or not sigma >= 0:
                raise ConfigError(f"observations.term_noise: {name!r}: {sigma} must be a history term's noise σ >= 0 "
                                  f"(history terms: {', '.join(sorted(HISTORY_TERMS))})")
        if self.history < 1:
            raise ConfigError(f"observations.history must be >= 1, got {self.history}")

    def simulator_only(self) -> list[str]:
        """Groups holding an instant term: true simulator state, which a robot does not observe as such."""
        return [group for group, names in self.groups.items() if any(n in INSTANT_TERMS for n in names)]


class ObservationGroups(Transform):
    """Builds the observation groups of :class:`ObservationConfig` (see module docstring)."""

    def __init__(self, cfg: ObservationConfig | None = None, seed: int = 0):
        self.cfg = cfg or ObservationConfig()
        self.history_names = sorted({n for names in self.cfg.groups.values() for n in names if n in HISTORY_TERMS})
        instant = {k for names in self.cfg.groups.values() for n in names if n in INSTANT_TERMS for k in INSTANT_TERMS[n][1]}
        self.input_keys = sorted(instant | {HISTORY_TERMS[n].key for n in self.history_names}, key=str)
        super().__init__(in_keys=[], out_keys=list(self.cfg.groups) + [("history", n) for n in self.history_names])
        self.generator = torch.Generator().manual_seed(seed)

    def seed(self, seed: int) -> None:
        self.generator.manual_seed(seed)

    def _sample(self, name: str, td: TensorDictBase) -> torch.Tensor:
        term = HISTORY_TERMS[name]
        value = td.get(term.key)
        sigma = self.cfg.term_noise.get(name, term.noise)
        if self.cfg.noise and sigma > 0:
            noise = torch.randn(value.shape, generator=self.generator).to(value.device) * sigma
            value = value + noise.clamp(-3 * sigma, 3 * sigma)
            if term.unit:
                value = value / torch.linalg.vector_norm(value, dim=-1, keepdim=True).clamp_min(1e-6)
        return value

    def _build(self, td: TensorDictBase) -> TensorDictBase:
        for group, names in self.cfg.groups.items():
            parts = []
            for name in names:
                if name in HISTORY_TERMS:
                    hist = td.get(("history", name))
                    parts.append(hist.transpose(-1, -2).flatten(-2) if HISTORY_TERMS[name].joint_major else hist.flatten(-2))
                else:
                    parts.append(INSTANT_TERMS[name][0](td, self.cfg))
            td.set(group, torch.cat(parts, -1))
        return td

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        for name in self.history_names:
            old = tensordict.get(("history", name))
            new = self._sample(name, next_tensordict).unsqueeze(-2)
            next_tensordict.set(("history", name), torch.cat([new, old[..., :-1, :]], -2))
        return self._build(next_tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        ids = reset_ids(tensordict, tensordict_reset.batch_size, tensordict_reset.device)
        rows = reset_rows(tensordict_reset, self.input_keys, ids)  # only the reset envs are computed
        for name in self.history_names:
            value = self._sample(name, rows).unsqueeze(-2)
            rows.set(("history", name), value.expand(*value.shape[:-2], self.cfg.history, value.shape[-1]))
        self._build(rows)
        for key in [("history", n) for n in self.history_names] + list(self.cfg.groups):
            scatter_state(tensordict, tensordict_reset, key, ids, rows.get(key))
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        batch, device = observation_spec.shape, observation_spec.device
        fake = observation_spec.zero()
        for name in self.history_names:
            key = HISTORY_TERMS[name].key
            if key not in fake.keys(True, True):
                raise ConfigError(f"observation term {name!r} needs {key!r}, which the env does not produce")
            dim = fake.get(key).shape[-1]
            fake.set(("history", name), torch.zeros(*batch, self.cfg.history, dim, device=device))
            observation_spec[("history", name)] = Unbounded(shape=(*batch, self.cfg.history, dim), dtype=torch.float32, device=device)
        for group, names in self.cfg.groups.items():
            for name in names:
                if name in INSTANT_TERMS:
                    missing = [k for k in INSTANT_TERMS[name][1] if k not in fake.keys(True, True)]
                    if missing:
                        raise ConfigError(f"observation group {group!r}, term {name!r} needs {missing}")
        self._build(fake)
        for group in self.cfg.groups:
            observation_spec[group] = Unbounded(shape=fake.get(group).shape, dtype=torch.float32, device=device)
        return observation_spec
