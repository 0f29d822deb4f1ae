"""A reproduction's report from its jobs' results: ``report.md``, ``results.json`` and figures.

Every number comes from a job's stored result; a failed piece is reported as failed, with its
log. The work is split by job: :mod:`~sb3_wsis.reproduce.collect` sorts the outcomes,
:mod:`~sb3_wsis.reproduce.tables` computes each table's rows (which ``results.json`` stores),
:mod:`~sb3_wsis.reproduce.markdown` writes them beside the seed's numbers
(:mod:`~sb3_wsis.reproduce.seed_claims`), and :mod:`~sb3_wsis.reproduce.figures` draws the
figures with :mod:`sb3_wsis.plotting`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sb3_wsis.common.io import atomic_write_json, atomic_write_text
from sb3_wsis.reproduce.collect import collect
from sb3_wsis.reproduce.figures import figures
from sb3_wsis.reproduce.jobs import Outcome
from sb3_wsis.reproduce.markdown import markdown
from sb3_wsis.reproduce.settings import BETA1_VALUES, ETA_VALUES, Settings
from sb3_wsis.reproduce.stats import Estimate
from sb3_wsis.reproduce.tables import (
    ROBUSTNESS_DEFAULTS,
    Tables,
    breakdown_rows,
    comparison_rows,
    completeness_rows,
    pinn_rows,
    robustness_rows,
)


def _plain(obj: Any) -> Any:
    if isinstance(obj, Estimate):
        return {"mean": obj.mean, "low": obj.low, "high": obj.high, "n": obj.n}
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    return obj


def write_report(
    settings: Settings, outcomes: Mapping[str, Outcome], out: Path, meta: Mapping[str, Any]
) -> Path:
    """Write ``report.md``, ``results.json`` and the figures; return the report's path."""
    c = collect(settings, outcomes, out)
    paths = figures(settings, c, out / "figures")
    # Each table once (its intervals are bootstraps): results.json and report.md print the same rows.
    tables = Tables(
        comparison=comparison_rows(c),
        breakdown=breakdown_rows(c),
        completeness=completeness_rows(c),
        pinn=pinn_rows(c),
        robustness_beta1=robustness_rows(c, "beta1", BETA1_VALUES, ROBUSTNESS_DEFAULTS["beta1"]),
        robustness_eta=robustness_rows(c, "eta", ETA_VALUES, ROBUSTNESS_DEFAULTS["eta"]),
    )
    results = {
        "settings": settings.__dict__,
        "meta": dict(meta),
        "comparison": tables.comparison,
        "breakdown": tables.breakdown,
        "completeness": tables.completeness,
        "pinn": tables.pinn,
        "curves": c.curves,
        "robustness_beta1": tables.robustness_beta1,
        "robustness_eta": tables.robustness_eta,
        "failures": c.failures,
        "figures": [str(p) for p in paths],
    }
    atomic_write_json(out / "results.json", json.loads(json.dumps(_plain(results), default=str)))
    report = out / "report.md"
    atomic_write_text(report, markdown(settings, c, tables, paths, out, meta))
    return report


__all__ = ["write_report"]
