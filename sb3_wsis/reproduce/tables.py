"""The numbers of a reproduction's tables, from its collected results.

Learned methods are reported as the mean over seeds with a 95 % bootstrap interval
(:func:`estimate`); relative metrics are ratios of means over the test days (:func:`ratio_of_means`),
per seed, then summarised over seeds. Each ``*_rows`` function gives one table's rows, which
``results.json`` stores and :mod:`~sb3_wsis.reproduce.markdown` writes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_wsis.reproduce.collect import Collected
from sb3_wsis.reproduce.settings import LEARNED
from sb3_wsis.reproduce.stats import Estimate, bootstrap_mean

#: The seed's three metrics, in its order.
METRICS = ("total_profit", "FS", "VO")
#: The values of the robustness parameters that the comparison's runs already have.
ROBUSTNESS_DEFAULTS = {"beta1": 5.0, "eta": 0.98}


def ratio_of_means(result: Mapping[str, Any], base: Mapping[str, Any], key: str) -> float | None:
    """Mean over days of a metric over the base's (None when the base's mean is 0)."""
    b = float(base["mean"][key])
    return None if b == 0 else float(result["mean"][key]) / b


def estimate(values: Sequence[float | None]) -> Estimate | None:
    """Bootstrap mean of the available values."""
    xs = [v for v in values if v is not None and np.isfinite(v)]
    return bootstrap_mean(xs) if xs else None


def comparison_rows(c: Collected) -> list[dict[str, Any]]:
    """One row per method: absolute means over days and ratios to MPC and the oracle."""
    mpc, oracle = c.baselines.get("mpc"), c.baselines.get("oracle")
    rows = []
    for name, res in c.baselines.items():
        row: dict[str, Any] = {"method": name, "seeds": "-"}
        for k in METRICS:
            row[k] = float(res["mean"][k])
            row[f"{k}/mpc"] = ratio_of_means(res, mpc, k) if mpc else None
        row["objective/oracle"] = ratio_of_means(res, oracle, "objective") if oracle else None
        rows.append(row)
    for algo in LEARNED:
        seeds = [r for r in c.learned.get(("comparison", algo), []) if r is not None]
        row = {"method": algo, "seeds": len(seeds)}
        for k in METRICS:
            row[k] = estimate([float(r["mean"][k]) for r in seeds])
            row[f"{k}/mpc"] = estimate([ratio_of_means(r, mpc, k) for r in seeds]) if mpc else None
        row["objective/oracle"] = (
            estimate([ratio_of_means(r, oracle, "objective") for r in seeds]) if oracle else None
        )
        rows.append(row)
    return rows


#: Where a method's profit goes (revenue, degradation) and how hard it works the battery.
BREAKDOWN = {
    "energy_mwh": "farm energy (MWh/day)",
    "revenue": "revenue ($/day)",
    "degradation_cost": "degradation ($/day)",
    "discharge_mwh": "discharged (MWh/day)",
    "cycles": "full cycles/day",
    "minutes_at_soc_limit": "minutes at an SOC limit",
}


def breakdown_rows(c: Collected) -> list[dict[str, Any]]:
    """Means over days of :data:`BREAKDOWN`'s metrics: baselines, learned methods, ablations."""
    named: dict[str, list[dict[str, Any]]] = {n: [r] for n, r in c.baselines.items()}
    for algo in LEARNED:
        named[algo] = [r for r in c.learned.get(("comparison", algo), []) if r is not None]
    for key in ("no-wake", "no-degradation"):
        named[f"pama_ddpg ({key})"] = [r for r in c.learned.get((key, "pama_ddpg"), []) if r is not None]
    rows = []
    for name, results in named.items():
        if not results:
            continue
        baseline = name in c.baselines
        row: dict[str, Any] = {"method": name, "seeds": "-" if baseline else len(results)}
        for k in BREAKDOWN:
            values = [float(r["mean"][k]) for r in results]
            row[k] = values[0] if baseline else estimate(values)
        rows.append(row)
    return rows


def completeness_rows(c: Collected) -> list[dict[str, Any]]:
    """No-wake and no-degradation PAMA-DDPG relative to the complete one, seed by seed."""
    complete = c.learned.get(("comparison", "pama_ddpg"), [])
    rows = []
    for key in ("no-wake", "no-degradation"):
        tests = c.learned.get((key, "pama_ddpg"), [])
        row: dict[str, Any] = {"variant": key}
        for k in METRICS:
            pairs = [
                ratio_of_means(t, base, k) for t, base in zip(tests, complete, strict=False) if t and base
            ]
            row[k] = estimate(pairs)
        rows.append(row)
    return rows


def robustness_rows(
    c: Collected, param: str, values: Sequence[float], default: float
) -> list[dict[str, Any]]:
    """Table 2 (beta1) or Table 3 (eta): PAMA-DDPG's means over days for each value."""
    rows = []
    for value in values:
        key = "comparison" if value == default else f"{param}-{value:g}"
        tests = [t for t in c.learned.get((key, "pama_ddpg"), []) if t is not None]
        row: dict[str, Any] = {param: value, "seeds": len(tests)}
        for k in METRICS:
            row[k] = estimate([float(t["mean"][k]) for t in tests])
        rows.append(row)
    return rows


def convergence(
    points: Sequence[Mapping[str, float]], key: str = "reward", share: float = 0.95
) -> tuple[int | None, float | None]:
    """First step whose value reaches ``share`` of the way from the first value to the plateau.

    The plateau is the mean of the last three checkpoints; the rule is documented in
    docs/RESULTS.md. Returns ``(step, value at that step)``.
    """
    if len(points) < 2:
        return None, None
    ys = np.array([p[key] for p in points])
    steps = [int(p["step"]) for p in points]
    plateau = float(ys[-3:].mean())
    target = ys[0] + share * (plateau - ys[0])
    rising = plateau >= ys[0]
    for s, y in zip(steps, ys, strict=True):
        if (y >= target) if rising else (y <= target):
            return s, float(y)
    return steps[-1], float(ys[-1])


def mean_curve(
    curves: Sequence[Sequence[Mapping[str, float]]], key: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and standard deviation over seeds at the steps every seed has."""
    if not curves:
        return np.array([]), np.array([]), np.array([])
    common = sorted(set.intersection(*[{int(p["step"]) for p in c} for c in curves]))
    values = np.array([[next(p[key] for p in c if int(p["step"]) == s) for s in common] for c in curves])
    return np.array(common), values.mean(axis=0), values.std(axis=0)


def pinn_rows(c: Collected) -> list[dict[str, Any]]:
    """Convergence step and values there, per method (Fig. 7's claims)."""
    rows = []
    for algo, curves in c.curves.items():
        steps, reward, _ = mean_curve(curves, "reward")
        if steps.size == 0:
            rows.append({"method": algo, "seeds": 0})
            continue
        points = [{"step": s, "reward": r} for s, r in zip(steps, reward, strict=True)]
        at, value = convergence(points)
        idx = list(steps).index(at) if at is not None else -1
        _, profit, _ = mean_curve(curves, "profit")
        _, fs, _ = mean_curve(curves, "FS")
        rows.append(
            {
                "method": algo,
                "seeds": len(curves),
                "converged_at": at,
                "reward": value,
                "profit": float(profit[idx]),
                "FS": float(fs[idx]),
                "final_reward": float(reward[-1]),
            }
        )
    return rows


Rows = list[dict[str, Any]]


@dataclass(frozen=True)
class Tables:
    """Every table of a report, computed once (the intervals are bootstraps) for both
    ``results.json`` and ``report.md``."""

    comparison: Rows
    breakdown: Rows
    completeness: Rows
    pinn: Rows
    robustness_beta1: Rows
    robustness_eta: Rows


__all__ = [
    "BREAKDOWN",
    "METRICS",
    "ROBUSTNESS_DEFAULTS",
    "Tables",
    "breakdown_rows",
    "comparison_rows",
    "completeness_rows",
    "convergence",
    "estimate",
    "mean_curve",
    "pinn_rows",
    "ratio_of_means",
    "robustness_rows",
]
