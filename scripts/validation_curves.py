"""Validation history of a reproduction's trainings: does the score still rise at the budget's end?

Reads every ``evaluations.npz`` under ``<run>/train/<variant>/<algo>/seed*/`` (written during
training on the validation days, never the test days) and prints, per method and evaluation
step, the mean over seeds of the per-day means of the objective ($/day), FS and VO.

Usage: ``python scripts/validation_curves.py runs/reproduce-full [variant]`` (default
``comparison``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def history(folder: Path) -> list[dict[str, np.ndarray]]:
    """One mapping per seed: ``timesteps`` and the per-step day means of each metric."""
    runs = []
    for path in sorted(folder.glob("seed*/**/evaluations.npz")):
        data = np.load(path)
        runs.append({k: data[k] if k == "timesteps" else data[k].mean(axis=1) for k in data.files})
    return runs


def main(root: Path, variant: str = "comparison") -> None:
    print("| method | seeds | evaluated after (steps) | objective ($/day) | FS (MW/day) | VO (min/day) |")
    print("|---|---|---|---|---|---|")
    for folder in sorted((root / "train" / variant).iterdir()):
        runs = history(folder)
        if not runs:
            continue
        n = min(len(r["timesteps"]) for r in runs)
        for i in range(n):
            mean = {k: float(np.mean([r[k][i] for r in runs])) for k in ("objective", "FS", "VO")}
            print(
                f"| {folder.name} | {len(runs)} | {int(runs[0]['timesteps'][i]):,} | "
                f"{mean['objective']:,.0f} | {mean['FS']:,.0f} | {mean['VO']:.1f} |"
            )


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    main(Path(sys.argv[1]), *sys.argv[2:])
