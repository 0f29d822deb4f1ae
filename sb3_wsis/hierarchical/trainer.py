"""The two-agent trainer: the seed's Algorithm 1 (PAMA-DDPG, and MA-DDPG without the PINN term).

One environment serves both agents: :class:`BilevelTrainingEnv`, the battery environment
(``sb3_wsis/WSISLower-v0``) with the trainer's :class:`UpperAgentHook` as its upper controller.
Per episode (Algorithm 1, lines 2-19):

- every ``f`` minutes the environment asks the hook for inductions (before the battery acts in
  that minute). The hook closes the previous upper transition: observation at the previous
  decision, its stored action, the summed upper reward of the ``f`` minutes (Eqs. 26-27, from
  the plant's per-minute records) and this decision's observation; stores it, updates the upper
  agent (lines 17-18), and only then picks the next upper action with exploration (line 7);
- every minute in between, the upper agent is frozen and the battery agent picks ``P_B`` with
  exploration (line 10), the plant steps, the lower transition is stored and the lower agent
  updates (lines 11-14), with the PINN actor loss for PAMA-DDPG;
- a day ends by its time limit: the last transitions of both agents are stored with
  ``TimeLimit.truncated`` so the critics bootstrap through it (a day is not a terminal state).

Discounting: the lower agent discounts per minute with ``gamma``; the upper agent's transition
spans ``f`` minutes (a semi-Markov step), so its model's ``gamma`` is ``gamma ** f`` unless its
settings give one. Its ``learning_starts`` defaults to the lower one divided by ``f`` (the same
warm-up in minutes). Learning starts, train frequency and gradient steps apply per agent in its
own steps (:class:`~sb3_wsis.hierarchical.manual.UpdateGate`), exactly as SB3's ``learn()``.

Evaluation, checkpoints and the progress bar run on the lower agent's clock (minutes of
training). The upper reward is the only number computed here from the records, as
:class:`~sb3_wsis.envs.upper.WSISUpperEnv` computes it (``tests/test_trainer.py`` checks both agree).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger, configure
from stable_baselines3.common.monitor import ResultsWriter

from sb3_wsis.controllers.base import BaseController, EpisodeContext, Level, Team
from sb3_wsis.controllers.learned import PolicyController
from sb3_wsis.controllers.residual import Residual, ResidualController
from sb3_wsis.envs.base import ConfigLike, resolve_config
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.hierarchical.agents import AgentSettings, SpacesEnv, build_agent
from sb3_wsis.hierarchical.base_trainer import BaseTrainer, RunSettings, log_formats, set_rng_state
from sb3_wsis.hierarchical.checkpoints import (
    keep_monitor_rows,
    read_trainer_state,
)
from sb3_wsis.hierarchical.manual import (
    UpdateGate,
    finish_episode,
    finish_step,
    sample_action,
    start_session,
    store_transition,
)
from sb3_wsis.hierarchical.observations import BilevelLayout, induction_names
from sb3_wsis.hierarchical.progress import TrainingProgress
from sb3_wsis.hierarchical.saved_policy.manifest import agent_entry, build_manifest
from sb3_wsis.hierarchical.saved_policy.saving import save_policy
from sb3_wsis.hierarchical.signals import GracefulStop
from sb3_wsis.policies.pinn_ddpg import PINNDDPG, PhysicsSpec
from sb3_wsis.system.plant import MinuteRecord
from sb3_wsis.system.spaces import LOWER_OBS

#: Column of the state of charge in the lower environment's observation.
_SOC = LOWER_OBS.index("soc")


class UpperAgentHook(BaseController):
    """The upper controller the trainer puts inside the environment.

    :param decide: called with the upper observation at each decision; returns the action.
    :param on_reset: called with each episode's context (before its first decision).
    """

    level: Level = "upper"
    name: str = "upper agent (training)"

    def __init__(
        self,
        decide: Callable[[NDArray[np.float32]], NDArray[np.float32]],
        on_reset: Callable[[EpisodeContext], None] | None = None,
    ) -> None:
        super().__init__()
        self._decide = decide
        self._on_reset = on_reset

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        if self._on_reset is not None:
            self._on_reset(context)

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        return self._decide(obs)


class BilevelTrainingEnv(WSISLowerEnv):
    """The battery environment that hands each minute's record to a listener.

    ``WSISLowerEnv.step`` computes the minute's reward from its record before it asks the upper
    controller for the next decision, so the listener has the whole ``f`` minutes when the
    upper agent's transition closes.

    :param on_record: called with every minute's record.
    """

    def __init__(
        self,
        config: ConfigLike,
        upper: BaseController,
        on_record: Callable[[MinuteRecord], None],
        days: str = "train",
    ) -> None:
        self.on_record = on_record
        super().__init__(config, days=days, upper=upper)

    def lower_reward(self, record: MinuteRecord) -> float:
        self.on_record(record)
        return super().lower_reward(record)


class BilevelTrainer(BaseTrainer):
    """Trains the upper (farm) and lower (battery) agents together, Algorithm 1.

    :param config: the system config (preset name, YAML path, mapping or :class:`WSISConfig`).
    :param upper: the upper agent's hyperparameters.
    :param lower: the lower agent's hyperparameters (``omega_f > 0`` makes it PAMA-DDPG).
    :param config_overrides: dotted config keys (e.g. ``{"episode.minutes": 120}``).
    :param centralised: centralised critics (MA-DDPG) or independent learners.
    :param seed: seed of everything (models, noise, training days).
    :param algo: the algorithm's name in manifests and logs.
    :param resume_from: a checkpoint folder to continue from (models, buffers, counters and
        generator states); the other arguments must be the original ones.
    :param models: two built models to train (upper, lower) instead of new ones.
    :param run: the run's options, :class:`~sb3_wsis.hierarchical.base_trainer.RunSettings`
        (``run_dir``, ``eval_freq`` in lower steps, ``eval_at_start``: with zero-initialised
        residuals that scores the base controllers, so the best model is never worse than them
        on the validation days, ...).
    """

    def __init__(
        self,
        config: ConfigLike,
        upper: AgentSettings,
        lower: AgentSettings,
        config_overrides: Mapping[str, Any] | None = None,
        centralised: bool = True,
        seed: int = 0,
        algo: str = "pama_ddpg",
        resume_from: str | Path | None = None,
        models: tuple[PINNDDPG, PINNDDPG] | None = None,
        **run: Any,
    ) -> None:
        super().__init__(resolve_config(config, config_overrides), algo, seed, RunSettings.of(run))
        self.f = self.config.episode.f
        self.hook = UpperAgentHook(self._upper_decision, on_reset=self._on_reset)
        self.env = BilevelTrainingEnv(self.config, upper=self.hook, on_record=self._on_minute)
        # Residual compositions and the shaping are settings, not learned state: a resumed run
        # takes them from its saved config like every other hyperparameter.
        self.residuals = {
            "upper": Residual(upper.residual, "upper"),
            "lower": Residual(lower.residual, "lower"),
        }
        self.shaping = lower.soc_shaping
        if upper.soc_shaping.active:
            raise ValueError("soc_shaping applies to the battery agent, not the upper one")
        self.layout = BilevelLayout(
            self.config.n_turbines,
            self.env.scales.power_bound,
            centralised,
            lower_features=lower.residual.feature_names(),
        )

        self._idle_action = np.array([self.env.scaling.battery_action(0.0)], dtype=np.float32)
        self.episodes = 0
        self._reset_seed: int | None = self.seed
        state = None
        if models is not None:
            if resume_from is not None:
                raise ValueError("give either models or resume_from, not both")
            self.upper, self.lower = self._adopt(*models)
        elif resume_from is None:
            self.upper, self.lower = self._build(upper, lower)
        else:
            state = self._load(Path(resume_from))
        self.upper_gate = UpdateGate(self.upper)
        self.lower_gate = UpdateGate(self.lower)
        if state is not None:
            set_rng_state(state["rng"])
        # Per-episode state of the loop.
        self._pending: tuple[Any, np.ndarray] | None = None
        self._upper_reward = 0.0
        self._upper_return = 0.0
        self._upper_decisions = 0
        self._upper_action = np.zeros(self.config.n_turbines, dtype=np.float32)
        self._last_lower_action = self._idle_action.copy()
        self._monitor: ResultsWriter | None = None
        self._callback: BaseCallback | None = None
        self._callback_stop = False
        #: Where the agents log in the next learn() (default: the run folder's logs, or nowhere).
        self.make_loggers: Callable[[], dict[str, Logger]] | None = None

    # -- construction ----------------------------------------------------------------------------
    def _settings(self, upper: AgentSettings, lower: AgentSettings) -> tuple[AgentSettings, AgentSettings]:
        """Fill the defaults that depend on the two clocks and on the plant."""
        lower_kw = dict(lower.model_kwargs)
        # The residual's columns (also measured, not trained on, when omega_f = 0).
        physics = PhysicsSpec.fields_of(self.env.physics_spec())
        if lower.residual.base is not None and (lower.residual.features or lower_kw.get("omega_f", 0.0) > 0):
            physics.update(self.residuals["lower"].physics_fields(self.config, len(LOWER_OBS)))
        lower_kw.setdefault("physics_spec", physics)
        upper_kw = dict(upper.model_kwargs)
        upper_kw.setdefault("gamma", float(lower_kw.get("gamma", 0.99)) ** self.f)
        upper_kw.setdefault("learning_starts", math.ceil(int(lower_kw.get("learning_starts", 100)) / self.f))
        if float(upper_kw.get("omega_f", 0.0)) > 0:
            raise ValueError(
                "omega_f applies to the battery agent (the power-smoothing residual), not the upper one"
            )
        return replace(upper, model_kwargs=upper_kw), replace(lower, model_kwargs=lower_kw)

    def _build(self, upper: AgentSettings, lower: AgentSettings) -> tuple[PINNDDPG, PINNDDPG]:
        upper, lower = self._settings(upper, lower)
        n = self.config.n_turbines
        box = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        # The lower model is built last, so the global generators end seeded with `seed`, as a
        # stock DDPG(seed=seed) would leave them; each noise has its own stream.
        upper_model = build_agent(
            upper, self.layout.upper.space, box, self.seed + 1, noise_seed=[self.seed, 1]
        )
        lower_model = build_agent(
            lower,
            self.layout.lower.space,
            spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32),
            self.seed,
            noise_seed=[self.seed, 0],
        )
        return upper_model, lower_model

    def _adopt(self, upper: PINNDDPG, lower: PINNDDPG) -> tuple[PINNDDPG, PINNDDPG]:
        """Train models built elsewhere (a loaded policy): their spaces must be this layout's."""
        n = self.config.n_turbines
        for role, model, layout, size in (
            ("upper", upper, self.layout.upper, n),
            ("lower", lower, self.layout.lower, 1),
        ):
            if model.observation_space != layout.space or model.action_space.shape != (size,):
                raise ValueError(
                    f"the {role} model's spaces ({model.observation_space}, {model.action_space}) are not "
                    f"this plant's ({layout.space}, {size} actions)"
                )
            model.set_env(SpacesEnv(layout.space, spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)))
        return upper, lower

    def _load(self, checkpoint: Path) -> dict[str, Any]:
        state = read_trainer_state(checkpoint)
        n = self.config.n_turbines
        envs = {
            "upper": SpacesEnv(self.layout.upper.space, spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)),
            "lower": SpacesEnv(self.layout.lower.space, spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)),
        }
        models = {}
        for role, env in envs.items():
            model = PINNDDPG.load(checkpoint / f"{role}.zip", env=env, device="cpu")
            buffer = checkpoint / f"{role}_replay_buffer.pkl"
            if buffer.is_file():
                model.load_replay_buffer(buffer)
            model.action_space.np_random.bit_generator.state = state["action_space_rng"][role]
            models[role] = model
        self.upper, self.lower = models["upper"], models["lower"]
        self.episodes = int(state["episodes"])
        if self.run_dir is not None:
            keep_monitor_rows(self.run_dir / "0.monitor.csv", int(state["lower_steps"]))
        self.restore(state)
        self.env.np_random = np.random.Generator(np.random.PCG64())
        self.env.np_random.bit_generator.state = state["env_rng"]
        self._reset_seed = None
        return state

    # -- the upper agent -----------------------------------------------------------------------
    def _on_minute(self, record: MinuteRecord) -> None:
        self._upper_reward += self.env.upper_reward(record)

    def _on_reset(self, context: EpisodeContext) -> None:
        for residual in self.residuals.values():
            residual.reset(context)

    def _upper_decision(self, upper_obs: NDArray[np.float32]) -> NDArray[np.float32]:
        # The lower state before the new inductions act: P_W at the held inductions.
        view = self.env.lower_observation()
        residual = self.residuals["upper"]
        local = residual.observe(upper_obs)
        obs = self.layout.upper_observation(local, view, self._last_lower_action)
        if self._pending is not None:
            self._close_upper(obs, done=False, truncated=False)
        action, buffer_action = sample_action(self.upper, obs)
        self._pending = (obs, buffer_action)
        self._upper_decisions += 1
        if residual.base is None:
            self._upper_action = np.asarray(buffer_action[0], dtype=np.float32)
            return np.asarray(action[0], dtype=np.float32)
        # The lower critic sees the inductions commanded, not the correction.
        self._upper_action = residual.compose(action[0])
        return self._upper_action

    def _close_upper(self, next_obs: Any, done: bool, truncated: bool) -> None:
        assert self._pending is not None
        obs, buffer_action = self._pending
        model = self.upper
        reward = self._upper_reward
        store_transition(model, obs, next_obs, buffer_action, reward, done, truncated)
        model.num_timesteps += 1
        finish_step(model, on_step=False)
        self._upper_return += reward
        self._pending = None
        self._upper_reward = 0.0
        self.upper_gate.step(episode_done=done)

    # -- the loop ----------------------------------------------------------------------------------
    def _loggers(self) -> dict[str, Logger]:
        if self.make_loggers is not None:
            return self.make_loggers()
        out = {}
        for role in ("upper", "lower"):
            if self.run_dir is None:
                out[role] = Logger(folder=None, output_formats=[])
            else:
                name = role if self.session == 0 else f"{role}_{self.session}"
                out[role] = configure(str(self.run_dir / "logs" / name), log_formats(self.verbose))
        return out

    def learn(
        self,
        total_timesteps: int,
        progress_bar: bool = False,
        callback: BaseCallback | None = None,
        callback_model: Any = None,
    ) -> BilevelTrainer:
        """Train until the lower agent has ``total_timesteps`` steps (minutes) in all.

        Stops early, with a final checkpoint, on Ctrl-C or SIGTERM (:attr:`interrupted`), or
        when ``callback.on_step()`` returns ``False``.

        :param total_timesteps: the run's budget in lower steps (a resumed run counts its past).
        :param progress_bar: show the rich progress bar.
        :param callback: an SB3 callback, called after every minute, once the minute's
            transitions are stored and the agents updated.
        :param callback_model: the model the callback is initialised with, once the agents'
            loggers exist (:class:`~sb3_wsis.training.algorithm.BilevelAlgorithm`); default: the
            battery agent's model, whose steps are the run's clock.
        """
        self.total_timesteps = int(total_timesteps)
        loggers = self._loggers()
        start_session(self.lower, loggers["lower"], self.total_timesteps)
        start_session(self.upper, loggers["upper"], math.ceil(self.total_timesteps / self.f))
        if self.run_dir is not None:
            self._monitor = ResultsWriter(
                str(self.run_dir / "0.monitor.csv"),
                header={"t_start": time.time(), "env_id": "sb3_wsis/WSISLower-v0", "algo": self.algo},
                extra_keys=("r_upper", "day"),
                override_existing=self.session == 0,
            )
        self._t_start = time.time()
        with (
            GracefulStop() as stop,
            TrainingProgress(self.total_timesteps, self.lower.num_timesteps, self.algo, progress_bar) as bar,
        ):
            self._progress = bar
            self._callback = callback
            self._callback_stop = False
            if callback is not None:
                callback.init_callback(self.lower if callback_model is None else callback_model)
                callback.on_training_start(locals(), globals())
            if self.eval_at_start and self.eval_freq > 0 and self.lower.num_timesteps == 0:
                self.evaluate()
            while self.lower.num_timesteps < self.total_timesteps:
                if not self._episode(stop):
                    break
            self.interrupted = stop.requested
        self._progress = None
        if callback is not None:
            callback.on_training_end()
        self._callback = None
        if self.checkpoints is not None:
            self.save_checkpoint()
        for model in (self.upper, self.lower):
            model.logger.close()
        return self

    def _episode(self, stop: GracefulStop) -> bool:
        """Play one day (or until the budget or a stop); return whether to continue."""
        env, lower = self.env, self.lower
        self._pending = None
        self._upper_reward = self._upper_return = 0.0
        self._upper_decisions = 0
        self._last_lower_action = self._idle_action.copy()
        obs, info = env.reset(seed=self._reset_seed)  # the first upper decision happens in here
        self._reset_seed = None
        residual = self.residuals["lower"]
        local = residual.observe(obs)
        ep_return, ep_len, t0 = 0.0, 0, time.time()
        done = False
        while not done:
            if stop.requested or self._callback_stop or lower.num_timesteps >= self.total_timesteps:
                return False  # the unfinished day is dropped: its last upper transition is open
            l_obs = self.layout.lower_observation(local, self._upper_action)
            action, buffer_action = sample_action(lower, l_obs)
            # Set before the step: a decision inside it sees this minute's battery action.
            if residual.base is None:
                self._last_lower_action = np.asarray(buffer_action[0], dtype=np.float32)
                played = action[0]
            else:
                played = residual.compose(action[0])
                self._last_lower_action = played
            next_obs, reward, terminated, truncated, _ = env.step(played)
            done = terminated or truncated
            timeout = truncated and not terminated
            lower.num_timesteps += 1
            local = residual.observe(next_obs)
            next_l_obs = self.layout.lower_observation(local, self._upper_action)
            stored = reward
            if self.shaping.active:
                # Training only: the environment's reward, the monitor and the metrics stay unshaped.
                stored = float(reward) + self.config.reward.scale * self.shaping.term(
                    float(obs[_SOC]), float(next_obs[_SOC]), float(lower.gamma)
                )
            store_transition(lower, l_obs, next_l_obs, buffer_action, stored, done, timeout)
            finish_step(lower)
            self.lower_gate.step(episode_done=done)
            ep_return += float(reward)
            ep_len += 1
            if done:
                # The day's last upper transition: the final observation, bootstrapped through.
                final = self.layout.upper_observation(next_obs[:3], next_obs, self._last_lower_action)
                self._close_upper(final, done=True, truncated=timeout)
            obs = next_obs
            self._after_step()
        self._end_episode(ep_return, ep_len, time.time() - t0, info["day"])
        return True

    def _end_episode(self, ep_return: float, ep_len: int, seconds: float, day: str) -> None:
        self.episodes += 1
        for model, ret, length in (
            (self.lower, ep_return, ep_len),
            (self.upper, self._upper_return, self._upper_decisions),
        ):
            finish_episode(model, ret, length, seconds)
        if self._monitor is not None:
            # SB3 types a row's values as floats; its CSV writer takes the day's name as well.
            row: dict[str, Any] = {
                "r": round(ep_return, 6),
                "l": ep_len,
                "t": round(time.time() - self._t_start, 6),
                "r_upper": round(self._upper_return, 6),
                "day": day,
            }
            self._monitor.write_row(row)
        if self.log_interval > 0 and self.episodes % self.log_interval == 0:
            self.lower.dump_logs()
            self.upper.dump_logs()

    def _after_step(self) -> None:
        n = self.lower.num_timesteps
        if self.eval_freq > 0 and n % self.eval_freq == 0:
            self.evaluate()
        if self.checkpoints is not None and self.save_freq > 0 and n % self.save_freq == 0:
            self.save_checkpoint()
        if self._progress is not None:
            self._progress.update(n)
        if self._callback is not None and not self._callback.on_step():
            self._callback_stop = True

    # -- evaluation, saving ------------------------------------------------------------------------
    def team(self) -> Team:
        """The current actors as controllers (deterministic, decentralised)."""
        agents: dict[str, BaseController] = {}
        roles: tuple[tuple[Level, PINNDDPG], ...] = (("upper", self.upper), ("lower", self.lower))
        for role, model in roles:
            spec, name = self.residuals[role].spec, f"{self.algo} {role}"
            if spec.active:
                agents[role] = ResidualController(model, role, spec, name=name)
            else:
                agents[role] = PolicyController(model, role, name=name)
        return Team(upper=agents["upper"], lower=agents["lower"], name=self.algo)

    @property
    def models(self) -> dict[str, PINNDDPG]:
        """The farm and battery agents (the battery's steps are the run's clock)."""
        return {"upper": self.upper, "lower": self.lower}

    def finished_episodes(self) -> int:
        """Days played to their end."""
        return self.episodes

    def manifest(self) -> dict[str, Any]:
        """The saved policy's manifest (layouts, ranges, config, versions)."""
        s = self.env.scaling
        n = self.config.n_turbines
        agents = {
            "upper": agent_entry(
                self.upper,
                "upper",
                self.layout.upper.to_dict(),
                list(induction_names(n)),
                [s.a_low] * n,
                [s.a_high] * n,
                None,
                residual=self.residuals["upper"].spec,
            ),
            "lower": agent_entry(
                self.lower,
                "lower",
                self.layout.lower.to_dict(),
                ["P_B"],
                [s.p_low],
                [s.p_high],
                None,
                residual=self.residuals["lower"].spec,
            ),
        }
        return build_manifest(
            "bilevel", self.algo, self.config, agents, num_timesteps=int(self.lower.num_timesteps)
        )

    def save(self, path: str | Path) -> Path:
        """Save the two-agent policy (a ``.zip`` bundle or a folder), atomically."""
        return save_policy(path, {"upper": self.upper, "lower": self.lower}, self.manifest())

    def extra_state(self) -> dict[str, Any]:
        """The two agents' clocks and generators beside the common state."""
        return {
            "upper_steps": int(self.upper.num_timesteps),
            "env_rng": self.env.np_random.bit_generator.state,
            "action_space_rng": {
                role: m.action_space.np_random.bit_generator.state for role, m in self.models.items()
            },
        }
