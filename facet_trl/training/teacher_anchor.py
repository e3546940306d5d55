"""A behaviour-cloning anchor for a student's PPO (``ppo.teacher_action_weight``).

The student's PPO loss gains ``weight * mean((mu_student - mu_teacher)^2)``: the squared difference of
the student actor's mean action (on the estimate recorded at collection, differentiated) and the
frozen teacher's mean action on the privileged latent of the same step (computed once per batch,
without gradients). PPO adapts the student to what its estimate cannot tell; the anchor keeps it
near the teacher's behaviour where the estimate can (a DAgger-style action loss on the student's
own rollouts, in the spirit of RL fine-tuning with a behaviour-cloning regulariser).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torch import nn

from facet_trl.training.estimator_training import ActionMatching, latent_target


class TeacherAnchor:
    """The anchor's target (:meth:`targets`, once per batch) and loss (:meth:`loss`, per minibatch).

    Args:
        student_mean: the student actor's mean module (:func:`facet_trl.modules.actor_mean` of the actor
            PPO trains: its parameters are the loss's).
        teacher_mean: the teacher actor's mean module, reading ``priv_latent``; copied and frozen.
        encoder: the teacher's (frozen) privileged encoder, writing ``priv_latent``.
    """

    target_key = "teacher_loc"  # the batch key the targets are recorded under

    def __init__(self, student_mean: TensorDictModule, teacher_mean: TensorDictModule, encoder: nn.Module):
        self.student = student_mean
        self.teacher = ActionMatching(teacher_mean, "priv_latent")
        self.latent = latent_target(encoder)
        self.minibatch_keys = [*student_mean.in_keys, self.target_key]

    def targets(self, batch: TensorDictBase) -> torch.Tensor:
        """The teacher's mean action on each step's privileged latent, ``[..., action_dim]``."""
        with torch.no_grad():
            return self.teacher.action(batch, self.latent(batch)).float()

    def loss(self, minibatch: TensorDictBase) -> torch.Tensor:
        """Mean squared difference of the student's mean action to the recorded teacher's (differentiated)."""
        out = self.student(minibatch.select(*self.student.in_keys).clone(False))
        return (out.get(self.student.out_keys[0]).float() - minibatch.get(self.target_key)).square().mean()
