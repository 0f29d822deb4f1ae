"""Replay stored pieces of a reproduction with the current code and compare their metrics.

A reproduction resumed after a code change mixes pieces run by two commits. This replays one
learned test (its stored best policy) and one baseline with the code of this checkout, into a
scratch folder, and prints the largest relative difference of any per-day metric (decision
times excluded). It checks evaluation only: trainings are not rerun.

Usage: ``python scripts/replay_check.py runs/reproduce-full [test-piece] [baseline]``
(defaults ``test/comparison/pama_ddpg/seed0`` and ``mpc``).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from sb3_wsis.reproduce import tasks


def stored(root: Path, key: str) -> dict[str, Any]:
    """The result of a finished piece."""
    return json.loads((root / key / "result.json").read_text())["result"]


def largest_difference(old: dict[str, Any], new: dict[str, Any]) -> tuple[float, str]:
    """Largest relative difference of a per-day metric, and where."""
    worst, where = 0.0, ""
    for day, metrics in old["days"].items():
        for key, value in metrics.items():
            if key.startswith("decision_ms"):
                continue
            diff = abs(value - new["days"][day][key]) / max(abs(value), 1e-9)
            if diff > worst:
                worst, where = diff, f"{day} {key}"
    return worst, where


def main(root: Path, test: str = "test/comparison/pama_ddpg/seed0", baseline: str = "mpc") -> None:
    job = json.loads((root / test / "result.json").read_text())["job"]["kwargs"]
    train = test.replace("test/", "train/", 1)
    deps = {train: {**stored(root, train), "_dir": str(root / train)}}
    base_job = json.loads((root / "baseline" / baseline / "result.json").read_text())["job"]["kwargs"]
    with tempfile.TemporaryDirectory() as scratch:
        new_test = tasks.eval_policy(Path(scratch) / "test", deps=deps, **job)
        new_base = tasks.eval_baseline(Path(scratch) / "baseline", **base_job)
    for key, old, new in (
        (test, stored(root, test), new_test),
        (baseline, stored(root, f"baseline/{baseline}"), new_base),
    ):
        worst, where = largest_difference(old, new)
        print(f"{key}: largest relative difference {worst:.2g} ({where})")


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3, 4):
        sys.exit(__doc__)
    main(Path(sys.argv[1]), *sys.argv[2:])
