"""Training from rl-zoo style configs (``wsis train``) and the bi-level methods as SB3 algorithms.

- :class:`PAMADDPG`, :class:`MADDPG` (:class:`BilevelAlgorithm`): the two-agent trainer behind
  SB3's algorithm surface (``learn`` with callbacks, ``predict``, ``save``, ``load``), built from
  the same keys as a zoo config;
- :func:`train`: the command's implementation (returns the run folder);
- :func:`load_experiment`: parse and validate a config (``zoo_configs/*.yml``);
- :class:`SingleAgentTrainer`: the seed's single-agent DDPG baseline through SB3's ``learn()``;
- :func:`train_command`: the typer signature that :mod:`sb3_wsis.cli` registers.
"""

from sb3_wsis.training.algorithm import MADDPG, PAMADDPG, BilevelAlgorithm, PAMADDPGPlus
from sb3_wsis.training.cli import train_command
from sb3_wsis.training.run import train
from sb3_wsis.training.single import SingleAgentTrainer
from sb3_wsis.training.zoo import ALGOS, Experiment, load_experiment

__all__ = [
    "ALGOS",
    "MADDPG",
    "PAMADDPG",
    "BilevelAlgorithm",
    "Experiment",
    "PAMADDPGPlus",
    "SingleAgentTrainer",
    "load_experiment",
    "train",
    "train_command",
]
