"""The runner and the run folder: metrics recomputed from records.csv alone equal metrics.json."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from sb3_wsis.controllers.base import BaseController, Team
from sb3_wsis.envs.days import DaySource
from sb3_wsis.evaluation.evaluate import evaluate, write_run
from sb3_wsis.physics import Farm, TurbineModel
from sb3_wsis.system.config import WSISConfig, preset

SHORT = {"episode.minutes": 240}


class Wiggle(BaseController):
    """Charges and discharges in a sine, so every battery term of the record is exercised."""

    level = "lower"
    name = "wiggle"

    def __init__(self) -> None:
        super().__init__()
        self.k = 0

    def act(self, obs):  # type: ignore[no-untyped-def]
        self.k += 1
        return np.array([np.sin(self.k / 7.0)], dtype=np.float32)


def independent_metrics(frame: pd.DataFrame, cfg: dict) -> dict[str, float]:
    """Metrics written from the seed's equations and the run's config.yml, nothing from sb3_wsis."""
    dt = 1 / 60
    price = cfg["grid"]["price"]
    k_deg = cfg["degradation"]["replacement_cost"] / (
        cfg["degradation"]["lifetime_throughput"] * cfg["degradation"]["round_trip_sqrt"]
    )
    p_g = frame["P_W"] - frame["P_B"]
    first_pw = frame["P_W"].iloc[0]
    p_fg = np.abs(np.diff(p_g.to_numpy(), prepend=first_pw))
    r, nu = cfg["grid"]["ramp_limit"], cfg["grid"]["nu"]
    p_vg = np.where(p_fg <= r, p_fg, r + nu * (p_fg - r))
    revenue = float((price * p_g * dt).sum())
    degradation = float((k_deg * np.maximum(-frame["P_B"], 0) * dt).sum())
    return {
        "revenue": revenue,
        "degradation_cost": degradation,
        "total_profit": revenue - degradation,
        "FS": float(p_fg.sum()),
        "VO": int((p_fg > r + 1e-6).sum()),
        "penalty": float(cfg["reward"]["beta1"] * p_vg.sum() + cfg["reward"]["beta2"] * frame["G_L"].sum()),
        "energy_mwh": float(frame["P_W"].sum() * dt),
    }


def test_metrics_recomputed_from_the_csv_equal_metrics_json(tmp_path: Path) -> None:
    cfg = preset("seed").replace(**SHORT)
    source = DaySource(cfg, "test")
    days = [source.get("moderate-2"), source.get("high")]
    ev = evaluate(cfg, days, lambda: Team(lower=Wiggle(), name="wiggle"))
    out = write_run(tmp_path / "run", ev)
    records = pd.read_csv(out / "records.csv")
    written = json.loads((out / "metrics.json").read_text())
    config = yaml.safe_load((out / "config.yml").read_text())
    assert set(records["day"]) == {"moderate-2", "high"}
    for day, frame in records.groupby("day"):
        ours = written["days"][day]
        theirs = independent_metrics(frame.reset_index(drop=True), config)
        for key, value in theirs.items():
            assert ours[key] == pytest.approx(value, rel=1e-9, abs=1e-6), key
        assert ours["discharge_mwh"] > 0  # the battery really worked


def test_farm_power_recomputed_from_the_written_coordinates(tmp_path: Path) -> None:
    cfg = preset("realistic").replace(**SHORT)
    ev = evaluate(cfg, [DaySource(cfg, "test").get("moderate-1")], lambda: Team(lower=Wiggle()))
    out = write_run(tmp_path / "run", ev)
    config = WSISConfig.from_dict(yaml.safe_load((out / "config.yml").read_text()))
    records = pd.read_csv(out / "records.csv")
    t = config.turbine
    model = TurbineModel(t.diameter, t.air_density, t.power_scale, 0.0, t.cut_in, t.cut_out, t.rated_power)
    farm = Farm.build(config.farm.x, config.farm.y, model, overlap=config.wake.overlap)
    n = config.n_turbines
    cmd = records[[f"alpha_command_{i}" for i in range(n)]].to_numpy()
    state = farm.evaluate(records["wind_speed"].to_numpy(), records["wind_direction"].to_numpy(), cmd)
    np.testing.assert_allclose(state.total, records["P_W"], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(state.alpha, records[[f"alpha_{i}" for i in range(n)]], atol=1e-9)


def test_relative_metrics_against_a_baseline(tmp_path: Path) -> None:
    cfg = preset("seed").replace(**SHORT)
    days = [DaySource(cfg, "test").get("high")]
    base = evaluate(cfg, days, lambda: Team(name="no-battery"))
    ev = evaluate(cfg, days, lambda: Team(lower=Wiggle(), name="wiggle"))
    ev.baselines["no-battery"] = base.per_day
    rel = ev.relative_to("no-battery")
    assert rel["high"]["energy_mwh"] == pytest.approx(1.0)
    assert rel["high"]["total_profit"] == pytest.approx(
        ev.per_day["high"]["total_profit"] / base.per_day["high"]["total_profit"]
    )
    assert "mean" in rel
