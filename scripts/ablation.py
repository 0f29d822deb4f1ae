"""The ablation of docs/learning.md: what each learning-quality change buys, over seeds.

Starting from the seed's ``pama_ddpg`` each change is added alone, and from ``pama_ddpg_plus``
each change is removed alone; every variant is trained with the reproduction's budget (40,000
minutes, validation every 8,000, the best validation model tested) and played on the four test
days. Pieces are cached like ``wsis reproduce``'s (a killed run resumes; finished pieces are
never rerun)::

    python scripts/ablation.py --out runs/ablation --jobs 2            # everything
    python scripts/ablation.py --out runs/ablation --only "plus;pama"  # some variants first
    python scripts/ablation.py --out runs/ablation --report-only       # tables of what is done

The report (``ablation.md`` in the folder) gives, per variant, the mean over seeds and its 95 %
bootstrap interval of the objective over the oracle's (ratio of the means over the test days,
per seed), profit, FS, VO, farm energy, battery discharge and minutes at an SOC limit, and the
number of test days on which the variant's objective is at least MPC's (in every seed).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from rich.console import Console

from sb3_wsis.reproduce.jobs import Job, Outcome, run_jobs
from sb3_wsis.reproduce.markdown import fmt
from sb3_wsis.reproduce.tables import estimate, ratio_of_means

ROOT = Path(__file__).resolve().parents[1]
TASKS = "sb3_wsis.reproduce.tasks"
PRESET = "realistic"
BASELINES = ("no-battery-wake", "ramp-limiter", "mpc", "oracle")

#: Each change as the ``-params`` that switch it on (from pama_ddpg) and off (from the plus).
CHANGES: dict[str, tuple[list[str], list[str]]] = {
    "lower-residual": (
        ["lower.residual:{base: ramp-limiter, scale: 1.0, features: true}"],
        ["lower.residual:null"],
    ),
    "upper-residual": (
        ["upper.residual:{base: wake-steering, scale: 0.05}", "upper.gamma:0.0"],
        ["upper.residual:null", "upper.gamma:0.9509900499"],
    ),
    "hinge": (["lower.physics_loss:hinge"], ["lower.physics_loss:squared"]),
    "optimisation": (
        [
            "policy_kwargs.net_arch:[128, 128]",
            "policy_kwargs.n_critics:2",
            "batch_size:128",
            "learning_rate:0.001",
            "tau:0.005",
            "policy_delay:2",
            "target_policy_noise:0.1",
            "target_noise_clip:0.3",
        ],
        [
            "policy_kwargs.net_arch:[400, 300, 400]",
            "policy_kwargs.n_critics:1",
            "batch_size:32",
            "learning_rate:0.01",
            "tau:0.001",
            "policy_delay:1",
            "target_noise_clip:0.0",
        ],
    ),
    # Not in the plus (the ramp limiter under the residual already recovers the state of
    # charge): measured as an addition to each end.
    "soc-shaping": (
        ["lower.soc_shaping:{k: 1000, soc_ref: 0.5}"],
        ["lower.soc_shaping:{k: 1000, soc_ref: 0.5}"],
    ),
}


def variants() -> dict[str, tuple[str, list[str]]]:
    """Variant name to (zoo config, -params), in the order they are run."""
    out: dict[str, tuple[str, list[str]]] = {"plus": ("pama_ddpg_plus", []), "pama": ("pama_ddpg", [])}
    for change, (_, off) in CHANGES.items():
        sign = "+" if change == "soc-shaping" else "-"
        out[f"plus {sign} {change}"] = ("pama_ddpg_plus", off)
    for change, (on, _) in CHANGES.items():
        out[f"pama + {change}"] = ("pama_ddpg", on)
    # Settings of the plus itself, each alone (not changes of the seed's method).
    out["plus, lower scale 0.3 MW"] = (
        "pama_ddpg_plus",
        ["lower.residual:{base: ramp-limiter, scale: 0.3, features: true}"],
    )
    out["plus, residual L2 0.05"] = ("pama_ddpg_plus", ["lower.action_l2:0.05"])
    out["plus, no PINN term"] = ("pama_ddpg_plus", ["lower.omega_f:0.0"])
    out["plus, zero-initialised residuals, evaluated at start"] = (
        "pama_ddpg_plus",
        [
            "upper.residual:{base: wake-steering, scale: 0.05, zero_init: true}",
            "lower.residual:{base: ramp-limiter, scale: 1.0, features: true, zero_init: true}",
            "eval_at_start:true",
        ],
    )
    out["plus, residual L2 0.05, no PINN term"] = (
        "pama_ddpg_plus",
        ["lower.action_l2:0.05", "lower.omega_f:0.0"],
    )
    return out


def slug(name: str) -> str:
    """A folder name for a variant."""
    out = name.replace(" + ", "_plus_").replace(" - ", "_minus_").replace(", ", "_")
    return out.replace(".", "p").replace(" ", "_")


#: The two ends of the ablation, which get the full seed count.
ENDS = ("plus", "pama")


def build_jobs(names: list[str], seeds: int, change_seeds: int, minutes: int, eval_every: int) -> list[Job]:
    """Baselines first, then seed by seed over the variants (train, then test), so that an
    interrupted run has every variant at a few seeds rather than a few variants at all seeds."""
    common = {"preset": PRESET, "days": "test", "minutes": 1440}
    jobs = [Job(f"baseline/{b}", f"{TASKS}:eval_baseline", {"name": b, **common}) for b in BASELINES]
    table = variants()
    for name in [n for n in names if n in ENDS]:
        jobs += _variant_jobs(name, table[name], range(seeds), minutes, eval_every, common)
    changes = [n for n in names if n not in ENDS]
    for seed in range(change_seeds):
        for name in changes:
            jobs += _variant_jobs(name, table[name], [seed], minutes, eval_every, common)
    return jobs


def _variant_jobs(
    name: str,
    variant: tuple[str, list[str]],
    seeds: Iterable[int],
    minutes: int,
    eval_every: int,
    common: dict[str, object],
) -> list[Job]:
    config, params = variant
    jobs = []
    for seed in seeds:
        train = f"train/{slug(name)}/seed{seed}"
        kwargs = {
            "algo": config,
            "config_path": str(ROOT / "zoo_configs" / f"{config}.yml"),
            "seed": seed,
            "minutes": minutes,
            "f": 5,
            "params": [*params, f"eval_freq:{eval_every}"],
        }
        jobs.append(Job(train, f"{TASKS}:train_agent", kwargs))
        test = f"test/{slug(name)}/seed{seed}"
        jobs.append(Job(test, f"{TASKS}:eval_policy", {"name": name, **common}, deps=(train,)))
    return jobs


def seeds_of(name: str, seeds: int, change_seeds: int) -> int:
    """How many seeds a variant gets."""
    return seeds if name in ENDS else change_seeds


def report(outcomes: dict[str, Outcome], names: list[str], seeds: int, change_seeds: int) -> str:
    """The ablation table as Markdown."""
    ok = {k: o.result for k, o in outcomes.items() if o.status in ("done", "cached") and o.result}
    base = {b: ok.get(f"baseline/{b}") for b in BASELINES}
    oracle, mpc, static = base["oracle"], base["mpc"], base["no-battery-wake"]
    cols = [
        ("objective / oracle", lambda r: ratio_of_means(r, oracle, "objective") if oracle else None, ".3g"),
        ("profit / MPC", lambda r: ratio_of_means(r, mpc, "total_profit") if mpc else None, ".3g"),
        ("FS / MPC", lambda r: ratio_of_means(r, mpc, "FS") if mpc else None, ".3g"),
        ("VO / MPC", lambda r: ratio_of_means(r, mpc, "VO") if mpc else None, ".3g"),
        ("energy / static", lambda r: ratio_of_means(r, static, "energy_mwh") if static else None, ".4g"),
        ("discharged (MWh/day)", lambda r: float(r["mean"]["discharge_mwh"]), ".3g"),
        ("min at SOC limit", lambda r: float(r["mean"]["minutes_at_soc_limit"]), ".3g"),
    ]
    head = ["variant", "seeds", *(c[0] for c in cols), "days objective >= MPC"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    rows = [(f"{b} (baseline)", [base[b]] if base[b] else []) for b in ("mpc", "ramp-limiter")]
    rows += [
        (
            n,
            [
                ok[k]
                for s in range(seeds_of(n, seeds, change_seeds))
                if (k := f"test/{slug(n)}/seed{s}") in ok
            ],
        )
        for n in names
    ]
    for name, results in rows:
        if not results:
            lines.append(f"| {name} | 0 |" + " n/a |" * (len(cols) + 1))
            continue
        cells = [fmt(estimate([f(r) for r in results]), spec) for _, f, spec in cols]
        beats = "n/a"
        if mpc:
            days = list(mpc["days"])
            wins = [
                all(r["days"][d]["objective"] >= mpc["days"][d]["objective"] for r in results) for d in days
            ]
            beats = f"{sum(wins)} of {len(days)}"
        seeds_cell = "-" if name.endswith("(baseline)") else str(len(results))
        lines.append(f"| {name} | {seeds_cell} | " + " | ".join(cells) + f" | {beats} |")
    if mpc and oracle:
        per_day = ", ".join(
            f"{d} {mpc['days'][d]['objective'] / oracle['days'][d]['objective']:.3f}" for d in mpc["days"]
        )
        lines.append("")
        lines.append(f"MPC's objective / oracle per test day: {per_day}.")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("runs/ablation"))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--seeds", type=int, default=5, help="seeds of plus and pama")
    parser.add_argument("--change-seeds", type=int, default=3, help="seeds of each change's variant")
    parser.add_argument("--minutes", type=int, default=40_000)
    parser.add_argument("--eval-every", type=int, default=8_000)
    parser.add_argument("--only", default="", help="semicolon-separated variant names (default: all)")
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args(argv)
    table = variants()
    names = [n.strip() for n in args.only.split(";") if n.strip()] or list(table)
    unknown = [n for n in names if n not in table]
    if unknown:
        print(f"--only: unknown variants {unknown}; allowed: {', '.join(table)}", file=sys.stderr)
        return 2
    console = Console(stderr=True)
    jobs = build_jobs(names, args.seeds, args.change_seeds, args.minutes, args.eval_every)
    if args.report_only:
        from sb3_wsis.reproduce.jobs import stored_outcomes

        outcomes = stored_outcomes(jobs, args.out)
    else:

        def on_event(key: str, outcome: Outcome) -> None:
            console.print(f"{outcome.status:>7} {key} ({outcome.seconds:.0f} s) {outcome.error or ''}")

        outcomes = run_jobs(jobs, args.out, workers=args.jobs, on_event=on_event)
    text = report(outcomes, names, args.seeds, args.change_seeds)
    args.out.mkdir(parents=True, exist_ok=True)
    command = (
        f"python scripts/ablation.py --out {args.out} --seeds {args.seeds} "
        f"--change-seeds {args.change_seeds} --minutes {args.minutes}"
    )
    (args.out / "ablation.md").write_text(f"Made by `{command}`\n\n{text}")
    print(text)
    return 0 if not any(o.status == "failed" for o in outcomes.values()) else 1


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    sys.exit(main())
