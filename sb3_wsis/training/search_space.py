"""The search space of ``wsis tune``: which keys of a zoo config each learned method tunes, and where.

Every :class:`Dimension` is one key as ``wsis train -params`` spells it (``learning_rate``,
``lower.omega_f``, ``lower.residual.scale``, ``env_kwargs.config_overrides.reward.beta1``), so a
trial is the base config with ``-params key:value ...`` applied, and Optuna's parameter names
are those keys. Shared agent keys reach both agents of the bi-level methods, as in the configs.

The groups (docs/tuning.md has the table, which ``tests/test_tune.py`` checks against this
module):

- optimisation: the critics' and the actors' learning rates (the seed's Table 1 gives 1e-2 and
  1e-4), the batch size and the target networks' ``tau``;
- exploration: the noise process and its standard deviation (in units of the [-1, 1] action);
- the reward's penalty weights ``beta1`` (violation ``P_VG``) and ``beta2`` (battery safety
  ``G_L``), Eq. (28): the trial trains on its weights, and is scored at the base config's
  (``wsis tune`` compares trials at one set of weights, else a trial would win by penalising
  less);
- PAMA-DDPG's PINN weight ``omega_f`` (Eq. 38), the battery agent's (``ma_ddpg`` has none);
- for ``pama_ddpg_plus``, its learning-quality keys (docs/configuration.md): both residual
  ranges, the PINN term's form, the battery agent's action penalty and state-of-charge shaping,
  and TD3's delayed actor updates and target smoothing.

The ranges bracket the values the project's configs and ablation (docs/learning.md) use.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, Protocol

#: Prefix of the config overrides in a key (the system config's dotted keys follow it).
OVERRIDES = "env_kwargs.config_overrides."


class SuggestsValues(Protocol):
    """The part of ``optuna.Trial`` a dimension uses."""

    def suggest_float(self, name: str, low: float, high: float, *, log: bool = False) -> float: ...

    def suggest_int(self, name: str, low: int, high: int) -> int: ...

    def suggest_categorical(self, name: str, choices: Any) -> Any: ...


@dataclass(frozen=True)
class Dimension:
    """One tuned key.

    :param key: the key as ``-params`` spells it (Optuna's parameter name).
    :param kind: ``float``, ``int`` or ``categorical``.
    :param low: the lowest value (``float``/``int``).
    :param high: the highest value (``float``/``int``).
    :param log: draw a float on a log scale.
    :param choices: the values of a categorical dimension.
    :param what: what the key sets, for the table.
    :param default: the key's value when a config does not set it (``None``: a config must).
    """

    key: str
    kind: Literal["float", "int", "categorical"]
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    choices: tuple[Any, ...] = ()
    what: str = ""
    default: Any = None

    def contains(self, value: Any) -> bool:
        """Whether ``value`` is a value of this dimension (``wsis tune`` can enqueue it)."""
        if self.kind == "categorical":
            return any(value == c and type(value) is type(c) for c in self.choices)
        if isinstance(value, bool) or not isinstance(value, int | float):
            return False
        if self.kind == "int" and not float(value).is_integer():
            return False
        return self.low <= value <= self.high

    def suggest(self, trial: SuggestsValues) -> Any:
        """The trial's value of this key."""
        if self.kind == "float":
            return trial.suggest_float(self.key, self.low, self.high, log=self.log)
        if self.kind == "int":
            return trial.suggest_int(self.key, int(self.low), int(self.high))
        return trial.suggest_categorical(self.key, list(self.choices))

    def describe(self) -> str:
        """The range in words (``log-uniform in [0.0001, 0.01]``)."""
        if self.kind == "categorical":
            return "one of " + ", ".join(str(c) for c in self.choices)
        if self.kind == "int":
            return f"integer in [{int(self.low)}, {int(self.high)}]"
        scale = "log-uniform" if self.log else "uniform"
        return f"{scale} in [{self.low:g}, {self.high:g}]"

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping (what a study records, so that joining processes search the same space)."""
        return {
            "key": self.key,
            "kind": self.kind,
            "low": self.low,
            "high": self.high,
            "log": self.log,
            "choices": list(self.choices),
        }


_OPTIMISATION = (
    Dimension("learning_rate", "float", 1e-4, 3e-2, log=True, what="the critics' learning rate"),
    Dimension("actor_learning_rate", "float", 1e-5, 1e-3, log=True, what="the actors' learning rate"),
    Dimension("batch_size", "categorical", choices=(32, 64, 128, 256), what="minibatch size"),
    Dimension("tau", "float", 1e-3, 2e-2, log=True, what="soft update of the target networks"),
)
_EXPLORATION = (
    Dimension(
        "noise_type", "categorical", choices=("normal", "ornstein-uhlenbeck"), what="exploration noise"
    ),
    Dimension("noise_std", "float", 0.02, 0.5, log=True, what="its standard deviation (action units)"),
)
_REWARD = (
    Dimension(
        OVERRIDES + "reward.beta1", "float", 0.5, 20.0, log=True, what="weight of P_VG in the reward (Eq. 28)"
    ),
    Dimension(
        OVERRIDES + "reward.beta2", "float", 1.0, 50.0, log=True, what="weight of G_L in the reward (Eq. 28)"
    ),
)
_PINN = (Dimension("lower.omega_f", "float", 1e-3, 1.0, log=True, what="PINN weight (Eq. 38)"),)
_LEARNING_QUALITY = (
    Dimension(
        "lower.residual.scale", "float", 0.25, 2.0, what="battery correction range (MW) on the ramp limiter"
    ),
    Dimension(
        "upper.residual.scale",
        "float",
        0.01,
        0.1,
        log=True,
        what="induction correction range on the wake-aware inductions",
    ),
    Dimension(
        "lower.physics_loss",
        "categorical",
        choices=("hinge", "squared"),
        what="form of the PINN term",
        default="squared",
    ),
    Dimension("lower.action_l2", "float", 0.0, 0.2, what="cost of leaving the ramp limiter", default=0.0),
    Dimension(
        "lower.soc_shaping.k",
        "categorical",
        choices=(0, 300, 1000, 3000),
        what="state-of-charge shaping",
        default=0,
    ),
    Dimension("policy_delay", "int", 1, 3, what="TD3's delayed actor updates", default=1),
    Dimension("target_policy_noise", "float", 0.05, 0.3, what="TD3's target policy smoothing", default=0.1),
)

#: The dimensions of each learned method.
SPACES: dict[str, tuple[Dimension, ...]] = {
    "ddpg": _OPTIMISATION + _EXPLORATION + _REWARD,
    "ma_ddpg": _OPTIMISATION + _EXPLORATION + _REWARD,
    "pama_ddpg": _OPTIMISATION + _EXPLORATION + _REWARD + _PINN,
    "pama_ddpg_plus": _OPTIMISATION + _EXPLORATION + _REWARD + _PINN + _LEARNING_QUALITY,
}


def space_of(algo: str) -> tuple[Dimension, ...]:
    """The dimensions ``wsis tune`` searches for ``algo``.

    :raise KeyError: not a learned method of :data:`SPACES`.
    """
    return SPACES[algo]


def sample(trial: SuggestsValues, algo: str) -> dict[str, Any]:
    """The trial's values, key by key, in the order of :data:`SPACES`."""
    return {dim.key: dim.suggest(trial) for dim in space_of(algo)}


def lookup(entry: Mapping[str, Any], key: str) -> Any:
    """The value a config entry gives ``key`` (``-params`` spelling), or ``None`` when it gives none.

    An agent's key (``lower.omega_f``) is its section's, else the shared one; a shared key is
    read as the entry gives it (sections may hold their own, which ``wsis tune`` replaces).
    """
    if key.startswith(OVERRIDES):
        overrides = (entry.get("env_kwargs") or {}).get("config_overrides") or {}
        return overrides.get(key[len(OVERRIDES) :])
    head, _, rest = key.partition(".")
    if head not in ("upper", "lower") or not rest:
        return entry.get(key)
    section = entry.get(head) or {}
    name, _, sub = rest.partition(".")
    if sub:
        mapping = section.get(name) or {}
        return mapping.get(sub) if isinstance(mapping, Mapping) else None
    return section.get(name, entry.get(name))


def markdown_table() -> str:
    """The search space as the Markdown table of docs/tuning.md."""
    algos = list(SPACES)
    lines = [
        "| key (`-params` spelling) | range | what | " + " | ".join(f"`{a}`" for a in algos) + " |",
        "|---|---|---|" + "---|" * len(algos),
    ]
    seen: dict[str, Dimension] = {}
    for algo in algos:
        for dim in SPACES[algo]:
            seen.setdefault(dim.key, dim)
    for key, dim in seen.items():
        marks = " | ".join("x" if dim in SPACES[a] else "" for a in algos)
        lines.append(f"| `{key}` | {dim.describe()} | {dim.what} | {marks} |")
    return "\n".join(lines)


__all__ = ["OVERRIDES", "SPACES", "Dimension", "lookup", "markdown_table", "sample", "space_of"]
