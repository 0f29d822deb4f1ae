"""rl-zoo3 as a client: the project's algorithms in rl-zoo3's table, and a launcher.

:func:`register` adds ``pinn_ddpg`` (:class:`~sb3_wsis.policies.PINNDDPG`, one agent),
``ma_ddpg``, ``pama_ddpg`` and ``pama_ddpg_plus`` (:class:`~sb3_wsis.training.MADDPG`,
:class:`~sb3_wsis.training.PAMADDPG`) to ``rl_zoo3.ALGOS``, with rl-zoo3's TD3 sampler and
converter for ``--optimize``. Importing :mod:`sb3_wsis` calls it when rl-zoo3 is already
imported (the ``--gym-packages sb3_wsis`` path), and never imports rl-zoo3 itself.

rl-zoo3 builds its ``--algo`` choices when its scripts start, before it imports
``--gym-packages``, so ``python -m rl_zoo3.train --algo pama_ddpg`` is refused before this
package can register anything. The launcher registers first and then runs rl-zoo3's own
script with the same arguments::

    python -m sb3_wsis.rl_zoo train --algo pama_ddpg --env sb3_wsis/WSISLower-v0 \\
        --gym-packages sb3_wsis -conf zoo_configs/pama_ddpg_quick.yml -n 2000
    python -m sb3_wsis.rl_zoo enjoy --algo pama_ddpg --env sb3_wsis/WSISLower-v0 \\
        --gym-packages sb3_wsis -f logs --no-render -n 1440
    python -m sb3_wsis.rl_zoo train ... --optimize --storage sqlite:///pama.db --n-trials 10

The stock algorithms (``--algo ddpg``, ``td3``, ...) keep working with ``python -m rl_zoo3.train``.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

#: The project's algorithms under rl-zoo3's names.
ALGORITHMS = {
    "pinn_ddpg": "sb3_wsis.training.algorithm:ZooPINNDDPG",
    "ma_ddpg": "sb3_wsis.training.algorithm:MADDPG",
    "pama_ddpg": "sb3_wsis.training.algorithm:PAMADDPG",
    "pama_ddpg_plus": "sb3_wsis.training.algorithm:PAMADDPGPlus",
}
#: rl-zoo3's scripts the launcher runs (``python -m sb3_wsis.rl_zoo <script>``).
SCRIPTS = {"train": "rl_zoo3.train:train", "enjoy": "rl_zoo3.enjoy:enjoy"}


def _resolve(target: str) -> object:
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


def register() -> None:
    """Add the project's algorithms and their samplers to rl-zoo3's tables (idempotent).

    :raise ImportError: rl-zoo3 is not installed.
    """
    import rl_zoo3
    from rl_zoo3 import hyperparams_opt

    for name, target in ALGORITHMS.items():
        # rl-zoo3 types its table as SB3 algorithm classes; MADDPG and PAMADDPG are not
        # BaseAlgorithm subclasses but have the part of its interface rl-zoo3 calls.
        rl_zoo3.ALGOS.setdefault(name, _resolve(target))  # type: ignore[arg-type]
        # Off-policy DDPG-family agents: rl-zoo3's TD3 search space (it also tunes its ddpg so).
        hyperparams_opt.HYPERPARAMS_SAMPLER.setdefault(name, hyperparams_opt.sample_td3_params)
        hyperparams_opt.HYPERPARAMS_CONVERTER.setdefault(name, hyperparams_opt.convert_offpolicy_params)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sb3_wsis.rl_zoo <train|enjoy> [rl-zoo3 arguments]``.

    :return: the exit status (2 for a usage mistake, with one message).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] not in SCRIPTS:
        print(
            f"usage: python -m sb3_wsis.rl_zoo {{{','.join(SCRIPTS)}}} [rl-zoo3 arguments]; "
            f"got {args[:1] or 'nothing'}",
            file=sys.stderr,
        )
        return 2
    try:
        register()
    except ImportError as exc:
        print(
            f"rl-zoo3 is not installed ({exc}); install it with: pip install 'sb3-wsis[zoo]'",
            file=sys.stderr,
        )
        return 2
    script = _resolve(SCRIPTS[args[0]])
    assert callable(script), f"{SCRIPTS[args[0]]} is rl-zoo3's entry point"
    saved = sys.argv
    sys.argv = [f"rl_zoo3.{args[0]}", *args[1:]]
    try:
        script()
    finally:
        sys.argv = saved
    return 0


if __name__ == "__main__":
    sys.exit(main())
