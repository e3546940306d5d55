"""The viewer's session: keys change the command, a drag force enters as an external force, headless recording."""

import numpy as np
import pytest
import torch
from conftest import requires_go2

from facet_trl.play import KEY_UP, CommandState


def test_keys_change_mode_gains_mass_and_target():
    state = CommandState()
    assert state.key(ord("1")) and state.mode == "position"
    state.key(KEY_UP)
    assert state.offset == pytest.approx(0.2)
    state.key(ord("2"))
    state.key(KEY_UP)
    assert state.velocity == pytest.approx(0.6)
    state.key(ord("="))
    state.key(ord("M"))
    assert state.kp == 18.0 and state.mass == 2.0
    assert not state.key(ord("Q"))
    fixed = state.fixed()
    assert fixed.mode == "velocity" and fixed.velocity == pytest.approx((0.6, 0.0)) and fixed.mass == 2.0
    assert "18 / 8.5" in state.text(np.zeros(3))[1]


@requires_go2
def test_drag_force_enters_the_physics_and_the_reference_model(student_run):
    from facet_trl.eval import load_policy
    from facet_trl.play import PlaySession

    session = PlaySession(load_policy(student_run / "checkpoints" / "final.pt"))
    try:
        session.step()
        session.step(np.array([0.0, 60.0, 0.0]))
        torch.testing.assert_close(session.td["applied_ext_force"][0], torch.tensor([0.0, 60.0, 0.0]))
        assert session.td["impedance", "force"][0, 0, 1] == pytest.approx(60.0, abs=1e-3)  # the reference model sees it
        before = session.data.qpos.copy()
        session.step()
        assert not np.array_equal(before, session.data.qpos)  # the display mirrors the simulation
    finally:
        session.close()


@requires_go2
def test_play_record_writes_an_animation_headless(student_run, tmp_path):
    from PIL import Image

    from facet_trl.cli import main

    out = tmp_path / "play.gif"
    assert main(["play", "--policy", str(student_run / "checkpoints" / "final.pt"), "--record", str(out), "--seconds", "0.8"]) == 0
    image = Image.open(out)
    assert image.n_frames >= 10 and out.stat().st_size > 20_000
    assert np.asarray(image.convert("L")).std() > 5  # not a blank frame
