"""Centralised critic, decentralised actor: what each network reads, in the policy and in training."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import DDPG

from sb3_wsis.hierarchical import AgentSettings, BilevelLayout, BilevelTrainer, SpacesEnv
from sb3_wsis.policies import PINNDDPG, CentralisedCriticPolicy, KeysExtractor

LAYOUT = BilevelLayout(n_turbines=6, bound=3.0)
BATTERY = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)


def lower_model(**policy_kwargs: object) -> PINNDDPG:
    env = SpacesEnv(LAYOUT.lower.space, BATTERY)
    return PINNDDPG(
        "CentralisedCriticPolicy", env, policy_kwargs={"net_arch": [16, 16], **policy_kwargs}, seed=0
    )


def batch(n: int = 8, seed: int = 0) -> dict[str, th.Tensor]:
    space = LAYOUT.lower.space
    space.seed(seed)
    samples = [space.sample() for _ in range(n)]
    return {k: th.as_tensor(np.stack([s[k] for s in samples])) for k in ("local", "global")}


def test_the_critic_reads_the_global_keys_and_the_actor_does_not() -> None:
    policy = lower_model().policy
    for actor in (policy.actor, policy.actor_target):
        assert actor.features_extractor.keys == ["local"]
        assert actor.mu[0].in_features == 6
    for critic in (policy.critic, policy.critic_target):
        assert sorted(critic.features_extractor.keys) == ["global", "local"]
        assert critic.qf0[0].in_features == 6 + 6 + 1  # local, global (the inductions), action


def test_actor_ignores_global_critic_uses_it() -> None:
    policy = lower_model().policy
    obs = batch()
    other = {"local": obs["local"], "global": -obs["global"]}
    with th.no_grad():
        assert th.equal(policy.actor(obs), policy.actor(other))
        action = policy.actor(obs)
        assert not th.equal(policy.critic.q1_forward(obs, action), policy.critic.q1_forward(other, action))
    # Decentralised execution: the actor acts on its own observation alone.
    local_only, _ = policy.predict({"local": obs["local"].numpy()}, deterministic=True)
    both, _ = policy.predict({k: v.numpy() for k, v in obs.items()}, deterministic=True)
    assert np.array_equal(local_only, both)


def test_a_yaml_config_can_name_it() -> None:
    assert PINNDDPG.policy_aliases["CentralisedCriticPolicy"] is CentralisedCriticPolicy
    assert "CentralisedCriticPolicy" not in DDPG.policy_aliases  # SB3's own table is untouched
    assert isinstance(lower_model().policy, CentralisedCriticPolicy)


def test_save_load_keeps_the_key_split(tmp_path) -> None:
    model = lower_model()
    model.save(tmp_path / "m.zip")
    loaded = PINNDDPG.load(tmp_path / "m.zip")
    assert loaded.policy.actor.features_extractor.keys == ["local"]
    assert sorted(loaded.policy.critic_keys) == ["global", "local"]
    obs = {k: v.numpy() for k, v in batch().items()}
    assert np.array_equal(loaded.predict(obs)[0], model.predict(obs)[0])


def test_misuse_is_refused() -> None:
    box = SpacesEnv(spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32), BATTERY)
    with pytest.raises(ValueError, match="Dict observation"):
        PINNDDPG("CentralisedCriticPolicy", box)
    with pytest.raises(ValueError, match="cannot share"):
        lower_model(share_features_extractor=True)
    with pytest.raises(ValueError, match="subset"):
        KeysExtractor(LAYOUT.lower.space, keys=["local", "nope"])


def test_layouts() -> None:
    upper = LAYOUT.upper.space
    assert upper["local"].shape == (3,) and upper["global"].shape == (4,)
    assert LAYOUT.upper.global_names == ("P_G_prev", "P_W", "soc", "P_B_action")
    lower_obs = np.arange(6, dtype=np.float32)
    built = LAYOUT.upper_observation(lower_obs[:3], lower_obs, np.array([0.5], dtype=np.float32))
    assert np.array_equal(built["global"], np.array([3, 4, 5, 0.5], dtype=np.float32))
    independent = BilevelLayout(6, 3.0, centralised=False)
    assert isinstance(independent.lower.space, spaces.Box)
    assert independent.lower_observation(lower_obs, np.zeros(6)) is not None


def test_training_stores_each_agents_view_of_the_other() -> None:
    small = {"policy_kwargs": {"net_arch": [8]}, "batch_size": 8, "learning_starts": 1000, "buffer_size": 500}
    trainer = BilevelTrainer(
        "realistic",
        AgentSettings("CentralisedCriticPolicy", dict(small), "normal", 0.1),
        AgentSettings("CentralisedCriticPolicy", dict(small), "normal", 0.1),
        config_overrides={"episode.minutes": 30},
    ).learn(30)
    f = trainer.f
    lower, upper = trainer.lower.replay_buffer, trainer.upper.replay_buffer
    local = lower.observations["local"][:30, 0]
    # The battery critic sees the farm agent's held action: constant for f minutes.
    assert np.array_equal(lower.observations["global"][:30, 0], np.repeat(upper.actions[:6, 0], f, axis=0))
    # The farm critic sees P_G(t-1) and soc of the decision minute, and the battery's last action.
    # (Before minute 0, P_G(-1) is P_W(0) at the inductions being decided: not yet known.)
    glob = upper.observations["global"][:6, 0]
    assert np.array_equal(glob[:, 2], local[::f][:, 5])
    assert np.array_equal(glob[1:, 0], local[f::f][:, 3])
    assert glob[0, 3] == pytest.approx(0.0)  # idle before the first minute
    assert np.array_equal(glob[1:, 3], lower.actions[f - 1 : 30 - 1 : f, 0, 0])
    # The actors' observations are the environments' own.
    assert np.array_equal(upper.observations["local"][:6, 0], local[::f][:, :3])


def test_training_mode_switches_actor_and_critic_and_leaves_the_targets() -> None:
    """The flat switch does what TD3Policy.set_training_mode does, module for module."""
    policy = lower_model().policy
    for mode in (True, False, True):
        policy.set_training_mode(mode)
        assert policy.training is mode
        assert all(m.training is mode for net in (policy.actor, policy.critic) for m in net.modules())
        targets = (policy.actor_target, policy.critic_target)
        assert not any(m.training for net in targets for m in net.modules())
