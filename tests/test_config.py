"""Configuration: presets, YAML round trips, and one clear message for each kind of mistake."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from sb3_wsis.cli import main
from sb3_wsis.common.yaml_io import load_yaml_text
from sb3_wsis.errors import ConfigError
from sb3_wsis.system.config import WSISConfig, dump_config, load_config, preset


def test_seed_preset_holds_table_1() -> None:
    c = preset("seed")
    assert (c.turbine.diameter, c.turbine.air_density, c.turbine.power_scale) == (100.0, 1.2, 0.95)
    assert c.wake.k == 0.08
    assert (c.battery.capacity, c.battery.eta_charge, c.battery.eta_discharge) == (6.0, 0.98, 0.98)
    assert (c.degradation.replacement_cost, c.degradation.lifetime_throughput) == (900.0, 1.344)
    assert c.degradation.round_trip_sqrt == 0.89
    assert (c.grid.price, c.grid.ramp_limit) == (300.0, 3.0)
    assert (c.reward.kappa, c.reward.beta1, c.reward.beta2) == (10.0, 5.0, 10.0)
    assert c.episode.f == 5
    assert c.turbine.rated_power is None
    assert c.data.turbulence == "none" and c.data.direction == "fixed"


def test_realistic_preset_is_a_real_plant() -> None:
    c = preset("realistic")
    assert c.turbine.rated_power == 2.5
    assert c.data.turbulence == "ar1" and c.data.direction == "measured"
    assert c.capacity == pytest.approx(15.0)


def test_row_coordinates_follow_orientation() -> None:
    xs, ys = preset("seed").farm.coordinates(100.0)
    assert xs == (0.0, 500.0, 1000.0, 1500.0, 2000.0, 2500.0)
    assert ys == (0.0,) * 6


def test_yaml_round_trip(tmp_path: Path) -> None:
    c = preset("realistic").replace(**{"battery.e_max": 5.0, "wake.combination": "linear"})
    path = tmp_path / "c.yml"
    dump_config(c, path)
    back = load_config(path)
    assert back == WSISConfig.from_dict(yaml.safe_load(path.read_text()), base=preset("realistic"))
    assert back.battery.e_max == 5.0 and back.wake.combination == "linear"
    assert back.farm.coordinates(100.0) == c.farm.coordinates(100.0)


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ({"battery": {"e_mx": 5.0}}, "'battery.e_mx': unknown key (did you mean 'e_max'?)"),
        ({"batery": {}}, "'batery': unknown key (did you mean 'battery'?)"),
        ({"battery": {"e_max": "five"}}, "'battery.e_max': must be a number, got 'five'"),
        ({"farm": {"n_turbines": 2.5}}, "'farm.n_turbines': must be an integer"),
        ({"wake": {"combination": "sum"}}, "'wake.combination': must be one of 'rss', 'linear', 'max'"),
        ({"battery": {"e_min": 5.5, "e_max": 5.4}}, "'battery.e_min': must be < e_max (5.4 MWh)"),
        ({"battery": {"e_max": 7.0}}, "'battery.e_max': must be <= capacity (6.0 MWh)"),
        ({"battery": {"eta_charge": 1.2}}, "'battery.eta_charge': must be in (0, 1]"),
        ({"grid": {"nu": 0.5}}, "'grid.nu': must be >= 1"),
        ({"farm": {"x": [0, 50], "y": [0, 0]}}, "turbines 0 and 1 are 50.0 m apart"),
        ({"farm": {"x": [0, 500]}}, "give both coordinate lists"),
        ({"turbine": {"cut_out": 2.0}}, "'turbine.cut_out': must be > cut_in"),
        ({"episode": {"f": 0}}, "'episode.f': must be an integer in [1, 120]"),
        ({"battery": 3}, "'battery': must be a mapping"),
        ({"preset": "fancy"}, "'preset': must be one of ['realistic', 'realistic-hifi', 'seed']"),
        ({"grid": {"price": float("nan")}}, "'grid.price': must be a finite number"),
        ({"battery": {"enabled": "yes"}}, "'battery.enabled': must be true or false"),
    ],
)
def test_bad_values_get_one_clear_message(data: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        WSISConfig.from_dict(data, base=preset("seed"))
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_bad_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "missing.yml")
    bad = tmp_path / "bad.yml"
    bad.write_text("battery: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)
    listy = tmp_path / "list.yml"
    listy.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="must hold a mapping"):
        load_config(listy)


def test_overrides_and_presets_by_name() -> None:
    c = load_config("seed", {"reward.beta1": 0.5})
    assert c.reward.beta1 == 0.5 and c.name == "seed"
    with pytest.raises(ConfigError, match=r"'reward\.betta1': unknown key"):
        load_config("seed", {"reward.betta1": 0.5})


def laughs(levels: int = 7) -> str:
    """A 'billion laughs' document: a few hundred bytes, 9**levels strings once expanded."""
    lines = ['l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, levels)]
    return "\n".join(lines) + f"\nbattery:\n  capacity: *l{levels - 1}\n"


def one_message(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err[:2000]
    return err


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        (
            "battery:\n  capacity: 8\n  e_min: 1\n  capacity: 80\n",
            ["key 'capacity' appears twice", "lines 2 and 4"],
        ),
        (
            "battery: {capacity: 8}\ngrid: {nu: 1}\nbattery: {capacity: 80}\n",
            ["key 'battery'", "lines 1 and 3"],
        ),
        ("battery:\n\tcapacity: 8\n", ["line 2, column 1", "a tab: YAML indents with spaces"]),
        ("battery: [1, 2\ngrid: 3\n", ["not valid YAML at line 2, column"]),
        (laughs(), ["expands to more than 100,000 values", "billion laughs"]),
        ("a: &a [1, *a]\n", ["refers to a node that contains it"]),
    ],
)
def test_a_config_file_is_strict_bounded_yaml(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, fragments: list[str]
) -> None:
    path = tmp_path / "system.yml"
    path.write_text(text)
    with pytest.raises(ConfigError) as refused:
        load_config(path)
    message = str(refused.value)
    assert message.startswith(f"config file '{path}': ") and "\n" not in message and len(message) < 400
    for fragment in fragments:
        assert fragment in message
    out = tmp_path / "run"
    assert (
        main(["eval", "--controller", "no-battery", "-c", str(path), "--days", "low", "--out", str(out)]) == 2
    )
    assert fragments[0] in one_message(capsys)
    assert not out.exists()


def test_merge_keys_may_be_overridden_and_messages_stay_short(tmp_path: Path) -> None:
    path = tmp_path / "merge.yml"
    path.write_text("base: &b {capacity: 8, e_min: 1}\n")
    assert load_yaml_text("a: &a {x: 1, y: 2}\nb:\n  <<: *a\n  x: 5\n", "t") == {
        "a": {"x": 1, "y": 2},
        "b": {"x": 5, "y": 2},
    }
    # A big value echoed in a message is cut: a list of 10,000 numbers is not printed whole.
    path.write_text(f"battery:\n  capacity: {list(range(10000))}\n")
    with pytest.raises(ConfigError, match="more characters") as refused:
        load_config(path)
    assert len(str(refused.value)) < 400


def test_plant_ambient_ti_is_a_number_or_record(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert preset("realistic-hifi").plant.ambient_ti == 0.1  # every preset keeps its number
    record = preset("realistic-hifi").replace(**{"plant.ambient_ti": "record"})
    assert record.plant.ambient_ti == "record"
    path = tmp_path / "record.yml"
    dump_config(record, path)
    assert load_config(path).plant == record.plant
    for value, fragment in [
        ("Record", "config key 'plant.ambient_ti': must be a number or one of 'record', got 'Record'"),
        (0.6, "config key 'plant.ambient_ti': must be in (0, 0.5] or 'record', got 0.6"),
        (-0.1, "config key 'plant.ambient_ti': must be in (0, 0.5] or 'record', got -0.1"),
        (None, "config key 'plant.ambient_ti': must be a number or one of 'record', got None"),
    ]:
        with pytest.raises(ConfigError) as refused:
            preset("realistic-hifi").replace(**{"plant.ambient_ti": value})
        assert str(refused.value) == fragment
    # On the command line: one message, exit code 2, nothing written.
    bad = tmp_path / "bad.yml"
    bad.write_text("preset: realistic-hifi\nplant:\n  ambient_ti: measured\n")
    out = tmp_path / "run"
    argv = ["eval", "--controller", "no-battery", "-c", str(bad), "--days", "low", "--out", str(out)]
    assert main(argv) == 2
    assert "'plant.ambient_ti': must be a number or one of 'record', got 'measured'" in one_message(capsys)
    assert not out.exists()
