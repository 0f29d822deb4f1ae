"""The report's text, ``report.md``: the tables in Markdown with the seed's numbers beside ours.

A cell is a value or, for a learned method, ``mean [low, high]`` over seeds (:func:`fmt`); each
section names the seed's section and figure or table it reproduces and what the seed reports
(:mod:`~sb3_wsis.reproduce.seed_claims`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sb3_wsis.reproduce.collect import Collected
from sb3_wsis.reproduce.seed_claims import (
    SEED_COMPARISON,
    SEED_COMPLETENESS,
    SEED_CONVERGENCE,
    SEED_MPC_BASE,
    SEED_TABLE2,
    SEED_TABLE3,
)
from sb3_wsis.reproduce.settings import Settings
from sb3_wsis.reproduce.stats import Estimate
from sb3_wsis.reproduce.tables import BREAKDOWN, METRICS, Tables

#: Column headings of the three metrics.
LABELS = {"total_profit": "profit ($/day)", "FS": "FS (MW/day)", "VO": "VO (min/day)"}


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


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def robustness_table(
    rows: Sequence[Mapping[str, Any]], param: str, seed_table: Mapping[float, tuple[float, ...]]
) -> str:
    """Table 2 or 3 (``rows`` of :func:`~sb3_wsis.reproduce.tables.robustness_rows`) with the
    seed's numbers beside ours."""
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


def _iterations(n: float) -> str:
    """An iteration count as the seed writes it: 40000 is ``4e4``."""
    return f"{n:.0e}".replace("e+0", "e")


def markdown(
    settings: Settings,
    c: Collected,
    tables: Tables,
    figure_paths: Sequence[Path],
    out: Path,
    meta: Mapping[str, Any],
) -> str:
    """The report's text, from the collected results and their tables."""
    comp = tables.comparison
    claim = SEED_COMPARISON["pama_ddpg"]
    pama, ma = SEED_CONVERGENCE["pama_ddpg"], SEED_CONVERGENCE["ma_ddpg"]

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
        "Seed (WFSim, its own wind and farm): PAMA-DDPG relative to MPC: "
        f"profit {claim['total_profit']:g}, FS {claim['FS']:g}, VO {claim['VO']:g}; "
        f"MPC base ${SEED_MPC_BASE['total_profit']}, {SEED_MPC_BASE['FS']} MW, VO {SEED_MPC_BASE['VO']}.",
        "",
        "Where the profit goes: the farm's energy (the upper level's inductions), the revenue, the "
        "battery's degradation cost and how hard the battery is worked (means over the test days).",
        "",
        _table(
            ["method", "seeds", *BREAKDOWN.values()],
            [
                [r["method"], str(r["seeds"]), *[fmt(r[k], ".4g") for k in BREAKDOWN]]
                for r in tables.breakdown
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
                for r in tables.completeness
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
                for r in tables.pinn
            ],
        ),
        "",
        f"Seed: PAMA-DDPG converges at about {_iterations(pama['iterations'])} iterations "
        f"(reward {pama['reward']:g}, profit ${pama['profit']:g}, FS {pama['FS']:g} MW), "
        f"MA-DDPG at {_iterations(ma['iterations'])} ({ma['reward']:g}, ${ma['profit']:g}, {ma['FS']:g} MW).",
        "",
        "## 4. Robustness (section 4.6, Tables 2 and 3)",
        "",
        *not_run("robustness"),
        robustness_table(tables.robustness_beta1, "beta1", SEED_TABLE2),
        "",
        robustness_table(tables.robustness_eta, "eta", SEED_TABLE3),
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


__all__ = ["LABELS", "fmt", "markdown", "number", "robustness_table"]
