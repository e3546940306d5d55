"""The experiments' figures: headless matplotlib and one way to save them."""

from __future__ import annotations

import pathlib
from typing import Any


def subplots(*args: Any, **kwargs: Any):
    """``matplotlib.pyplot.subplots`` on the non-interactive Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kwargs)


def save(fig, path: pathlib.Path) -> pathlib.Path:
    """Lay out, write ``path`` (PNG, 100 dpi) and free ``fig``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
