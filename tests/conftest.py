"""Shared test set-up: the offline Menagerie root and the authors' reference policies."""

import os
import pathlib

import pytest

SHARED = pathlib.Path(__file__).resolve().parents[1].parent / "shared"
MENAGERIE = SHARED / "menagerie"
REFERENCE_POLICIES = SHARED / "reference_policies"

if "MENAGERIE_ROOT" not in os.environ and MENAGERIE.is_dir():
    os.environ["MENAGERIE_ROOT"] = str(MENAGERIE)


def _menagerie_available() -> bool:
    root = os.environ.get("MENAGERIE_ROOT")
    return bool(root) and (pathlib.Path(root) / "unitree_go2").is_dir()


requires_go2 = pytest.mark.skipif(
    not _menagerie_available(), reason="no Menagerie Go2 model: set MENAGERIE_ROOT (see README)"
)
requires_reference_policies = pytest.mark.skipif(
    not (REFERENCE_POLICIES / "facet_go2.onnx").is_file(), reason="../shared/reference_policies is absent"
)
