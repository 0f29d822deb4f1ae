"""Tables and figures of a reproduction, from its jobs' results: ``report.md``, ``results.json``.

Learned methods are reported as the mean over seeds with a 95 % bootstrap interval; relative
metrics are ratios of means over the test days, per seed, then summarised over seeds. Every
number comes from a job's stored result; a failed piece is reported as failed, with its log.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_wsis.common.io import atomic_write_json, atomic_write_text
from sb3_wsis.reproduce.jobs import Outcome
from sb3_wsis.reproduce.plan import Variant, test_key, variants
from sb3_wsis.reproduce.settings import BASELINES, BETA1_VALUES, CURVED, ETA_VALUES, LEARNED, Settings
from sb3_wsis.reproduce.stats import Estimate, bootstrap_mean
from sb3_wsis.system.config import load_config

#: The seed's claims (section 4): comparison relative to MPC; completeness relative to complete.
SEED_COMPARISON = {"pama_ddpg": {"total_profit": 1.11, "FS": 0.81, "VO": 0.78}}
SEED_MPC_BASE = {"total_profit": 840.55, "FS": 19.01, "VO": 23}
SEED_COMPLETENESS = {
    "no-wake": {"total_profit": 0.85, "FS": 1.07, "VO": 1.08},
    "no-degradation": {"total_profit": 0.91, "FS": 1.35, "VO": 1.52},
}
SEED_TABLE2 = {
    0.0: (945.11, 34.96, 47),
    0.5: (936.18, 16.93, 19),
    1.0: (932.45, 14.28, 20),
    5.0: (933.01, 15.39, 18),
    10.0: (930.12, 14.11, 18),
}
SEED_TABLE3 = {0.95: (932.67, 15.27, 18), 0.98: (933.01, 15.39, 18), 1.00: (936.45, 16.36, 19)}
METRICS = ("total_profit", "FS", "VO")
#: The values of the robustness parameters that the comparison's runs already have.
ROBUSTNESS_DEFAULTS = {"beta1": 5.0, "eta": 0.98}
LABELS = {"total_profit": "profit ($/day)", "FS": "FS (MW/day)", "VO": "VO (min/day)"}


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
    return Path(result["_dir"]) / result["run"]


def ratio_of_means(result: Mapping[str, Any], base: Mapping[str, Any], key: str) -> float | None:
    """Mean over days of a metric over the base's (None when the base's mean is 0)."""
    b = float(base["mean"][key])
    return None if b == 0 else float(result["mean"][key]) / b


def estimate(values: Sequence[float | None]) -> Estimate | None:
    """Bootstrap mean of the available values."""
    xs = [v for v in values if v is not None and np.isfinite(v)]
    return bootstrap_mean(xs) if xs else None


def number(x: float, spec: str = ".3g") -> str:
    """Large values with thousands separators, others with ``spec``."""
    return f"{x:,.0f}" if abs(x) >= 1000 else f"{x:{spec}}"


def fmt(e: Estimate | float | None, spec: str = ".3g") -> str:
    """A table cell: a value, or ``mean [low, high]`` of an estimate over seeds."""
    if e is None:
        return "n/a"
    if isinstance(e, Estimate):
        if e.n < 2:
            return number(e.mean, spec)
        return f"{number(e.mean, spec)} [{number(e.low, spec)}, {number(e.high, spec)}]"
    return number(float(e), spec)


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


# -- figures ------------------------------------------------------------------------------------
def _metrics_json(name: str, preset: str, per_seed: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """A metrics.json-like mapping of a method: per-day metrics averaged over its seeds."""
    days = list(per_seed[0]["days"])
    keys = list(per_seed[0]["days"][days[0]])
    avg = {d: {k: float(np.mean([r["days"][d][k] for r in per_seed])) for k in keys} for d in days}
    mean = {k: float(np.mean([avg[d][k] for d in days])) for k in keys}
    return {"controller": name, "preset": preset, "days": avg, "mean": mean, "relative": {}}


def _bars(
    named: Mapping[str, Sequence[Mapping[str, Any]]], preset: str, baseline: str, path: Path
) -> list[Path]:
    # matplotlib (through plotting) and pandas load only when a figure is drawn: the tables need neither.
    from sb3_wsis.plotting import plot_relative_bars, save_figure

    metrics = {n: _metrics_json(n, preset, rs) for n, rs in named.items() if rs}
    if baseline not in metrics or len(metrics) < 2:
        return []
    fig = plot_relative_bars(metrics, baseline=baseline)
    return save_figure(fig, path, formats=("png",))


def _curve_figure(c: Collected, preset: str, path: Path) -> list[Path]:
    # matplotlib (through plotting) and pandas load only when a figure is drawn: the tables need neither.
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    from sb3_wsis.plotting import save_figure
    from sb3_wsis.plotting.common import new_figure, set_title

    if not any(c.curves.values()):
        return []
    fig = new_figure(12, 4)
    axes = fig.subplots(1, 3)
    colours = {"pama_ddpg": "tab:blue", "ma_ddpg": "tab:red", "pama_ddpg_plus": "navy"}
    for ax, (key, label) in zip(
        axes, (("reward", "reward ($)"), ("profit", "total profit ($)"), ("FS", "FS (MW)")), strict=True
    ):
        for algo, curves in c.curves.items():
            steps, mean, std = mean_curve(curves, key)
            if steps.size == 0:
                continue
            ax.plot(steps, mean, color=colours.get(algo), label=f"{algo} ({len(curves)} seeds)")
            ax.fill_between(steps, mean - std, mean + std, color=colours.get(algo), alpha=0.2)
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k" if x else "0"))
        ax.set_xlabel("training minutes (lower-level iterations)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    set_title(fig, "Learning on the seed's fixed 5-minute sequence (mean +- 1 std over seeds)", preset)
    return save_figure(fig, path, formats=("png",))


def _day_figures(settings: Settings, c: Collected, out: Path) -> list[Path]:
    """Fig. 8: PAMA-DDPG's battery over the 100 minutes of the low and high days where the
    no-battery plant breaks the threshold most."""
    # matplotlib (through plotting) and pandas load only when a figure is drawn: the tables need neither.
    import pandas as pd

    from sb3_wsis.plotting import plot_day, save_figure

    base = c.baselines.get("no-battery")
    tests = [t for t in c.learned.get(("comparison", "pama_ddpg"), []) if t is not None]
    if base is None or not tests:
        return []
    raw = pd.read_csv(run_folder(base) / "records.csv")
    records = pd.read_csv(run_folder(tests[0]) / "records.csv")

    config = load_config(settings.preset)
    threshold = config.grid.ramp_limit + 1e-6
    paths: list[Path] = []
    for day in ("low", "high"):
        frame = raw[raw["day"] == day]
        if frame.empty:
            continue
        over = (frame["P_FG"].to_numpy() > threshold).astype(float)
        window = min(100, len(over))
        counts = np.convolve(over, np.ones(window), mode="valid")
        start = int(np.argmax(counts))
        fig = plot_day(
            records,
            day,
            start=start,
            minutes=window,
            ramp_limit=config.grid.ramp_limit,
            controller="pama_ddpg (seed 0)",
        )
        paths += save_figure(fig, out / f"fig8_battery_{day}", formats=("png",))
    return paths


def figures(settings: Settings, c: Collected, out: Path) -> list[Path]:
    """Every figure the collected results allow."""
    # matplotlib (through plotting) and pandas load only when a figure is drawn: the tables need neither.
    import pandas as pd

    from sb3_wsis.plotting import plot_wind_profiles, save_figure

    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    if "no-battery" in c.baselines:
        records = pd.read_csv(run_folder(c.baselines["no-battery"]) / "records.csv")
        paths += save_figure(
            plot_wind_profiles(records, preset=settings.preset), out / "fig4_wind", formats=("png",)
        )
    named: dict[str, list[Mapping[str, Any]]] = {n: [r] for n, r in c.baselines.items()}
    for algo in LEARNED:
        named[algo] = [r for r in c.learned.get(("comparison", algo), []) if r is not None]
    paths += _bars(named, settings.preset, "mpc", out / "fig5_comparison")
    ablation = {
        "pama_ddpg": [r for r in c.learned.get(("comparison", "pama_ddpg"), []) if r],
        "no wake model": [r for r in c.learned.get(("no-wake", "pama_ddpg"), []) if r],
        "no degradation": [r for r in c.learned.get(("no-degradation", "pama_ddpg"), []) if r],
    }
    paths += _bars(ablation, settings.preset, "pama_ddpg", out / "fig6_completeness")
    paths += _curve_figure(c, settings.preset, out / "fig7_pinn")
    paths += _day_figures(settings, c, out)
    return paths


# -- the report ----------------------------------------------------------------------------------
def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def robustness_table(
    c: Collected, param: str, values: Sequence[float], seed_table: Mapping[float, tuple[float, ...]]
) -> str:
    """Table 2 or 3 with the seed's numbers beside ours."""
    rows = robustness_rows(c, param, values, ROBUSTNESS_DEFAULTS[param])
    return _table(
        [param, "seeds", *[LABELS[k] for k in METRICS], "seed (profit, FS, VO)"],
        [
            [
                f"{r[param]:g}",
                str(r["seeds"]),
                *[fmt(r[k], ".4g") for k in METRICS],
                ", ".join(f"{v:g}" for v in seed_table[r[param]]),
            ]
            for r in rows
        ],
    )


def markdown(
    settings: Settings, c: Collected, figure_paths: Sequence[Path], out: Path, meta: Mapping[str, Any]
) -> str:
    """The report's text."""
    comp = comparison_rows(c)

    def not_run(part: str) -> list[str]:
        if part in settings.parts:
            return []
        return [f"Not run in this reproduction (`--parts {','.join(settings.parts)}`).", ""]

    parts = [
        f"# Reproduction ({settings.name})",
        "",
        f"`{meta.get('command', 'wsis reproduce')}`; preset `{settings.preset}`; {settings.seeds} seeds per "
        f"learned method; training budget {settings.minutes:,} minutes; test days: {settings.test_days}. "
        f"Learned methods: mean [95 % bootstrap interval] over seeds. Wall time {meta.get('wall', '?')}.",
        "",
        "Environment: " + ", ".join(f"{k} {v}" for k, v in dict(meta.get("environment", {})).items()),
        "",
        "## 1. Comparison (seed section 4.2, Fig. 5)",
        "",
        "Means over the test days; ratios are means over days relative to MPC's (per seed, then over seeds).",
        "",
        _table(
            [
                "method",
                "seeds",
                *[LABELS[k] for k in METRICS],
                "profit / MPC",
                "FS / MPC",
                "VO / MPC",
                "objective / oracle",
            ],
            [
                [
                    r["method"],
                    str(r["seeds"]),
                    *[fmt(r[k], ".4g") for k in METRICS],
                    *[fmt(r[f"{k}/mpc"]) for k in METRICS],
                    fmt(r["objective/oracle"]),
                ]
                for r in comp
            ],
        ),
        "",
        "Seed (WFSim, its own wind and farm): PAMA-DDPG relative to MPC: profit 1.11, FS 0.81, VO 0.78; "
        f"MPC base ${SEED_MPC_BASE['total_profit']}, {SEED_MPC_BASE['FS']} MW, VO {SEED_MPC_BASE['VO']}.",
        "",
        "Where the profit goes: the farm's energy (the upper level's inductions), the revenue, the "
        "battery's degradation cost and how hard the battery is worked (means over the test days).",
        "",
        _table(
            ["method", "seeds", *BREAKDOWN.values()],
            [
                [r["method"], str(r["seeds"]), *[fmt(r[k], ".4g") for k in BREAKDOWN]]
                for r in breakdown_rows(c)
            ],
        ),
        "",
        "## 2. Model completeness (section 4.3, Fig. 6)",
        "",
        *not_run("completeness"),
        "PAMA-DDPG trained without the wake model or without the degradation cost, tested in the complete "
        "model, relative to the complete PAMA-DDPG (seed by seed).",
        "",
        _table(
            ["variant", "profit", "FS", "VO", "seed's claim (profit, FS, VO)"],
            [
                [
                    r["variant"],
                    *[fmt(r[k]) for k in METRICS],
                    ", ".join(f"{v:g}" for v in SEED_COMPLETENESS[r["variant"]].values()),
                ]
                for r in completeness_rows(c)
            ],
        ),
        "",
        "## 3. PINN efficiency (section 4.4, Fig. 7)",
        "",
        "Every checkpoint played on the fixed sequence 8.74, 7.32, 4.50, 10.39, 6.66 m/s along the row. "
        "Converged: the first checkpoint whose mean reward (over seeds) covers 95 % of the way from the "
        "first checkpoint's to the plateau (mean of the last three).",
        "",
        _table(
            [
                "method",
                "seeds",
                "converged at (minutes)",
                "reward there ($)",
                "profit there ($)",
                "FS there (MW)",
                "final reward ($)",
            ],
            [
                [
                    r["method"],
                    str(r["seeds"]),
                    fmt(r.get("converged_at"), ".0f"),
                    fmt(r.get("reward")),
                    fmt(r.get("profit")),
                    fmt(r.get("FS")),
                    fmt(r.get("final_reward")),
                ]
                for r in pinn_rows(c)
            ],
        ),
        "",
        "Seed: PAMA-DDPG converges at about 4e4 iterations (reward 15.57, profit $8.18, FS 0.71 MW), "
        "MA-DDPG at 5e4 (14.69, $7.49, 0.96 MW).",
        "",
        "## 4. Robustness (section 4.6, Tables 2 and 3)",
        "",
        *not_run("robustness"),
        robustness_table(c, "beta1", BETA1_VALUES, SEED_TABLE2),
        "",
        robustness_table(c, "eta", ETA_VALUES, SEED_TABLE3),
        "",
        "## Figures",
        "",
        *[f"- `{p.relative_to(out)}`" for p in figure_paths],
    ]
    if c.failures:
        parts += [
            "",
            "## Failed pieces",
            "",
            "Each failed job's folder holds `log.txt` and `error.json`.",
            "",
        ]
        parts += [f"- `{k}`: {err}" for k, err in sorted(c.failures.items())]
    return "\n".join(parts) + "\n"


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
    results = {
        "settings": settings.__dict__,
        "meta": dict(meta),
        "comparison": comparison_rows(c),
        "breakdown": breakdown_rows(c),
        "completeness": completeness_rows(c),
        "pinn": pinn_rows(c),
        "curves": c.curves,
        "robustness_beta1": robustness_rows(c, "beta1", BETA1_VALUES, ROBUSTNESS_DEFAULTS["beta1"]),
        "robustness_eta": robustness_rows(c, "eta", ETA_VALUES, ROBUSTNESS_DEFAULTS["eta"]),
        "failures": c.failures,
        "figures": [str(p) for p in paths],
    }
    atomic_write_json(out / "results.json", json.loads(json.dumps(_plain(results), default=str)))
    report = out / "report.md"
    atomic_write_text(report, markdown(settings, c, paths, out, meta))
    return report


__all__ = ["Variant", "collect", "convergence", "write_report"]
