"""Observation normalisation saved beside a model: rl-zoo3's ``vecnormalize.pkl``.

An rl-zoo3 run with ``normalize: true`` trains on :class:`~stable_baselines3.common.vec_env.VecNormalize`'s
observations and saves the running statistics as ``<run>/<env>/vecnormalize.pkl``; the model
itself knows nothing of them. Played without them it sees raw observations and acts on the wrong
inputs, silently. :func:`find_vecnormalize` finds the file for a model and
:class:`NormalizedPredictor` applies it exactly as ``VecNormalize.normalize_obs`` does::

    clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)

The file is a pickle of the wrapper (unpickling can run code), so it is read only for a model
that is itself loaded with SB3's pickle loader (``--trust-pickle``).
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.errors import PolicyError

FILE = "vecnormalize.pkl"


def find_vecnormalize(model_path: Path) -> Path | None:
    """The ``vecnormalize.pkl`` of a model file: beside it, or in rl-zoo3's ``<run>/<env>/``.

    :raise PolicyError: more than one candidate (the run folder is ambiguous).
    """
    folder = model_path.parent
    found = [p for p in (folder / FILE, *sorted(folder.glob(f"*/{FILE}"))) if p.is_file()]
    if len(found) > 1:
        raise PolicyError(
            f"policy '{model_path}': several observation normalisations beside it "
            f"({', '.join(str(p) for p in found)}); keep the one it was trained with"
        )
    return found[0] if found else None


class NormalizedPredictor:
    """A model that normalises its observations with saved ``VecNormalize`` statistics.

    Everything but :meth:`predict` (``observation_space``, ``action_space``, ...) is the model's.

    :param model: the SB3 model.
    :param mean: running mean of the observations.
    :param var: running variance.
    :param clip_obs: clipping bound of the normalised observation.
    :param epsilon: added to the variance.
    :param source: the statistics' file (reported by ``wsis eval``).
    """

    def __init__(
        self,
        model: Any,
        mean: NDArray[np.float64],
        var: NDArray[np.float64],
        clip_obs: float,
        epsilon: float,
        source: Path,
    ) -> None:
        self.model = model
        self.mean = np.asarray(mean, dtype=np.float64)
        self.var = np.asarray(var, dtype=np.float64)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.source = source

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)

    def normalize(self, obs: NDArray[np.floating]) -> NDArray[np.float32]:
        """``VecNormalize.normalize_obs`` on one observation or a batch."""
        x = (np.asarray(obs, dtype=np.float64) - self.mean) / np.sqrt(self.var + self.epsilon)
        return np.clip(x, -self.clip_obs, self.clip_obs).astype(np.float32)

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False
    ) -> tuple[np.ndarray, Any]:
        """The model's action on the normalised observation."""
        action: tuple[np.ndarray, Any] = self.model.predict(
            self.normalize(observation), state, episode_start, deterministic
        )
        return action


def load_normalized(model: Any, path: Path, model_path: Path) -> NormalizedPredictor:
    """``model`` behind the statistics of ``path`` (a pickle: for trusted files only).

    :raise PolicyError: unreadable, or not observation statistics of the model's size.
    """
    try:
        with path.open("rb") as f:
            wrapper = pickle.load(f)  # only with --trust-pickle, like SB3's own loader
        rms = wrapper.obs_rms
        mean, var = np.asarray(rms.mean), np.asarray(rms.var)
        norm_obs = bool(getattr(wrapper, "norm_obs", True))
        clip_obs, epsilon = float(wrapper.clip_obs), float(wrapper.epsilon)
    except (OSError, pickle.UnpicklingError, AttributeError, EOFError, TypeError, ValueError) as exc:
        raise PolicyError(f"policy '{model_path}': cannot read its normalisation '{path}' ({exc})") from None
    if isinstance(rms, dict):
        raise PolicyError(
            f"policy '{model_path}': '{path}' normalises a Dict observation, which no level of the WSIS has"
        )
    space = getattr(model, "observation_space", None)
    size = None if space is None or space.shape is None else int(np.prod(space.shape))
    if size is not None and mean.size != size:
        raise PolicyError(
            f"policy '{model_path}': '{path}' holds statistics of {mean.size} observations, "
            f"the model reads {size}"
        )
    if not norm_obs:
        mean, var, epsilon = np.zeros_like(mean), np.ones_like(var), 0.0
        clip_obs = np.inf
    return NormalizedPredictor(model, mean, var, clip_obs, epsilon, path)


__all__ = ["FILE", "NormalizedPredictor", "find_vecnormalize", "load_normalized"]
