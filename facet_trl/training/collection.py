"""The training env of a recipe and the TorchRL collector that runs the policy in it.

The training env is the recipe's FACET env plus TorchRL's ``InitTracker`` (``is_init``,
which resets the estimator's state), ``StepCounter`` and ``RewardSum`` (episode length
and return for the logs) and, for stages with an estimator, its recurrent-state primer.
"""

from __future__ import annotations

import dataclasses

from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import InitTracker, RewardSum, StepCounter
from torchrl.weight_update import SharedMemWeightSyncScheme

from facet_trl.facet_env import FacetEnv, make_facet_env
from facet_trl.modules import estimator_primer
from facet_trl.training.config import Recipe

ESTIMATOR_STAGES = ("teacher", "student", "concurrent")


@dataclasses.dataclass
class TrainingEnvFactory:
    """Builds the training env of ``recipe`` with ``num_envs`` worlds (picklable, for worker processes).
    ``check``: the env of the end-of-run check, every episode from step 0 (no random initial episode lengths)."""

    recipe: Recipe
    num_envs: int
    seed_offset: int = 0
    check: bool = False

    def __call__(self) -> FacetEnv:
        r = self.recipe
        random_start = r.env.env.random_initial_episode_length and not self.check
        env_cfg = dataclasses.replace(
            r.env, seed=r.seed + self.seed_offset,
            env=dataclasses.replace(r.env.env, num_envs=self.num_envs, device=r.train.device,
                                    random_initial_episode_length=random_start),
        )
        env = make_facet_env(env_cfg)
        env.append_transform(InitTracker())
        env.append_transform(StepCounter())
        env.append_transform(RewardSum())
        if r.stage in ESTIMATOR_STAGES:
            env.append_transform(estimator_primer(r.model.estimator.hidden))
        return env


def make_collector(recipe: Recipe, policy, env: FacetEnv | None = None):
    """The recipe's collector: ``single`` runs ``env`` (built if None) in this process, ``multi``
    starts ``collector.workers`` processes with ``num_envs / workers`` worlds each."""
    num_envs = recipe.env.env.num_envs
    frames = num_envs * recipe.ppo.steps_per_env
    if recipe.collector.kind == "single":
        env = env if env is not None else TrainingEnvFactory(recipe, num_envs)()
        return Collector(env, policy, frames_per_batch=frames, total_frames=-1, auto_register_policy_transforms=False,
                         track_traj_ids=False)
    workers = recipe.collector.workers
    factories = [TrainingEnvFactory(recipe, num_envs // workers, seed_offset=1000 * k) for k in range(workers)]
    # atomic: workers keep their own copy and see new weights only at update_policy_weights_() (never half an update)
    return MultiSyncCollector(factories, policy, frames_per_batch=frames, total_frames=-1, cat_results=0,
                              device=recipe.train.device,
                              weight_sync_schemes={"policy": SharedMemWeightSyncScheme(atomic=True)})
