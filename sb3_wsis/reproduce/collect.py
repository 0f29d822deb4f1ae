"""A reproduction's job outcomes sorted by what the report does with them.

:func:`collect` keeps the finished jobs' results: each baseline's, each learned method's test
per variant and seed (``None`` where a job failed or has not run), the PINN checkpoint curves
per method and seed, and the failed or skipped jobs' errors. Every number of the report comes
from these stored results.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sb3_wsis.reproduce.jobs import Outcome
from sb3_wsis.reproduce.plan import test_key, variants
from sb3_wsis.reproduce.settings import BASELINES, CURVED, Settings


@dataclass
class Collected:
    """Results gathered from the outcomes.

    :param baselines: name to its job result (per-day and mean metrics, run folder).
    :param learned: (variant key, algo) to the list of per-seed test results (``None`` if failed).
    :param curves: algo to the list of per-seed checkpoint curves.
    :param failures: job key to its error.
    """

    baselines: dict[str, dict[str, Any]]
    learned: dict[tuple[str, str], list[dict[str, Any] | None]]
    curves: dict[str, list[list[dict[str, float]]]]
    failures: dict[str, str]


def collect(settings: Settings, outcomes: Mapping[str, Outcome], root: Path) -> Collected:
    """Sort the outcomes into baselines, learned tests, curves and failures.

    Each result gains ``_dir``, its job's folder (results hold paths relative to it).
    """
    ok = {
        k: {**o.result, "_dir": str(Path(root) / k)}
        for k, o in outcomes.items()
        if o.status in ("done", "cached") and o.result is not None
    }
    failures = {k: o.error for k, o in outcomes.items() if o.status in ("failed", "skipped")}
    baselines = {n: ok[f"baseline/{n}"] for n in BASELINES if f"baseline/{n}" in ok}
    learned: dict[tuple[str, str], list[dict[str, Any] | None]] = {}
    for v in variants(settings):
        learned[(v.key, v.algo)] = [ok.get(test_key(v, s)) for s in range(v.seeds)]
    curves: dict[str, list[list[dict[str, float]]]] = {}
    for algo in CURVED:
        runs = [ok.get(f"curve/{algo}/seed{s}") for s in range(settings.seeds)]
        curves[algo] = [r["points"] for r in runs if r is not None]
    return Collected(baselines, learned, curves, failures)


def run_folder(result: Mapping[str, Any]) -> Path:
    """The evaluation run folder of a test or baseline result."""
    folder: Path = Path(result["_dir"]) / result["run"]
    return folder


__all__ = ["Collected", "collect", "run_folder"]
