"""Experiment configs in the rl-zoo style, parsed safely.

A config file maps environment ids to hyperparameter entries, with ``default`` as the fallback
entry (rl-zoo's ``hyperparams/<algo>.yml``). The algorithm fixes the environment id:
``ddpg`` trains on ``sb3_wsis/WSIS-v0`` (the seed's single-agent baseline), ``ma_ddpg`` and
``pama_ddpg`` on ``sb3_wsis/WSISLower-v0`` with the learned upper agent inside (the bi-level
trainer). An entry holds:

- rl-zoo keys: ``n_timesteps``, ``policy``, ``policy_kwargs`` (a YAML mapping, never a string to
  evaluate), ``learning_rate`` (a number or ``lin_<number>``), ``buffer_size``,
  ``learning_starts``, ``batch_size``, ``tau``, ``gamma``, ``train_freq``, ``gradient_steps``,
  ``noise_type`` (``normal`` or ``ornstein-uhlenbeck``), ``noise_std``, ``env_kwargs``
  (``config``: a preset name or a YAML path relative to the config file; ``config_overrides``:
  dotted keys), ``eval_freq``, ``eval_at_start``, ``n_eval_episodes``, ``save_freq``,
  ``log_interval``, ``device``;
- PAMA-DDPG keys: ``actor_learning_rate`` (the seed has 1e-4 for the actor, 1e-2 for the
  critic), ``omega_u``, ``omega_f`` (Eq. 38), ``save_replay_buffer``, ``keep_checkpoints``,
  ``algo``, ``torch_threads`` (``torch.set_num_threads`` for the run; 1 is fastest on small
  shared CPUs, docs/learning.md), and for the two-agent algorithms ``centralised`` and the per-agent sections
  ``upper:`` / ``lower:`` that override the shared keys for one agent.

Shared keys apply to both agents, except: ``omega_u``/``omega_f`` belong to the battery agent;
``gamma`` and ``learning_starts`` are per minute, and the upper agent, which decides every ``f``
minutes, gets ``gamma ** f`` and ``ceil(learning_starts / f)`` unless its section says
otherwise. Values are read with :mod:`sb3_wsis.common.yaml_io` (safe, no duplicate keys) and
checked by the validator of the system config (:mod:`sb3_wsis.common.validation`, pydantic)
against the keys declared below: an unknown key, a wrong type or an out-of-range value raises
:class:`~sb3_wsis.errors.ConfigError` naming it.
"""

from __future__ import annotations

import copy
import difflib
import functools
import math
import re
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import torch as th
from pydantic import (
    AfterValidator,
    BeforeValidator,
    Discriminator,
    PlainValidator,
    Strict,
    Tag,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    ValidatorFunctionWrapHandler,
    WrapValidator,
    with_config,
)
from stable_baselines3.common.utils import LinearSchedule
from typing_extensions import TypedDict  # pydantic reads typing's TypedDict only from Python 3.12

from sb3_wsis.common.activations import ACTIVATIONS
from sb3_wsis.common.validation import CONFIG, Allowed, Flag, Integer, Number, Text, first_problem, type_words
from sb3_wsis.common.yaml_io import load_yaml_file, load_yaml_text
from sb3_wsis.controllers.residual import ResidualSpec
from sb3_wsis.envs.base import resolve_config
from sb3_wsis.errors import ConfigError
from sb3_wsis.hierarchical.agents import MODEL_KEYS, AgentSettings
from sb3_wsis.hierarchical.noise import NOISE_TYPES
from sb3_wsis.hierarchical.shaping import SocShaping
from sb3_wsis.policies.pinn_ddpg import PHYSICS_LOSSES, PINNDDPG
from sb3_wsis.system.config import PRESETS, WSISConfig

#: Algorithm name to (environment id, kind).
ALGOS = {
    "ddpg": ("sb3_wsis/WSIS-v0", "joint"),
    "ma_ddpg": ("sb3_wsis/WSISLower-v0", "bilevel"),
    "pama_ddpg": ("sb3_wsis/WSISLower-v0", "bilevel"),
    "pama_ddpg_plus": ("sb3_wsis/WSISLower-v0", "bilevel"),
}
#: Keys only an ``upper:``/``lower:`` section may hold (they describe one agent's problem).
SECTION_KEYS = ("residual", "soc_shaping")
#: Keys that configure one agent (shared, or in an ``upper:``/``lower:`` section), as
#: ``_AgentKeys`` declares them.
AGENT_KEYS = ("policy", *(k for k in MODEL_KEYS if k != "device"), "noise_type", "noise_std")
#: Keys that configure the run.
RUN_KEYS = (
    "algo",
    "n_timesteps",
    "env_kwargs",
    "eval_freq",
    "eval_at_start",
    "n_eval_episodes",
    "save_freq",
    "save_replay_buffer",
    "keep_checkpoints",
    "log_interval",
    "centralised",
    "device",
    "torch_threads",
    "upper",
    "lower",
)
#: rl-zoo keys this project does not take, and why.
UNSUPPORTED = {
    "normalize": "the environments already normalise observations with documented scales",
    "n_envs": "the bi-level trainer plays one plant; a second one would change Algorithm 1",
    "frame_stack": "the observations are Markov with the state of charge",
    "env_wrapper": "wrappers are not configurable here",
    "vec_env_wrapper": "wrappers are not configurable here",
    "callback": "callbacks are not configurable here",
    "replay_buffer_class": "the replay buffer follows the observation space",
    "use_sde": "DDPG is deterministic",
}
_OPTIMIZERS = ("Adam", "AdamW")


def _unknown(key: str, allowed: Sequence[str], where: str) -> ConfigError:
    if key in UNSUPPORTED:
        return ConfigError(f"{where} key '{key}': not supported ({UNSUPPORTED[key]})")
    close = difflib.get_close_matches(key, list(allowed), n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return ConfigError(f"{where} key '{key}': unknown{hint}; allowed: {', '.join(allowed)}")


def _device(value: Any) -> str:
    # Checked here: torch would refuse it only when the first agent is built, in a traceback.
    if not isinstance(value, str) or re.fullmatch(r"cpu|cuda|cuda:\d+|mps|auto", value) is None:
        raise ConfigError(
            f"hyperparameter 'device': must be cpu, cuda, cuda:N, mps or auto, got {str(value)[:100]!r}"
        )
    return value


def _linear(value: Any, handler: ValidatorFunctionWrapHandler, info: ValidationInfo) -> Any:
    """rl-zoo's ``lin_<rate>``: a rate falling linearly to 0 over the training; else a number."""
    if not (isinstance(value, str) and value.startswith("lin_")):
        return handler(value)
    try:
        start = float(value[4:])
    except ValueError:
        start = float("nan")
    if not (math.isfinite(start) and start > 0):
        raise ConfigError(
            f"hyperparameter '{info.field_name}': 'lin_<rate>' needs a positive rate, got {value!r}"
        )
    return LinearSchedule(start, 0.0, 1.0)


def _one_of(choices: Collection[str]) -> AfterValidator:
    def check(value: str) -> str:
        if value not in choices:
            raise ValueError(value)  # the key's Allowed says what is
        return value

    return AfterValidator(check)


def _net_arch(value: Any) -> list[int] | dict[str, list[int]]:
    def layers(v: Any, where: str) -> list[int]:
        if not isinstance(v, list) or not all(
            isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in v
        ):
            raise ConfigError(f"hyperparameter '{where}': must be a list of positive layer sizes, got {v!r}")
        return list(v)

    if isinstance(value, Mapping):
        if set(value) != {"pi", "qf"}:
            raise ConfigError(
                f"hyperparameter 'policy_kwargs.net_arch': a mapping needs keys pi and qf, got {value!r}"
            )
        return {
            "pi": layers(value["pi"], "policy_kwargs.net_arch.pi"),
            "qf": layers(value["qf"], "policy_kwargs.net_arch.qf"),
        }
    return layers(value, "policy_kwargs.net_arch")


def _activation(value: Any) -> type:
    if isinstance(value, str):
        name = value.rsplit(".", 1)[-1]
        for candidate, cls in ACTIVATIONS.items():
            if candidate.lower() == name.lower():
                return cls
    raise ValueError(value)  # the key's Allowed says what is


def _optimizer(value: Any) -> type:
    if value not in _OPTIMIZERS:
        raise ValueError(value)  # the key's Allowed says what is
    optimizer: type = getattr(th.optim, value)
    return optimizer


def _plain_values(value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping) or not all(
        isinstance(x, bool | int | float | str | type(None)) for x in value.values()
    ):
        raise ConfigError(
            "hyperparameter 'policy_kwargs.optimizer_kwargs': must be a mapping of plain values, "
            f"got {value!r}"
        )
    return dict(value)


def _train_freq_form(value: Any) -> Any:
    if isinstance(value, list | tuple) and not (len(value) == 2 and value[1] in ("step", "episode")):
        raise ConfigError(
            f"hyperparameter 'train_freq': must be an integer or [n, step|episode], got {value!r}"
        )
    return value


def _train_freq_shape(value: Any) -> str:
    return "pair" if isinstance(value, list | tuple) else "n"


#: Module prefixes rl-zoo3's ``policy_kwargs`` strings name classes under.
_CLASS_PREFIXES = ("nn", "th.nn", "torch.nn", "th.optim", "torch.optim")


def policy_kwargs_string(text: str) -> dict[str, Any]:
    """rl-zoo3's string ``policy_kwargs`` (``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"``)
    as the YAML mapping, read without evaluating it.

    Accepted: a ``dict(...)`` call with keyword arguments or a ``{...}`` literal, whose values are
    literals (numbers, strings, lists, dicts) or class names under ``nn.``/``th.nn.``/
    ``torch.nn.``/``th.optim.`` (which become their names, as in the YAML form).

    :raise ConfigError: anything else (names what is allowed).
    """
    import ast

    def bad(detail: str) -> ConfigError:
        return ConfigError(
            f"hyperparameter 'policy_kwargs': {text!r} {detail}; a string is read, never evaluated: "
            "give dict(key=value, ...) of literals and nn.<activation> names, or a YAML mapping, e.g. "
            "'policy_kwargs: {net_arch: [64, 64], activation_fn: ReLU}'"
        )

    def value(node: ast.expr) -> Any:
        if isinstance(node, ast.Attribute):
            dotted = ast.unparse(node.value)
            if dotted in _CLASS_PREFIXES:
                return node.attr
            raise bad(f"names '{ast.unparse(node)}'")
        if isinstance(node, ast.Call) and ast.unparse(node.func) == "dict" and not node.args:
            return {kw.arg: value(kw.value) for kw in node.keywords if kw.arg is not None}
        if isinstance(node, ast.Dict):
            return {value(k): value(v) for k, v in zip(node.keys, node.values, strict=True) if k is not None}
        if isinstance(node, ast.List | ast.Tuple):
            return [value(v) for v in node.elts]
        try:
            return ast.literal_eval(node)
        except ValueError:
            raise bad(f"holds '{ast.unparse(node)}'") from None

    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise bad("is not Python syntax") from None
    out = value(tree.body)
    if not isinstance(out, dict):
        raise bad("is not a dict")
    return out


def _policy_kwargs_mapping(value: Any) -> Any:
    return policy_kwargs_string(value) if isinstance(value, str) else value


# -- the keys of an entry, as pydantic validates them -------------------------------------------
#: An integer >= 1, >= 0.
Count = Annotated[Integer, Allowed(ge=1, noun="an integer")]
Steps = Annotated[Integer, Allowed(ge=0, noun="an integer")]
#: A learning rate: a number in (0, 10], or ``lin_<rate>`` (which becomes a ``LinearSchedule``).
Rate = Annotated[Number, Allowed(gt=0.0, le=10.0, noun="a number"), WrapValidator(_linear)]
#: A noise scale or a loss weight.
Scale = Annotated[Number, Allowed(ge=0.0, le=10.0, noun="a number")]
Fraction = Annotated[Number, Allowed(ge=0.0, le=1.0, noun="a number")]
Weight = Annotated[Number, Allowed(ge=0.0, le=1e6, noun="a number")]
Keys = Annotated[list[Text], Strict(), Allowed(text="a list of keys")]


@with_config(CONFIG)
class _PolicyKwargs(TypedDict, total=False):
    """``policy_kwargs``; names become the classes they name."""

    net_arch: Annotated[list[int] | dict[str, list[int]], PlainValidator(_net_arch)]
    activation_fn: Annotated[type, PlainValidator(_activation), Allowed(text=f"one of {sorted(ACTIVATIONS)}")]
    n_critics: Count
    optimizer_class: Annotated[type, PlainValidator(_optimizer), Allowed(text=f"one of {_OPTIMIZERS}")]
    optimizer_kwargs: Annotated[dict[str, Any], PlainValidator(_plain_values)]
    share_features_extractor: Flag
    actor_keys: Keys
    critic_keys: Keys


@with_config(CONFIG)
class _AgentKeys(TypedDict, total=False):
    """The keys of one agent (:data:`AGENT_KEYS`), shared or in its section."""

    policy: Annotated[
        Text, _one_of(PINNDDPG.policy_aliases), Allowed(text=f"one of {sorted(PINNDDPG.policy_aliases)}")
    ]
    learning_rate: Rate
    actor_learning_rate: Rate | None
    buffer_size: Count
    learning_starts: Steps
    batch_size: Count
    tau: Annotated[Number, Allowed(gt=0.0, le=1.0, noun="a number")]
    # 0 is allowed: the upper agent's problem is close to a contextual bandit (docs/learning.md).
    gamma: Fraction
    train_freq: Annotated[
        Annotated[Count, Tag("n")] | Annotated[tuple[Count, Text], Tag("pair")],
        Discriminator(_train_freq_shape),
        BeforeValidator(_train_freq_form),
    ]
    gradient_steps: Annotated[Integer, Allowed(ge=-1, noun="an integer", unit="(-1: one per step)")]
    omega_u: Weight
    omega_f: Weight
    physics_loss: Annotated[Text, _one_of(PHYSICS_LOSSES), Allowed(text=f"one of {list(PHYSICS_LOSSES)}")]
    policy_delay: Count
    target_policy_noise: Scale
    target_noise_clip: Scale
    action_l2: Scale
    flush_denormals: Flag
    policy_kwargs: Annotated[_PolicyKwargs, BeforeValidator(_policy_kwargs_mapping)]
    noise_type: (
        Annotated[Text, _one_of(NOISE_TYPES), Allowed(text=f"one of {list(NOISE_TYPES)} or null")] | None
    )
    noise_std: Scale


@with_config(CONFIG)
class _SectionKeys(_AgentKeys, total=False):
    """The keys of an ``upper:``/``lower:`` section: an agent's, and its problem's."""

    residual: Any  # ResidualSpec.from_mapping checks it, knowing the level
    soc_shaping: Any  # SocShaping.from_mapping checks it


@with_config(CONFIG)
class _RunKeys(TypedDict, total=False):
    """The keys of :data:`RUN_KEYS` that hold a value (not a section or the algorithm)."""

    n_timesteps: Count
    eval_freq: Steps
    eval_at_start: Flag
    n_eval_episodes: Count
    save_freq: Steps
    save_replay_buffer: Flag
    keep_checkpoints: Count | None
    log_interval: Count
    centralised: Flag
    device: Annotated[str, PlainValidator(_device)]
    torch_threads: Count | None


@functools.cache
def _adapter(schema: Any) -> TypeAdapter[Any]:
    return TypeAdapter(schema)


def _validated(schema: Any, data: Mapping[str, Any], where: str) -> dict[str, Any]:
    """``data`` as ``schema`` validates it; its first problem as one message.

    :param where: what an unknown key at the top is a key of (``config``, ``upper``, ``lower``).
    """
    try:
        return dict(_adapter(schema).validate_python(data))
    except ValidationError as exc:
        problem = first_problem(exc, schema, data)
    if problem.error is not None:
        raise problem.error from None
    if problem.kind == "unknown":
        section, _, key = problem.key.rpartition(".")
        raise _unknown(key, problem.names, section or where)
    allowed = problem.allowed.words() if problem.allowed is not None else type_words(problem.annotation)
    raise ConfigError(f"hyperparameter '{problem.key}': must be {allowed}, got {problem.held!r}")


def parse_policy_kwargs(value: Any) -> dict[str, Any]:
    """Check ``policy_kwargs`` (a YAML mapping, or rl-zoo3's string form) and turn names into classes.

    :param value: the mapping (or string, :func:`policy_kwargs_string`) from the config.
    :return: keyword arguments for the SB3 policy.
    """
    kwargs: dict[str, Any] = _validated(_AgentKeys, {"policy_kwargs": value}, "config")["policy_kwargs"]
    return kwargs


def parse_agent(entry: Mapping[str, Any], where: str, role: str | None = None) -> AgentSettings:
    """An agent's :class:`AgentSettings` from its keys (all optional).

    :param entry: the agent's keys (see :data:`AGENT_KEYS`; with ``role``, also
        :data:`SECTION_KEYS`).
    :param where: where they come from, for messages.
    :param role: ``upper`` or ``lower`` when the keys include that agent's section.
    """
    keys = _validated(_AgentKeys if role is None else _SectionKeys, entry, where)
    extra: dict[str, Any] = {}
    if role is not None:
        extra["residual"] = ResidualSpec.from_mapping(keys.get("residual"), role, f"{role}.residual")
        extra["soc_shaping"] = SocShaping.from_mapping(keys.get("soc_shaping"), f"{role}.soc_shaping")
        if role == "upper" and extra["soc_shaping"].active:
            raise ConfigError(
                "upper.soc_shaping: the state-of-charge shaping is the battery agent's (lower:)"
            )
    return AgentSettings(
        policy=keys.get("policy", "MlpPolicy"),
        model_kwargs={k: v for k, v in keys.items() if k in MODEL_KEYS},
        noise_type=keys.get("noise_type"),
        noise_std=keys.get("noise_std", 0.0),
        **extra,
    )


@dataclass
class Experiment:
    """A parsed experiment: what ``wsis train`` runs.

    :param algo: ``ddpg``, ``ma_ddpg`` or ``pama_ddpg``.
    :param env_id: the environment id it trains on.
    :param entry: the hyperparameters as plain YAML (what ``config.yml`` records).
    :param agents: settings per role (``joint``, or ``upper`` and ``lower``).
    :param config: the resolved system config.
    :param source: the config file.
    """

    algo: str
    env_id: str
    entry: dict[str, Any]
    agents: dict[str, AgentSettings]
    config: WSISConfig
    source: Path | None = None
    run: dict[str, Any] = field(default_factory=dict)

    @property
    def kind(self) -> str:
        """``joint`` or ``bilevel``."""
        return ALGOS[self.algo][1]

    @property
    def env_name(self) -> str:
        """The environment id as a file name (rl-zoo: slashes become dashes)."""
        return self.env_id.replace("/", "-")

    @property
    def n_timesteps(self) -> int:
        """Training budget (lower steps for the bi-level algorithms, decisions for ddpg)."""
        return int(self.run["n_timesteps"])


def parse_param(item: str) -> tuple[str, Any]:
    """A ``key:value`` override; the value is read as YAML (``1e-3``, ``[64, 64]``, ``{a: 1}``)."""
    key, sep, raw = item.partition(":")
    if not sep or not key:
        raise ConfigError(f"-params '{item}': must be key:value, e.g. learning_rate:0.001")
    value = load_yaml_text(raw, f"-params '{item[:200]}': the value")
    return key.strip(), value


def apply_params(entry: dict[str, Any], params: Sequence[str]) -> dict[str, Any]:
    """Apply ``-params`` overrides: dotted keys reach into ``upper``, ``lower``, ``policy_kwargs``
    and ``env_kwargs`` (``env_kwargs.config_overrides.<dotted config key>``), and into an agent's
    ``residual`` and ``soc_shaping`` (``lower.residual.scale``).

    :param entry: the config entry (not modified).
    :param params: ``key:value`` strings.
    :return: the overridden copy.
    """
    out = copy.deepcopy(entry)
    for item in params:
        key, value = parse_param(item)
        set_override(out, key, value, item)
    return out


def set_override(entry: dict[str, Any], key: str, value: Any, item: str | None = None) -> None:
    """Set one override in ``entry``, in place, routing a dotted key as :func:`apply_params` does.

    :param entry: the config entry (modified).
    :param key: the key as ``-params`` spells it (``lower.residual.scale``).
    :param value: the value, already read (a number, a string, a list, a mapping).
    :param item: the ``-params`` text it came from, for messages (default: ``key``).
    :raise ConfigError: a dotted key that reaches nowhere.
    """
    item = key if item is None else item
    node = entry
    head, _, rest = key.partition(".")
    while rest and head in ("upper", "lower"):
        if node.get(head) is None:  # absent, or an empty section (`lower:` in YAML)
            node[head] = {}
        node = node[head]
        head, _, rest = rest.partition(".")
    if not rest:
        node[head] = value
    elif head == "policy_kwargs":
        node.setdefault("policy_kwargs", {})[rest] = value
    elif head in SECTION_KEYS and node is not entry:
        # One key of the mapping: the others (a residual's base, a shaping's soc_ref) stay.
        section = node.get(head)
        node[head] = {**(section if isinstance(section, Mapping) else {}), rest: value}
    elif head == "env_kwargs":
        sub, _, dotted = rest.partition(".")
        kwargs = node.setdefault("env_kwargs", {})
        if sub == "config_overrides" and dotted:
            kwargs.setdefault("config_overrides", {})[dotted] = value
        else:
            kwargs[rest] = value
    else:
        raise ConfigError(
            f"-params '{item}': only upper., lower., policy_kwargs. and env_kwargs. keys may be dotted "
            f"(and upper./lower. {' and '.join(SECTION_KEYS)}.)"
        )


def read_entry(path: Path, env_id: str) -> dict[str, Any]:
    """The entry of ``env_id`` (else ``default``) in a config file."""
    if not path.is_file():
        raise ConfigError(f"config file '{path}': not found")
    data = load_yaml_file(path)
    if not isinstance(data, Mapping) or not data:
        raise ConfigError(f"config file '{path}': must map environment ids (or 'default') to hyperparameters")
    entry = data.get(env_id, data.get("default"))
    if entry is None:
        raise ConfigError(
            f"config file '{path}': no entry for '{env_id}' and no 'default' (has {list(data)})"
        )
    if not isinstance(entry, Mapping):
        raise ConfigError(f"config file '{path}': the entry of '{env_id}' must be a mapping")
    return dict(entry)


def _algo_of(path: Path, algo: str | None) -> str:
    """The algorithm: ``--algo``, else the entry's ``algo``, else the file name."""
    if algo is not None:
        return algo
    stem = path.stem.removesuffix("_quick")
    return stem


def _config_source(value: Any, base: Path | None) -> Any:
    if isinstance(value, str) and value not in PRESETS and base is not None:
        candidate = (base / value).resolve()
        if candidate.is_file():
            return str(candidate)
    return value


def load_experiment(
    path: str | Path | None,
    algo: str | None = None,
    params: Sequence[str] = (),
    entry: Mapping[str, Any] | None = None,
) -> Experiment:
    """Parse an experiment config (see the module docstring).

    :param path: the config file (``None`` with ``entry``).
    :param algo: the algorithm (default: the entry's ``algo``, else the file name's).
    :param params: ``-params`` overrides.
    :param entry: an already-read entry (e.g. a run's ``config.yml`` when resuming).
    :raise ConfigError: on any unknown key, wrong type or inconsistent value.
    """
    source = Path(path) if path is not None else None
    if entry is None:
        if source is None:
            raise ConfigError("train: give --config FILE (or --resume DIR)")
        # The algorithm decides the environment id, which picks the entry.
        raw_algo = algo
        if raw_algo is None:
            stem_algo = _algo_of(source, None)
            probe = read_entry(source, ALGOS.get(stem_algo, ("default", ""))[0])
            raw_algo = probe.get("algo", stem_algo)
        if raw_algo not in ALGOS:
            raise ConfigError(f"algo: must be one of {sorted(ALGOS)}, got {raw_algo!r} (give --algo)")
        entry = read_entry(source, ALGOS[raw_algo][0])
        algo = raw_algo
    entry = apply_params(dict(entry), params)
    file_algo = entry.get("algo")
    if algo is None:
        algo = file_algo
    if algo not in ALGOS:
        raise ConfigError(f"algo: must be one of {sorted(ALGOS)}, got {algo!r}")
    if file_algo is not None and file_algo != algo:
        raise ConfigError(
            f"--algo {algo}: the config entry is for '{file_algo}'; drop --algo or pick that file"
        )
    entry["algo"] = algo
    for key in entry:
        if key not in AGENT_KEYS and key not in RUN_KEYS:
            raise _unknown(str(key), (*RUN_KEYS, *AGENT_KEYS), "config")
    env_id, kind = ALGOS[algo]
    run = _parse_run(entry, kind, source.parent if source else None)
    config = resolve_config(run["config"], run["config_overrides"])
    agents = _parse_agents(entry, algo, kind, run)
    return Experiment(algo, env_id, entry, agents, config, source, run)


def _parse_run(entry: Mapping[str, Any], kind: str, base: Path | None) -> dict[str, Any]:
    env_kwargs = entry.get("env_kwargs", {}) or {}
    if not isinstance(env_kwargs, Mapping):
        raise ConfigError(f"hyperparameter 'env_kwargs': must be a mapping, got {env_kwargs!r}")
    for key in env_kwargs:
        if key not in ("config", "config_overrides"):
            why = (
                " (training plays the record's training pool and validates on its validation days; "
                "to train on your own wind CSV set env_kwargs.config_overrides.data.record: FILE.csv)"
                if key == "days"
                else ""
            )
            raise ConfigError(f"env_kwargs key '{key}': unknown{why}; allowed: config, config_overrides")
    overrides = env_kwargs.get("config_overrides", {}) or {}
    if not isinstance(overrides, Mapping):
        raise ConfigError(
            f"hyperparameter 'env_kwargs.config_overrides': must be a mapping, got {overrides!r}"
        )
    if kind == "joint" and ("upper" in entry or "lower" in entry or "centralised" in entry):
        raise ConfigError("ddpg is one agent: 'upper', 'lower' and 'centralised' belong to ma_ddpg/pama_ddpg")
    run = _validated(_RunKeys, {k: v for k, v in entry.items() if k in _RunKeys.__annotations__}, "config")
    return {
        "torch_threads": run.get("torch_threads"),
        "n_timesteps": run.get("n_timesteps"),
        "config": _config_source(env_kwargs.get("config"), base),
        "config_overrides": dict(overrides),
        "eval_freq": run.get("eval_freq", 0),
        "eval_at_start": run.get("eval_at_start", False),
        "n_eval_episodes": run.get("n_eval_episodes", 1),
        "save_freq": run.get("save_freq", 0),
        "save_replay_buffer": run.get("save_replay_buffer", False),
        "keep_checkpoints": run.get("keep_checkpoints"),
        "log_interval": run.get("log_interval", 1),
        "centralised": run.get("centralised", True),
        "device": run.get("device", "cpu"),
    }


def _parse_agents(
    entry: Mapping[str, Any], algo: str, kind: str, run: Mapping[str, Any]
) -> dict[str, AgentSettings]:
    shared = {k: v for k, v in entry.items() if k in AGENT_KEYS}
    device = {"device": run["device"]}
    if kind == "joint":
        agent = parse_agent(shared, "config")
        if agent.model_kwargs.get("omega_f", 0.0) > 0:
            raise ConfigError(
                "ddpg: omega_f must be 0 (the joint agent holds P_B for f minutes; "
                "the PINN term is the battery agent's)"
            )
        if agent.policy != "MlpPolicy":
            raise ConfigError(
                "ddpg: policy must be MlpPolicy (one agent has no other agent to centralise), "
                f"got {agent.policy!r}"
            )
        return {"joint": agent.with_kwargs(**device)}
    sections = {}
    for role in ("upper", "lower"):
        section = entry.get(role, {}) or {}
        if not isinstance(section, Mapping):
            raise ConfigError(
                f"hyperparameter '{role}': must be a mapping of that agent's keys, got {section!r}"
            )
        sections[role] = dict(section)
    # Per-minute and battery-only keys do not pass from the shared keys to the upper agent.
    upper_shared = {
        k: v for k, v in shared.items() if k not in ("gamma", "learning_starts", "omega_u", "omega_f")
    }
    upper = parse_agent({**upper_shared, **sections["upper"]}, "upper", role="upper")
    lower = parse_agent({**shared, **sections["lower"]}, "lower", role="lower")
    if upper.model_kwargs.get("omega_f", 0.0) > 0:
        raise ConfigError(
            "upper.omega_f: the physics term is the battery agent's power-smoothing residual; "
            "set lower.omega_f"
        )
    omega_f = lower.model_kwargs.get("omega_f", 0.0)
    if algo == "ma_ddpg" and omega_f > 0:
        raise ConfigError("ma_ddpg has no physics term (omega_f must be 0); PAMA-DDPG is algo pama_ddpg")
    if algo == "pama_ddpg" and omega_f <= 0:
        raise ConfigError("pama_ddpg needs omega_f > 0 (the PINN weight, Eq. 38); with 0 it is ma_ddpg")
    want = "CentralisedCriticPolicy" if run["centralised"] else "MlpPolicy"
    for role, agent in (("upper", upper), ("lower", lower)):
        if agent.policy != want:
            raise ConfigError(
                f"{role}.policy: with centralised={str(run['centralised']).lower()} the policy must be "
                f"{want}, got {agent.policy!r}"
            )
    return {"upper": upper.with_kwargs(**device), "lower": lower.with_kwargs(**device)}
