"""Checkpoints written atomically, and the random-number state needed for an exact resume.

A checkpoint is one ``torch.save`` dict. :func:`save_checkpoint` writes it next to its
destination and renames it into place, so an interruption leaves either the previous
checkpoint or the new one, never a torn file. :func:`rng_state` / :func:`set_rng_state`
capture the global generators (Python, NumPy, torch) and any named ``torch.Generator``
(the env's, the transforms').
"""

from __future__ import annotations

import os
import pathlib
import random
import tempfile
from typing import Any

import numpy as np
import torch


class CheckpointError(RuntimeError):
    """A checkpoint is missing or unreadable; the message names the file."""


# what only a resume needs; a policy checkpoint (for eval, play, export, a student's teacher) leaves it out
RESUME_ONLY = ("optimizers", "estimator_trained", "estimator_kept", "rng", "env")


def policy_state(state: dict[str, Any]) -> dict[str, Any]:
    """``state`` without the optimiser, trained-estimator, kept-batch, random-number and simulation state: the networks,
    recipe and progress."""
    return {**{k: v for k, v in state.items() if k not in RESUME_ONLY}, "policy_only": True}


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any]) -> pathlib.Path:
    """Write ``state`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(state, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    path = pathlib.Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {str(path)!r} does not exist")
    try:
        return torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:
        raise CheckpointError(f"checkpoint {str(path)!r} cannot be read: {err}") from err


def rng_state(generators: dict[str, torch.Generator] | None = None) -> dict[str, Any]:
    """The state of the global generators and of the named ``generators``."""
    return {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": torch.get_rng_state(),
        "generators": {name: g.get_state() for name, g in (generators or {}).items()},
    }


def set_rng_state(state: dict[str, Any], generators: dict[str, torch.Generator] | None = None) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    for name, g in (generators or {}).items():
        if name not in state["generators"]:
            raise CheckpointError(f"checkpoint has no state for generator {name!r}")
        g.set_state(state["generators"][name])
