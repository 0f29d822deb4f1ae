"""PINN-DDPG: DDPG whose actor loss adds the power-smoothing residual (seed section 3.4).

The seed asks the grid power to stay constant, ``dP_G/dt = 0`` (Eq. 35); with
``P_G = P_W - P_B`` (Eq. 17) that is an equation in the battery power (Eqs. 36-37). On the
one-minute grid its residual for the actor's own battery request is

.. math::

    f(s) = \\frac{P_W(t) - P_B(\\mu(s)) - P_G(t-1)}{\\Delta t \\cdot P_{FG,max}}

with ``Delta t`` one minute, so ``|f| = 1`` is a ramp exactly at the fluctuation threshold
``P_FG,max`` (MW/min). ``P_W(t)`` and ``P_G(t-1)`` come from the observation columns, rescaled to
MW in torch; ``P_B(mu(s))`` is the *requested* battery power, the actor's [-1, 1] output mapped
linearly to ``[-P_dis_max, P_ch_max]``, before the battery's safety projection (which the
environment applies later and which is not differentiable). The actor minimises (Eqs. 38-40)

.. math::

    \\mathcal{L}_\\mu = \\omega_u \\cdot (-Q(s, \\mu(s))) + \\omega_f \\cdot \\frac{1}{N_f}\\sum_i f(s_i)^2

With ``omega_f = 0`` (and ``actor_learning_rate=None``) every update is SB3's DDPG update, bit
for bit (``tests/test_pinn_ddpg.py``). :class:`PINNDDPG` also lets the actor have its own
learning rate, as the seed's Table 1 does (critic 1e-2, actor 1e-4); SB3's DDPG shares one.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, PyTorchObs, Schedule
from stable_baselines3.common.utils import FloatSchedule, polyak_update, update_learning_rate
from stable_baselines3.td3.policies import TD3Policy
from torch.nn import functional as F

from sb3_wsis.policies import numerics
from sb3_wsis.policies.centralised import LOCAL_KEY, CentralisedCriticPolicy

SelfPINNDDPG = TypeVar("SelfPINNDDPG", bound="PINNDDPG")
#: Forms of the physics term of the actor loss.
PHYSICS_LOSSES = ("squared", "hinge")


@dataclass(frozen=True)
class PhysicsSpec:
    """Where the power-smoothing residual finds its physical quantities.

    :param p_w_index: column of ``P_W(t)`` in the (local) observation.
    :param p_g_prev_index: column of ``P_G(t-1)`` in the (local) observation.
    :param power_scale: MW per unit of the normalised power columns.
    :param p_low: battery power (MW) at action -1 (``-P_dis_max``).
    :param p_high: battery power (MW) at action +1 (``P_ch_max``).
    :param ramp_limit: fluctuation threshold ``P_FG,max`` (MW/min), the residual's unit.
    :param action_index: column of the battery power in the action.
    :param obs_key: key of the observation holding the columns when it is a Dict.
    :param base_index: column of a residual policy's base battery power (-1: the action is the
        battery power itself, :mod:`sb3_wsis.controllers.residual`).
    :param base_power_scale: MW per unit of the base power column.
    :param residual_scale: MW of the residual correction at action +1.
    """

    p_w_index: int
    p_g_prev_index: int
    power_scale: float
    p_low: float
    p_high: float
    ramp_limit: float
    action_index: int = 0
    obs_key: str = LOCAL_KEY
    base_index: int = -1
    base_power_scale: float = 0.0
    residual_scale: float = 0.0

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> PhysicsSpec:
        """From :meth:`~sb3_wsis.envs.lower.WSISLowerEnv.physics_spec` (extra keys refused)."""
        names = set(cls.__dataclass_fields__)
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"physics_spec: unknown keys {sorted(unknown)}; allowed: {sorted(names)}")
        spec = cls(**dict(data))
        if spec.ramp_limit <= 0 or spec.power_scale <= 0:
            raise ValueError(f"physics_spec: ramp_limit and power_scale must be > 0, got {spec}")
        return spec

    @classmethod
    def fields_of(cls, data: Mapping[str, Any]) -> dict[str, Any]:
        """The entries of ``data`` that are fields of the spec (an environment may report more)."""
        return {k: v for k, v in data.items() if k in cls.__dataclass_fields__}

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-friendly mapping (what the saved model stores)."""
        return asdict(self)


@contextmanager
def frozen(parameters: Iterable[th.Tensor]) -> Iterator[None]:
    """Inside the block, these parameters record no gradient (autograd still flows through
    their module to its inputs); outside, each is as it was."""
    params = [p for p in parameters if p.requires_grad]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)


@dataclass(frozen=True)
class UpdateTensors:
    """The parameters one update touches, listed once per policy: ``Module.parameters()`` walks
    the module tree at every call, four times per soft update, which cost about 4 % of a
    training step of the seed's networks (``docs/benchmarks.md``).

    :param policy: the policy they belong to (a new policy, as after ``set_parameters`` with a
        new object, needs a new list).
    """

    policy: TD3Policy
    critic: list[th.Tensor]
    critic_target: list[th.Tensor]
    actor: list[th.Tensor]
    actor_target: list[th.Tensor]

    @classmethod
    def of(cls, policy: TD3Policy) -> UpdateTensors:
        lists: list[list[th.Tensor]] = []
        for net in (policy.critic, policy.critic_target, policy.actor, policy.actor_target):
            tensors: list[th.Tensor] = []
            tensors.extend(net.parameters())
            lists.append(tensors)
        if len(lists[0]) != len(lists[1]) or len(lists[2]) != len(lists[3]):
            raise ValueError("polyak: parameters and targets differ in length")
        return cls(policy, *lists)


def power_smoothing_residual(observations: PyTorchObs, actions: th.Tensor, spec: PhysicsSpec) -> th.Tensor:
    """Residual of ``dP_G/dt = 0`` (Eqs. 35-37) per sample, in units of the ramp limit.

    :param observations: batch of observations (a Box batch or a Dict with ``spec.obs_key``).
    :param actions: batch of actor outputs in [-1, 1], shape ``(batch, action_dim)``.
    :param spec: column indices and scales.
    :return: ``(P_W - P_B(a) - P_G(t-1)) / (dt * P_FG,max)``, shape ``(batch,)``.
    """
    obs = observations[spec.obs_key] if isinstance(observations, dict) else observations
    p_w = obs[:, spec.p_w_index] * spec.power_scale
    p_g_prev = obs[:, spec.p_g_prev_index] * spec.power_scale
    a = actions[:, spec.action_index]
    if spec.base_index >= 0:
        # A residual policy: the base's power (a constant of the actor) plus the correction.
        p_b = obs[:, spec.base_index] * spec.base_power_scale + spec.residual_scale * a
    else:
        # The same linear map as ActionScaling.battery_power, in torch so the gradient flows.
        p_b = spec.p_low + 0.5 * (a + 1.0) * (spec.p_high - spec.p_low)
    # dt is one minute: the difference is already MW/min.
    return (p_w - p_b - p_g_prev) / spec.ramp_limit


class PINNDDPG(DDPG):
    """DDPG with the physics-informed actor loss of PAMA-DDPG (seed Eqs. 38-40).

    Same arguments as :class:`~stable_baselines3.DDPG`, plus:

    :param omega_u: weight of the critic term ``-Q(s, mu(s))`` (Eq. 38's ``L_u``).
    :param omega_f: weight of the physics term ``L_f`` (Eq. 39); 0 is plain DDPG.
    :param physics_spec: where the residual reads ``P_W`` and ``P_G(t-1)``
        (:class:`PhysicsSpec` fields); ``None`` asks the environment's ``physics_spec()``
        (:class:`~sb3_wsis.envs.lower.WSISLowerEnv`) when one is needed and available.
    :param actor_learning_rate: the actor's own learning rate (or schedule); ``None`` uses
        ``learning_rate`` for both networks, as SB3 does.
    :param physics_loss: ``squared``, the seed's ``f^2`` (Eq. 39), or ``hinge``,
        ``relu(|f| - 1)^2``: the constraint form of the same physics, which penalises only the
        part of the ramp above the grid threshold ``P_FG,max`` (``|f| = 1``).
    :param policy_delay: actor and target updates every this many critic updates (TD3's
        delay; 1 is DDPG).
    :param target_policy_noise: standard deviation of TD3's target policy smoothing.
    :param target_noise_clip: its clip (0, DDPG's value, switches the smoothing off).
    :param action_l2: weight of the mean squared action in the actor loss (0: none); for a
        residual policy, a penalty on leaving the base controller.
    :param flush_denormals: run the updates with subnormal numbers flushed to zero
        (:mod:`sb3_wsis.policies.numerics`: the same algorithm, up to 20 times faster Adam steps
        once dead units' Adam state decays below 1e-38; the steps such a state gives are below
        the last bit of any weight above about 1e-23, so the weights do not move); ``False``
        keeps IEEE subnormals, which guarantees that ``omega_f = 0`` is SB3's DDPG bit for bit.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        **DDPG.policy_aliases,
        "CentralisedCriticPolicy": CentralisedCriticPolicy,
    }

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str | None,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        omega_u: float = 1.0,
        omega_f: float = 0.0,
        physics_spec: Mapping[str, Any] | None = None,
        actor_learning_rate: float | Schedule | None = None,
        physics_loss: str = "squared",
        policy_delay: int = 1,
        target_policy_noise: float = 0.1,
        target_noise_clip: float = 0.0,
        action_l2: float = 0.0,
        flush_denormals: bool = True,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if omega_u < 0 or omega_f < 0:
            raise ValueError(f"PINNDDPG: omega_u and omega_f must be >= 0, got {omega_u}, {omega_f}")
        if physics_loss not in PHYSICS_LOSSES:
            raise ValueError(f"PINNDDPG: physics_loss must be one of {PHYSICS_LOSSES}, got {physics_loss!r}")
        if int(policy_delay) < 1 or target_policy_noise < 0 or target_noise_clip < 0 or action_l2 < 0:
            raise ValueError(
                "PINNDDPG: policy_delay must be >= 1 and the target noise, its clip and action_l2 >= 0, "
                f"got {policy_delay}, {target_policy_noise}, {target_noise_clip}, {action_l2}"
            )
        # Set before super().__init__(), which calls _setup_model().
        self.physics_loss_kind = physics_loss
        self.action_l2 = float(action_l2)
        self.flush_denormals = bool(flush_denormals)
        self.omega_u = float(omega_u)
        self.omega_f = float(omega_f)
        self.physics_spec = dict(physics_spec) if physics_spec is not None else None
        self.actor_learning_rate = actor_learning_rate
        super().__init__(
            policy=policy,
            # TD3 annotates env without None, which BaseAlgorithm (and SB3's own load) accepts.
            env=env,  # type: ignore[arg-type]
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=n_steps,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        # DDPG's __init__ fixes TD3's tricks off; a config may switch them back on.
        self.policy_delay = int(policy_delay)
        self.target_policy_noise = float(target_policy_noise)
        self.target_noise_clip = float(target_noise_clip)
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        super()._setup_model()
        self.actor_lr_schedule = (
            None if self.actor_learning_rate is None else FloatSchedule(self.actor_learning_rate)
        )
        if self.actor_lr_schedule is not None:
            update_learning_rate(self.actor.optimizer, self.actor_lr_schedule(1.0))
        if self.physics_spec is None and self.env is not None:
            # A WSIS lower environment knows its own columns and scales.
            try:
                self.physics_spec = PhysicsSpec.fields_of(self.env.env_method("physics_spec")[0])
            except AttributeError:
                self.physics_spec = None
        self._physics = PhysicsSpec.from_mapping(self.physics_spec) if self.physics_spec is not None else None
        if self.omega_f > 0 and self._physics is None:
            raise ValueError(
                "PINNDDPG: omega_f > 0 needs physics_spec (the observation columns of P_W and P_G(t-1)); "
                "give it or train on an environment with a physics_spec() method"
            )

    def _excluded_save_params(self) -> list[str]:
        # Rebuilt by _setup_model from the saved plain values.
        return [*super()._excluded_save_params(), "actor_lr_schedule", "_physics", "_tensors"]

    def _update_learning_rate(self, optimizers: list[th.optim.Optimizer] | th.optim.Optimizer) -> None:
        if self.actor_lr_schedule is None:
            super()._update_learning_rate(optimizers)
            return
        super()._update_learning_rate(self.critic.optimizer)
        lr = self.actor_lr_schedule(self._current_progress_remaining)
        self.logger.record("train/actor_learning_rate", lr)
        update_learning_rate(self.actor.optimizer, lr)

    def physics_loss(self, observations: PyTorchObs, actions: th.Tensor) -> th.Tensor:
        """``L_f``, Eq. (39): mean squared residual of the power-smoothing equation (or its hinge)."""
        assert self._physics is not None, "no physics_spec"
        f = power_smoothing_residual(observations, actions, self._physics)
        if self.physics_loss_kind == "hinge":
            return F.relu(f.abs() - 1.0).pow(2).mean()
        return f.pow(2).mean()

    def actor_loss(self, observations: PyTorchObs) -> tuple[th.Tensor, th.Tensor | None]:
        """Actor loss of Eq. (38) and its physics part.

        :param observations: the batch's observations.
        :return: ``omega_u * (-Q(s, mu(s))).mean() + omega_f * L_f`` (plus ``action_l2`` times
            the mean squared action, when set) and ``L_f`` (detached when
            ``omega_f = 0``, ``None`` without a physics spec).
        """
        actions = self.actor(observations)
        with frozen(self._update_tensors().critic):
            # Only the actor learns from this loss: its backward needs the critic's input
            # gradient, not its weight gradients (a third of a backward pass saved; the critic's
            # gradients were discarded before its next step anyway).
            # SB3 annotates q1_forward's observation as a Tensor; the critic's features extractor
            # reads the centralised critic's Dict observation as TD3.train passes it too.
            q_term = -self.critic.q1_forward(observations, actions).mean()  # type: ignore[arg-type]
        loss = self.omega_u * q_term
        if self.action_l2 > 0.0:
            # A residual policy's correction costs its square: it leaves the base controller
            # only where the critic's gain outweighs it (a trust region around the base).
            loss = loss + self.action_l2 * actions.pow(2).mean()
        if self.omega_f == 0.0:
            # Plain DDPG: the physics term is only measured, outside the graph.
            physics = None
            if self._physics is not None:
                with th.no_grad():
                    physics = self.physics_loss(observations, actions)
            return loss, physics
        physics = self.physics_loss(observations, actions)
        return loss + self.omega_f * physics, physics

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        with numerics.flush_denormals(self.flush_denormals):
            self._train(gradient_steps, batch_size)

    def _train(self, gradient_steps: int, batch_size: int) -> None:
        # TD3.train (stable-baselines3 2.9.2) with the actor loss factored out; keep it in step
        # with upstream: n-step discounts, target noise draws and batch-norm statistics.
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])

        buffer = self.replay_buffer
        assert buffer is not None, "_setup_model builds the replay buffer"
        actor_losses, critic_losses, physics_losses = [], [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            replay_data = buffer.sample(batch_size, env=self._vec_normalize_env)
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma

            with th.no_grad():
                # DDPG draws (and clips to zero) TD3's target noise: drawn anyway, so the torch
                # generator advances exactly as upstream.
                noise = replay_data.actions.clone().data.normal_(0, self.target_policy_noise)
                noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
                next_actions = (self.actor_target(replay_data.next_observations) + noise).clamp(-1, 1)
                next_q_values = th.cat(self.critic_target(replay_data.next_observations, next_actions), dim=1)
                next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)
                target_q_values = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values

            current_q_values = self.critic(replay_data.observations, replay_data.actions)
            critic_loss = sum(F.mse_loss(current_q, target_q_values) for current_q in current_q_values)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            if self._n_updates % self.policy_delay == 0:
                actor_loss, physics = self.actor_loss(replay_data.observations)
                actor_losses.append(actor_loss.item())
                if physics is not None:
                    physics_losses.append(physics.item())
                self.actor.optimizer.zero_grad()
                actor_loss.backward()
                self.actor.optimizer.step()

                tensors = self._update_tensors()
                self._polyak(tensors.critic, tensors.critic_target)
                self._polyak(tensors.actor, tensors.actor_target)
                polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
                polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if len(actor_losses) > 0:
            self.logger.record("train/actor_loss", np.mean(actor_losses))
        if len(physics_losses) > 0:
            self.logger.record("train/physics_loss", np.mean(physics_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))

    def _update_tensors(self) -> UpdateTensors:
        cached: UpdateTensors | None = self.__dict__.get("_tensors")
        if cached is None or cached.policy is not self.policy:
            cached = self._tensors = UpdateTensors.of(self.policy)
        return cached

    def _polyak(self, params: list[th.Tensor], targets: list[th.Tensor]) -> None:
        """Eq. (33), ``target <- (1 - tau) target + tau param``: SB3's ``polyak_update`` as two
        multi-tensor calls instead of two per tensor (the same operations in the same order, so
        the same numbers; ``tests/test_pinn_ddpg.py`` checks it against stock DDPG)."""
        with th.no_grad():
            th._foreach_mul_(targets, 1 - self.tau)
            th._foreach_add_(targets, params, alpha=self.tau)

    def learn(
        self: SelfPINNDDPG,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int = 4,
        tb_log_name: str = "PINNDDPG",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfPINNDDPG:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
