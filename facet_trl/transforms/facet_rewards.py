"""``FacetRewards``: the weighted sum of reward terms, each also written for logging.

Example:
    >>> FacetRewards({"impedance_pos": 0.75, "base_height_l1": {"weight": 2.0, "target": 0.33}})  # doctest: +SKIP

``terms`` maps a term name (:data:`facet_trl.transforms.reward_terms.TERMS`) to its
weight, or to ``{"weight": w, **params}``. Unknown names and unknown parameters fail at
construction; a term whose input keys the env does not produce fails when the
transform is attached to an env, with the term's name in the message. Writes
``reward`` [N, 1] and ``("reward_terms", name)`` [N, 1] (the weighted value of each term).
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs.transforms import Transform

from facet_trl.config import ConfigError
from facet_trl.transforms.reward_terms import FACET_WEIGHTS, TERMS


def _parse(terms: dict[str, float | dict[str, Any]]) -> dict[str, tuple[float, dict[str, Any]]]:
    parsed = {}
    for name, spec in terms.items():
        if name not in TERMS:
            raise ConfigError(f"unknown reward term {name!r} (known: {', '.join(sorted(TERMS))})")
        if isinstance(spec, dict):
            spec = dict(spec)
            if "weight" not in spec:
                raise ConfigError(f"reward term {name!r}: missing 'weight'")
            weight = spec.pop("weight")
        else:
            weight, spec = spec, {}
        if isinstance(weight, bool) or not isinstance(weight, (int, float)):
            raise ConfigError(f"reward term {name!r}: weight must be a number, got {weight!r}")
        unknown = set(spec) - set(TERMS[name].defaults)
        if unknown:
            raise ConfigError(f"reward term {name!r}: unknown parameter(s) {sorted(unknown)} "
                              f"(known: {sorted(TERMS[name].defaults)})")
        parsed[name] = (float(weight), {**TERMS[name].defaults, **spec})
    return parsed


class FacetRewards(Transform):
    """Weighted reward terms (default: the paper's FACET table).

    Args:
        terms: ``{name: weight}`` or ``{name: {"weight": w, **params}}``.
        clip_min: optional lower clip of the summed reward (the authors clamp at 0).
    """

    def __init__(self, terms: dict[str, float | dict[str, Any]] | None = None, clip_min: float | None = None):
        self.terms = _parse(FACET_WEIGHTS if terms is None else terms)
        self.clip_min = clip_min
        keys = sorted({k for name in self.terms for k in TERMS[name].keys}, key=str)
        super().__init__(in_keys=keys, out_keys=["reward"] + [("reward_terms", n) for n in self.terms])

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        total = None
        for name, (weight, params) in self.terms.items():
            value = weight * TERMS[name].fn(next_tensordict, **params).unsqueeze(-1)
            next_tensordict.set(("reward_terms", name), value)
            total = value if total is None else total + value
        if self.clip_min is not None:
            total = total.clamp_min(self.clip_min)
        next_tensordict.set("reward", total)
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        zeros = torch.zeros((*tensordict_reset.batch_size, 1), device=tensordict_reset.device)
        for name in self.terms:
            tensordict_reset.set(("reward_terms", name), zeros.clone())
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        available = set(observation_spec.keys(True, True))
        for name in self.terms:
            missing = [k for k in TERMS[name].keys if k not in available]
            if missing:
                raise ConfigError(f"reward term {name!r} needs {missing}, which the env does not produce")
        for name in self.terms:
            observation_spec[("reward_terms", name)] = Unbounded(
                shape=(*observation_spec.shape, 1), dtype=torch.float32, device=observation_spec.device
            )
        return observation_spec
