"""Per-iteration metrics of a run: a CSV (pandas) and PNG plots of the curves.

The CSV is rewritten atomically at each flush, so an interruption never leaves a torn
file; :meth:`RunLog.truncate` drops rows past a checkpoint when a run resumes.
"""

from __future__ import annotations

import os
import pathlib

import pandas as pd

PANELS = (
    ("episode", ("episode_return", "episode_length")),
    ("tracking", ("reward", "reward_terms/impedance_pos", "reward_terms/impedance_vel", "reward_terms/tracking_lin_vel")),
    ("losses", ("loss_objective", "loss_critic", "estimator_loss")),
    ("ppo", ("kl_approx", "clip_fraction", "entropy", "explained_variance", "action_std")),
    ("speed", ("frames_per_s", "collect_s", "update_s")),
)


class RunLog:
    """Rows of scalar metrics, one per iteration, in ``path`` (CSV)."""

    def __init__(self, path: str | os.PathLike):
        self.path = pathlib.Path(path)
        self.rows: list[dict[str, float]] = []
        if self.path.is_file():
            self.rows = pd.read_csv(self.path).to_dict("records")

    def append(self, row: dict[str, float]) -> None:
        self.rows.append(dict(row))

    def truncate(self, iteration: int) -> None:
        """Keep the rows up to and including ``iteration`` (a resumed run rewrites the rest)."""
        self.rows = [r for r in self.rows if r["iteration"] <= iteration]

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows)

    def flush(self) -> None:
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        self.frame().to_csv(tmp, index=False)
        os.replace(tmp, self.path)

    def plot(self, path: str | os.PathLike, title: str = "") -> pathlib.Path | None:
        """A PNG of the curves against frames (None until there are two rows)."""
        frame = self.frame()
        if len(frame) < 2:
            return None
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        panels = [(name, [c for c in cols if c in frame]) for name, cols in PANELS]
        panels = [(name, cols) for name, cols in panels if cols]
        fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.4), squeeze=False)
        x = frame["frames"] / 1e6
        for ax, (name, cols) in zip(axes[0], panels):
            for col in cols:
                ax.plot(x, frame[col], label=col.removeprefix("reward_terms/"))
            ax.set_title(name)
            ax.set_xlabel("frames (M)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle(title)
        fig.tight_layout()
        path = pathlib.Path(path)
        tmp = path.with_name(f".{path.name}.tmp.png")
        fig.savefig(tmp, dpi=90)
        plt.close(fig)
        os.replace(tmp, path)
        return path
