"""Weight averaging of one run's checkpoints (``facet-trl average``).

The average of several checkpoints of the same fine-tuning run (stochastic weight averaging,
Izmailov et al. 2018) is a policy checkpoint whose networks hold the element-wise mean of their
weights. The normalisers' statistics (``*.normalizer.*``: mean, variance, count, frozen flag) and
every non-float entry are the last listed checkpoint's, so the average normalises its inputs as
that checkpoint does (a student's normalisers are frozen and the same in all of them).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import torch

from facet_trl.training.checkpoint import CheckpointError, load_checkpoint, policy_state


def _averaged(key: str, values: list[torch.Tensor]) -> torch.Tensor:
    last = values[-1]
    if ".normalizer." in key or not torch.is_floating_point(last):
        return last.clone()
    return torch.stack([v.to(torch.float64) for v in values]).mean(0).to(last.dtype)


def _check_alike(states: list[dict[str, Any]], paths: Sequence[str | os.PathLike]) -> None:
    first, name0 = states[0], str(paths[0])
    for state, path in zip(states[1:], paths[1:], strict=True):
        for what, a, b in (("stage", first.get("stage"), state.get("stage")),
                           ("model config", first["recipe"].get("model"), state["recipe"].get("model"))):
            if a != b:
                raise CheckpointError(f"cannot average {str(path)!r} with {name0!r}: their {what} differs")
        for module, weights in first["modules"].items():
            theirs = state["modules"].get(module)
            if theirs is None or set(theirs) != set(weights):
                raise CheckpointError(f"cannot average {str(path)!r} with {name0!r}: module {module!r} differs")
            for key, value in weights.items():
                if theirs[key].shape != value.shape:
                    raise CheckpointError(f"cannot average {str(path)!r} with {name0!r}: {module}.{key} has shape "
                                          f"{tuple(theirs[key].shape)}, not {tuple(value.shape)}")


def average_checkpoints(paths: Sequence[str | os.PathLike]) -> dict[str, Any]:
    """A policy checkpoint holding the mean weights of ``paths`` (two or more checkpoints of one model)."""
    if len(paths) < 2:
        raise CheckpointError(f"averaging needs two or more checkpoints, got {len(paths)}")
    states = [load_checkpoint(p) for p in paths]
    _check_alike(states, paths)
    modules = {module: {key: _averaged(key, [s["modules"][module][key] for s in states]) for key in weights}
               for module, weights in states[0]["modules"].items()}
    return {**policy_state(states[-1]), "modules": modules,
            "averaged_from": [{"path": str(p), "iteration": s.get("iteration")} for p, s in zip(paths, states, strict=True)]}
