"""The bi-level methods behind Stable-Baselines3's algorithm surface: :class:`PAMADDPG`, :class:`MADDPG`.

The seed's Algorithm 1 trains two DDPG agents on one plant (:class:`BilevelTrainer`); these
classes give it the interface SB3 users and tools already know::

    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

    model = PAMADDPG("CentralisedCriticPolicy", "sb3_wsis/WSISLower-v0", seed=0, learning_starts=500)
    model.learn(20_000, callback=[EvalCallback(model.make_env("validation"), eval_freq=2880)])
    model.save("pama")                       # pama.zip: both agents and the manifest
    model = PAMADDPG.load("pama.zip")
    action, _ = model.predict(obs)           # the battery agent, on WSISLower-v0's observation

What maps to what:

- ``env``: an ``sb3_wsis`` environment (an id, an instance, or a VecEnv of one, as rl-zoo3 passes):
  only its system config is used; the agents train on the trainer's own environment, which
  steps the same plant.
- Hyperparameters: the keys of the project's zoo configs (docs/learning.md), shared or in
  ``upper``/``lower`` dictionaries; ``policy_kwargs`` may hold classes (``activation_fn=nn.ReLU``)
  as rl-zoo3 evaluates them.
- ``learn``: one timestep is one minute (a lower step), as for ``wsis train``. Callbacks run after
  every minute; :meth:`predict`, :meth:`get_env` and :meth:`save` are what SB3's
  ``EvalCallback``, ``CheckpointCallback`` and ``StopTrainingOnNoModelImprovement`` use.
- :meth:`predict` answers for the battery agent on the lower environment's observation, with the
  learned farm agent inside that environment as its upper controller (:meth:`make_env`), as
  :meth:`LoadedPolicy.predict <sb3_wsis.hierarchical.saved_policy.loaded_policy.LoadedPolicy.predict>` does.
- :meth:`save` / :meth:`load`: the two-agent bundle of ``wsis train`` (``wsis eval --policy``
  plays it). ``load`` uses SB3's full (pickle) loader, as ``DDPG.load`` does: load only files
  you trust. Replay buffers and generator states are not in the bundle; an exact resume is
  ``wsis train --resume``.

Departures from SB3: the counters are never reset (a second :meth:`learn` continues the clocks,
as ``reset_num_timesteps=False``, and adds ``total_timesteps`` minutes); callbacks get
``on_step`` every minute but no rollout events (the two agents' rollouts have different clocks).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback
from stable_baselines3.common.logger import Logger, configure
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.utils import ConstantSchedule
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize

from sb3_wsis.common.activations import ACTIVATIONS
from sb3_wsis.errors import ConfigError, PolicyError
from sb3_wsis.hierarchical.agents import AgentSettings
from sb3_wsis.hierarchical.manual import noise_sigma
from sb3_wsis.hierarchical.noise import make_noise
from sb3_wsis.hierarchical.saved_policy.loaded_policy import LoadedPolicy, check_compatible
from sb3_wsis.hierarchical.saved_policy.loading import load as load_saved
from sb3_wsis.hierarchical.trainer import BilevelTrainer
from sb3_wsis.policies.pinn_ddpg import PINNDDPG
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.training.zoo import load_experiment


def env_config(env: gym.Env | VecEnv | str | None) -> WSISConfig | None:
    """The system config of an ``sb3_wsis`` environment given the ways SB3 accepts one.

    :raise ValueError: not an ``sb3_wsis`` environment, or a ``VecNormalize`` (the trainer
        scales its own observations and rewards; a second normalisation would not be saved).
    """
    if env is None:
        return None
    if isinstance(env, str):
        made = gym.make(env)
        try:
            return env_config(made)
        finally:
            made.close()
    if isinstance(env, VecNormalize):
        raise ValueError(
            "the bi-level methods scale their own observations and rewards: train them on the plain "
            "environment (rl-zoo3: normalize: false)"
        )
    if isinstance(env, VecEnv):
        config = env.get_attr("config", indices=[0])[0]
    else:
        config = getattr(env.unwrapped, "config", None)
    if not isinstance(config, WSISConfig):
        raise ValueError(f"the bi-level methods train on an sb3_wsis environment, got {env!r}")
    return config


def _noise_keys(hyperparams: dict[str, Any]) -> dict[str, Any]:
    """An SB3 ``action_noise`` object (rl-zoo3 builds one from ``noise_type``/``noise_std``) as
    the zoo configs' ``noise_type``/``noise_std``: each agent draws its own noise from its own
    seeded generator, sized to its own action."""
    noise = hyperparams.pop("action_noise", None)
    if noise is None:
        return hyperparams
    if isinstance(noise, NormalActionNoise):
        kind = "normal"
    elif isinstance(noise, OrnsteinUhlenbeckActionNoise):
        kind = "ornstein-uhlenbeck"
    else:
        raise ConfigError(
            f"action_noise: the bi-level methods take normal or ornstein-uhlenbeck noise, got {noise!r}"
        )
    sigma = noise_sigma(noise)
    if sigma.size == 0 or not np.allclose(sigma, sigma[0]):
        raise ConfigError(f"action_noise: one standard deviation for every action, got {sigma.tolist()}")
    return {**hyperparams, "noise_type": kind, "noise_std": float(sigma[0])}


def _yaml_form(value: Any) -> Any:
    """rl-zoo3's evaluated hyperparameters back in the zoo configs' YAML form."""
    if isinstance(value, Mapping):
        return {k: _yaml_form(v) for k, v in value.items()}
    if isinstance(value, ConstantSchedule):
        return value.val
    if type(value).__name__ == "SimpleLinearSchedule" and hasattr(value, "initial_value"):
        return f"lin_{value.initial_value}"  # rl-zoo3's lin_<rate>: the same linear decay to 0
    if isinstance(value, type) and issubclass(value, th.nn.Module):
        for name, cls in ACTIVATIONS.items():
            if cls is value:
                return name
    if isinstance(value, tuple):
        return list(value)
    return value


#: PAMA-DDPG's default PINN weight, as in ``zoo_configs/pama_ddpg.yml`` (docs/learning.md).
PAMA_OMEGA_F = 0.1


class BilevelAlgorithm:
    """:class:`BilevelTrainer` with SB3's algorithm surface (module docstring).

    :param policy: ``CentralisedCriticPolicy`` (centralised critics, the seed's) or ``MlpPolicy``.
    :param env: the environment whose system config the agents train on (default: the
        ``env_kwargs`` hyperparameter's, else the ``realistic`` preset).
    :param seed: the seed (default 0).
    :param verbose: 1 adds SB3's stdout log.
    :param tensorboard_log: folder of TensorBoard logs (one subfolder per agent).
    :param device: torch device (``cpu``, ``cuda``, ``auto``).
    :param hyperparams: the zoo configs' keys (docs/learning.md, docs/configuration.md).
    """

    #: The algorithm's name in configs and manifests.
    algo: ClassVar[str] = "pama_ddpg"
    #: The algorithms whose saved policies :meth:`load` takes.
    loads: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self,
        policy: str = "CentralisedCriticPolicy",
        env: gym.Env | VecEnv | str | None = None,
        seed: int | None = None,
        verbose: int = 0,
        tensorboard_log: str | None = None,
        device: str = "cpu",
        _trainer: BilevelTrainer | None = None,
        **hyperparams: Any,
    ) -> None:
        self.verbose = verbose
        self.tensorboard_log = tensorboard_log
        self._env: VecEnv | None = None
        self._policy: LoadedPolicy | None = None
        self._custom_logger: Logger | None = None
        if _trainer is not None:
            self.trainer = _trainer
            return
        entry = {
            "algo": self.algo,
            "policy": policy,
            "centralised": policy == "CentralisedCriticPolicy",
            "device": device,
            **_yaml_form(_noise_keys(dict(hyperparams))),
        }
        exp = load_experiment(None, self.algo, (), entry=entry)
        if isinstance(env, str):
            # An id is made with the env_kwargs hyperparameter, as rl-zoo3 makes its environments.
            env = gym.make(env, **dict(hyperparams.get("env_kwargs") or {}))
        elif env is not None and hyperparams.get("env_kwargs"):
            raise ValueError("env_kwargs: give them to the environment you pass, or pass its id instead")
        config = env_config(env) or exp.config
        run = exp.run
        self.trainer = BilevelTrainer(
            config,
            exp.agents["upper"],
            exp.agents["lower"],
            centralised=run["centralised"],
            seed=0 if seed is None else int(seed),
            algo=self.algo,
            verbose=verbose,
        )

    # -- SB3's attributes --------------------------------------------------------------------------
    @property
    def num_timesteps(self) -> int:
        """Minutes trained (the battery agent's steps)."""
        return int(self.trainer.lower.num_timesteps)

    @property
    def seed(self) -> int:
        """The seed."""
        return self.trainer.seed

    @property
    def config(self) -> WSISConfig:
        """The system config the agents train on."""
        return self.trainer.config

    @property
    def upper(self) -> Any:
        """The farm agent (a :class:`~sb3_wsis.policies.PINNDDPG`)."""
        return self.trainer.upper

    @property
    def lower(self) -> Any:
        """The battery agent (a :class:`~sb3_wsis.policies.PINNDDPG`)."""
        return self.trainer.lower

    @property
    def logger(self) -> Logger:
        """The battery agent's logger (where callbacks record, on the minutes' clock)."""
        return self.trainer.lower.logger

    def set_logger(self, logger: Logger) -> None:
        """Record the battery agent's training and the callbacks into ``logger``."""
        self._custom_logger = logger

    @property
    def observation_space(self) -> gym.Space[Any]:
        """The lower environment's observation space (what :meth:`predict` reads)."""
        return self.get_env().observation_space

    @property
    def action_space(self) -> gym.Space[Any]:
        """The battery action's space."""
        return self.get_env().action_space

    def make_env(self, days: str = "validation") -> gym.Env:
        """The lower environment with the learned farm agent as its upper controller, on ``days``
        (``validation`` for an ``EvalCallback``): the environment :meth:`predict` plays."""
        return self._loaded().make_env(days, self.config)

    def get_env(self) -> VecEnv:
        """A VecEnv of :meth:`make_env` on the training days (SB3's ``training_env``)."""
        if self._env is None:
            self._env = DummyVecEnv([lambda: self.make_env("train")])
        return self._env

    @property
    def env(self) -> VecEnv:
        """SB3's ``model.env``: :meth:`get_env`."""
        return self.get_env()

    @env.deleter
    def env(self) -> None:
        # rl-zoo3's --optimize deletes it after each trial; a later get_env() makes a new one.
        self._env = None

    def set_env(self, env: gym.Env | VecEnv | str, force_reset: bool = True) -> None:
        """Check that ``env`` is the same plant's (its system config equals the agents').

        :raise ValueError: another plant: train a new model for it.
        """
        config = env_config(env)
        if config != self.config:
            raise ValueError(
                f"set_env: the environment's system config ({config.name if config else None}) is not the "
                f"one the agents train on ({self.config.name}); the bi-level trainer owns its environment"
            )

    def get_vec_normalize_env(self) -> None:
        """No normalisation wrapper (the trainer scales its own observations)."""
        return None

    # -- learning ----------------------------------------------------------------------------------
    @staticmethod
    def _callback(callback: Any) -> BaseCallback | None:
        """SB3's forms of a callback as one (the trainer initialises it with this model)."""
        return None if callback is None else BilevelAlgorithm._one_callback(callback)

    @staticmethod
    def _one_callback(callback: Any) -> BaseCallback:
        if isinstance(callback, BaseCallback):
            return callback
        if isinstance(callback, Sequence) and not isinstance(callback, str):
            return CallbackList([BilevelAlgorithm._one_callback(c) for c in callback])
        return ConvertCallback(callback)

    def learn(
        self,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int = 1,
        tb_log_name: str = "run",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> BilevelAlgorithm:
        """Train ``total_timesteps`` more minutes (SB3's ``learn``; module docstring).

        :param total_timesteps: minutes to train.
        :param callback: an SB3 callback, a list of them, or a function ``f(locals, globals)``.
        :param log_interval: dump the logs every this many episodes (days).
        :param tb_log_name: TensorBoard run name (with ``tensorboard_log``).
        :param reset_num_timesteps: ignored: the clocks always continue.
        :param progress_bar: show the rich progress bar.
        """
        trainer = self.trainer
        trainer.log_interval = int(log_interval)
        loggers = trainer.make_loggers
        if self._custom_logger is not None or self.tensorboard_log is not None:
            trainer.make_loggers = self._make_loggers(tb_log_name)
        try:
            budget = self.num_timesteps + int(total_timesteps)
            trainer.learn(budget, progress_bar, callback=self._callback(callback), callback_model=self)
        finally:
            trainer.make_loggers = loggers
        return self

    def _make_loggers(self, tb_log_name: str) -> Any:
        def make() -> dict[str, Logger]:
            out: dict[str, Logger] = {}
            for role in ("upper", "lower"):
                if role == "lower" and self._custom_logger is not None:
                    out[role] = self._custom_logger
                    continue
                formats = ["tensorboard"] if self.tensorboard_log is not None else []
                folder = (
                    str(Path(self.tensorboard_log) / f"{tb_log_name}_{self.trainer.session + 1}" / role)
                    if self.tensorboard_log is not None
                    else None
                )
                out[role] = configure(folder, formats) if folder else Logger(folder=None, output_formats=[])
            return out

        return make

    # -- acting, saving ----------------------------------------------------------------------------
    def _loaded(self) -> LoadedPolicy:
        """The live agents as a loaded policy (the same objects: it plays what is being learned)."""
        if self._policy is None:
            self._policy = LoadedPolicy(
                kind="bilevel",
                agents={"upper": self.trainer.upper, "lower": self.trainer.lower},
                manifest=self.trainer.manifest(),
                source=Path(f"<{self.algo}>"),
                config=self.config,
            )
        return self._policy

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """The battery agent's action on the lower environment's observation (SB3's ``predict``)."""
        return self._loaded().predict(observation, state, episode_start, deterministic)

    def save(self, path: str | Path) -> Path:
        """Save both agents and the manifest as one bundle; ``.zip`` is added as SB3 does."""
        path = Path(path)
        if path.suffix != ".zip":
            path = path.with_name(path.name + ".zip")
        return self.trainer.save(path)

    def get_parameters(self) -> dict[str, dict[str, Any]]:
        """Each agent's SB3 parameters (``{"upper.policy": ..., "lower.policy.optimizer": ...}``)."""
        out = {}
        for role, model in (("upper", self.trainer.upper), ("lower", self.trainer.lower)):
            for name, value in model.get_parameters().items():
                out[f"{role}.{name}"] = value
        return out

    def set_parameters(self, params: Mapping[str, Any], exact_match: bool = True) -> None:
        """Load :meth:`get_parameters`' output back."""
        for role, model in (("upper", self.trainer.upper), ("lower", self.trainer.lower)):
            mine = {k.split(".", 1)[1]: v for k, v in params.items() if k.startswith(f"{role}.")}
            model.set_parameters(mine, exact_match=exact_match)

    @classmethod
    def load(
        cls,
        path: str | Path,
        env: gym.Env | VecEnv | str | None = None,
        device: str = "auto",
        custom_objects: Mapping[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        **kwargs: Any,
    ) -> BilevelAlgorithm:
        """A saved two-agent policy (:meth:`save`, ``wsis train``), ready to predict or learn on.

        SB3's signature; ``device``, ``custom_objects``, ``print_system_info`` and
        ``force_reset`` are accepted for SB3's callers (rl-zoo3's ``enjoy``) and have no effect:
        the agents load on the CPU with their saved hyperparameters.

        :param path: the bundle (``.zip``), a policy folder or a run folder.
        :param env: checked to be the same plant (default: the manifest's config).
        :param kwargs: ``seed``; other SB3 overrides (``buffer_size``, ...) are ignored.
        :raise PolicyError: not a bi-level policy of this algorithm.
        """
        policy = load_saved(path, trust_pickle=True)
        manifest = policy.manifest or {}
        if policy.kind != "bilevel" or manifest.get("algo") not in cls.loads:
            raise PolicyError(
                f"policy '{path}': a {manifest.get('algo', policy.kind)} policy, not {cls.algo}; "
                "load it with the class of its algorithm"
            )
        config = env_config(env) or policy.config
        assert config is not None
        check_compatible(policy, config)
        agents = {role: AgentSettings(residual=policy.residual_spec(role)) for role in ("upper", "lower")}
        centralised = "global" in manifest["agents"]["lower"].get("observation", {})
        trainer = BilevelTrainer(
            config,
            agents["upper"],
            agents["lower"],
            centralised=centralised,
            seed=int(kwargs.get("seed", 0) or 0),
            algo=str(manifest.get("algo", cls.algo)),
            models=(policy.agents["upper"], policy.agents["lower"]),
        )
        return cls(_trainer=trainer)


class PAMADDPG(BilevelAlgorithm):
    """PAMA-DDPG (the seed's method): centralised critics and the battery actor's PINN term
    (Eqs. 35-40; ``omega_f`` > 0, default from the zoo configs' keys)."""

    algo: ClassVar[str] = "pama_ddpg"
    # A PAMA-DDPG+ bundle is the same two agents: PAMA-DDPG loads it too.
    loads: ClassVar[tuple[str, ...]] = ("pama_ddpg", "pama_ddpg_plus")

    def __init__(self, policy: str = "CentralisedCriticPolicy", env: Any = None, **kwargs: Any) -> None:
        if "_trainer" not in kwargs:
            lower = dict(kwargs.pop("lower", None) or {})
            if "omega_f" not in kwargs and "omega_f" not in lower:
                lower["omega_f"] = PAMA_OMEGA_F
            kwargs["lower"] = lower
        super().__init__(policy, env, **kwargs)


class PAMADDPGPlus(PAMADDPG):
    """PAMA-DDPG+ (``zoo_configs/pama_ddpg_plus.yml``, docs/learning.md): PAMA-DDPG posed as
    residual agents with TD3's critics, under its own name so its configs and bundles say so."""

    algo: ClassVar[str] = "pama_ddpg_plus"
    loads: ClassVar[tuple[str, ...]] = ("pama_ddpg_plus",)


class MADDPG(BilevelAlgorithm):
    """MA-DDPG: the same two agents with centralised critics and no physics term."""

    algo: ClassVar[str] = "ma_ddpg"
    loads: ClassVar[tuple[str, ...]] = ("ma_ddpg",)


class ZooPINNDDPG(PINNDDPG):
    """:class:`~sb3_wsis.policies.PINNDDPG` built from one of the project's single-agent zoo
    entries, as rl-zoo3 builds an algorithm (``--algo pinn_ddpg -conf zoo_configs/ddpg.yml``).

    rl-zoo3 passes every key of the entry it does not use itself to the algorithm's constructor;
    the project's entries also carry ``algo`` and the run keys of ``wsis train`` (evaluation and
    checkpoint intervals, ``torch_threads``), which rl-zoo3 sets with its own flags
    (``--eval-freq``, ``--save-freq``). This class checks the entry with the project's parser
    (the same messages as ``wsis train``) and builds the model from it; the run keys are left
    to rl-zoo3's flags. The saved model is a PINNDDPG (``PINNDDPG.load`` and ``DDPG.load`` read it).
    """

    def __init__(self, policy: Any, env: Any, **hyperparams: Any) -> None:
        if not hyperparams.get("_init_setup_model", True):
            # SB3's load(): the saved attributes follow, nothing to parse.
            super().__init__(policy, env, **hyperparams)
            return
        passed = ("seed", "verbose", "tensorboard_log")
        model_args = {k: hyperparams.pop(k) for k in passed if k in hyperparams}
        entry = _yaml_form(_noise_keys(dict(hyperparams)))
        algo = entry.pop("algo", "ddpg")
        if algo != "ddpg":
            raise ConfigError(
                f"algo: pinn_ddpg takes the project's single-agent entries (algo: ddpg), got {algo!r}"
            )
        entry.pop("env_kwargs", None)  # rl-zoo3 made the environment with them
        exp = load_experiment(None, "ddpg", (), entry={"algo": "ddpg", "policy": policy, **entry})
        settings = exp.agents["joint"]
        seed = model_args.get("seed")
        size = int(np.prod(env.action_space.shape)) if env is not None else 1
        noise = make_noise(settings.noise_type, settings.noise_std, size, [0 if seed is None else seed, 0])
        super().__init__(settings.policy, env, action_noise=noise, **model_args, **settings.model_kwargs)


__all__ = ["MADDPG", "PAMADDPG", "BilevelAlgorithm", "PAMADDPGPlus", "ZooPINNDDPG", "env_config"]
