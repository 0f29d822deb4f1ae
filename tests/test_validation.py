"""The one validator of user configs (sb3_wsis.common.validation) and what it says."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated, Any, get_type_hints

import pytest
from pydantic import TypeAdapter, ValidationError, with_config
from typing_extensions import TypedDict

from sb3_wsis.common.validation import CONFIG, Allowed, Flag, Integer, Number, Text, first_problem
from sb3_wsis.errors import ConfigError
from sb3_wsis.hierarchical.agents import MODEL_KEYS
from sb3_wsis.system.config import BatteryConfig, preset
from sb3_wsis.training import zoo


@pytest.mark.parametrize(
    ("allowed", "words"),
    [
        (Allowed(gt=0, lt=3, unit="kg/m^3"), "in (0, 3) kg/m^3"),
        (Allowed(ge=-45, le=45, unit="degrees"), "in [-45, 45] degrees"),
        (Allowed(gt=0, unit="MWh"), "> 0 MWh"),
        (Allowed(ge=1, noun="an integer"), "an integer >= 1"),
        (Allowed(le=5), "<= 5"),
        (Allowed(gt=0.0, le=10.0, noun="a number"), "a number in (0.0, 10.0]"),
        (Allowed(ge=0, text="a non-negative integer"), "a non-negative integer"),
    ],
)
def test_bounds_are_said_in_words(allowed: Allowed, words: str) -> None:
    assert allowed.words() == words


def test_pydantic_applies_the_bounds_and_the_leaves_are_strict() -> None:
    positive = TypeAdapter(Annotated[Number, Allowed(gt=0)])
    assert positive.validate_python(2) == 2.0 and isinstance(positive.validate_python(2), float)
    for bad in (0, -1.5, True, "1", float("nan")):
        with pytest.raises(ValidationError):
            positive.validate_python(bad)
    integer = TypeAdapter(Integer)
    assert integer.validate_python(3.0) == 3 and isinstance(integer.validate_python(3.0), int)
    for bad in (2.5, True, "3"):
        with pytest.raises(ValidationError):
            integer.validate_python(bad)
    with pytest.raises(ValidationError):
        TypeAdapter(Flag).validate_python(1)
    with pytest.raises(ValidationError):
        TypeAdapter(Text).validate_python(3)


@with_config(CONFIG)
class _Keys(TypedDict, total=False):
    count: Annotated[Integer, Allowed(ge=1, noun="an integer")]
    rate: Annotated[Number, Allowed(gt=0.0, le=1.0, noun="a number")]
    flag: Flag


def _first(data: dict[str, Any]) -> Any:
    with pytest.raises(ValidationError) as refused:
        TypeAdapter(_Keys).validate_python(data)
    return first_problem(refused.value, _Keys, data)


def test_the_first_problem_is_a_wrong_type_then_a_range_each_in_the_order_written() -> None:
    # Out of range first in the file, a wrong type second: the type is named (as before).
    problem = _first({"count": 0, "flag": "yes"})
    assert (problem.key, problem.kind, problem.value) == ("flag", "type", "yes")
    # Two of a kind: the one written first, whatever the order of the declaration.
    assert _first({"flag": 1, "count": "x"}).key == "flag"
    assert _first({"rate": 5, "count": 0}).key == "rate"
    # An unknown key names the keys there are.
    problem = _first({"count": 2, "cuont": 1})
    assert (problem.key, problem.kind, problem.names) == ("cuont", "unknown", ("count", "rate", "flag"))


def test_a_value_out_of_range_is_shown_as_its_key_holds_it() -> None:
    problem = _first({"rate": 2})
    assert (problem.kind, problem.held, problem.allowed) == (
        "range",
        2.0,
        Allowed(gt=0.0, le=1.0, noun="a number"),
    )
    assert _first({"count": 0.0}).held == 0


def test_the_zoo_declares_every_key_it_documents() -> None:
    assert tuple(get_type_hints(zoo._AgentKeys)) == zoo.AGENT_KEYS
    assert set(zoo.AGENT_KEYS) - {"policy", "noise_type", "noise_std"} == set(MODEL_KEYS) - {"device"}
    assert set(get_type_hints(zoo._SectionKeys)) - set(zoo.AGENT_KEYS) == set(zoo.SECTION_KEYS)
    assert set(get_type_hints(zoo._RunKeys)) == set(zoo.RUN_KEYS) - {"algo", "env_kwargs", "upper", "lower"}


def test_a_list_where_a_name_belongs_is_one_message_not_a_traceback(tmp_path: Path) -> None:
    # The hand-written check tested `value in dict`, and a list raised TypeError (unhashable).
    path = tmp_path / "ddpg.yml"
    path.write_text("default: {algo: ddpg, policy: [MlpPolicy]}\n")
    with pytest.raises(
        ConfigError, match=r"^hyperparameter 'policy': must be one of \[.*got \['MlpPolicy'\]$"
    ):
        zoo.load_experiment(path)


def test_a_config_made_by_dataclasses_replace_is_checked() -> None:
    seed = preset("seed")
    with pytest.raises(ValueError, match=r"'battery\.e_max': must be <= capacity \(6\.0 MWh\), got 7\.0"):
        dataclasses.replace(seed, battery=BatteryConfig(e_max=7.0))
    with pytest.raises(ValueError, match="greater than 0"):
        dataclasses.replace(seed.battery, capacity=0.0)
