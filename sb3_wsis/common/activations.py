"""The activation functions a policy network may use, by name.

One table for the two places that turn a name into a class: the zoo configs'
``policy_kwargs.activation_fn`` (:mod:`sb3_wsis.training.zoo`) and a saved policy's manifest,
which weights-only loading reads without unpickling
(:mod:`sb3_wsis.hierarchical.saved_policy.agent_loader`). A name outside it is refused, never
imported.
"""

from __future__ import annotations

from torch import nn

#: The class's ``__name__`` (what a manifest records; a zoo config may write ``nn.ReLU``) to the class.
ACTIVATIONS: dict[str, type[nn.Module]] = {
    "ReLU": nn.ReLU,
    "Tanh": nn.Tanh,
    "ELU": nn.ELU,
    "LeakyReLU": nn.LeakyReLU,
    "GELU": nn.GELU,
    "SiLU": nn.SiLU,
    "Sigmoid": nn.Sigmoid,
}

__all__ = ["ACTIVATIONS"]
