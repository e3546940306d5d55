"""Atomic checkpoints and random-state capture."""

import os

import pytest
import torch

from facet_trl.training.checkpoint import CheckpointError, load_checkpoint, rng_state, save_checkpoint, set_rng_state


def test_save_is_atomic_and_roundtrips(tmp_path, monkeypatch):
    path = tmp_path / "run" / "ckpt.pt"
    save_checkpoint(path, {"iteration": 3, "weights": torch.arange(4.0)})
    assert load_checkpoint(path)["iteration"] == 3

    def broken_save(obj, f):
        f.write(b"partial")
        raise KeyboardInterrupt  # interrupted mid-write

    monkeypatch.setattr(torch, "save", broken_save)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(path, {"iteration": 4})
    monkeypatch.undo()
    assert load_checkpoint(path)["iteration"] == 3  # the previous checkpoint survives intact
    assert os.listdir(path.parent) == ["ckpt.pt"]  # and no temporary file is left behind


def test_missing_or_corrupt_checkpoint_is_named(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "nope.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="cannot be read"):
        load_checkpoint(bad)


def test_rng_state_restores_every_stream():
    gen = torch.Generator().manual_seed(5)
    state = rng_state({"env": gen})
    first = (torch.rand(3), torch.rand(3, generator=gen))
    set_rng_state(state, {"env": gen})
    again = (torch.rand(3), torch.rand(3, generator=gen))
    assert all(torch.equal(a, b) for a, b in zip(first, again))
    with pytest.raises(CheckpointError, match="no state for generator 'forces'"):
        set_rng_state(state, {"forces": torch.Generator()})
