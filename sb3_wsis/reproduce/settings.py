"""How big a reproduction is: budgets, seeds and which configs, for ``--quick`` and the full run."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from sb3_wsis.errors import UserError
from sb3_wsis.system.config import PRESETS

#: The seed's fixed five-minute wind sequence of its PINN learning-curve test (section 4.4), m/s.
SEED_SEQUENCE = (8.74, 7.32, 4.50, 10.39, 6.66)
#: The seed's robustness grids (section 4.6, Tables 2 and 3).
BETA1_VALUES = (0.0, 0.5, 1.0, 5.0, 10.0)
ETA_VALUES = (0.95, 0.98, 1.00)
#: Learned methods of the comparison (section 4.2), in the seed's order.
LEARNED = ("ddpg", "ma_ddpg", "pama_ddpg", "pama_ddpg_plus")
#: Learned methods whose checkpoints are played on the seed's fixed sequence (Fig. 7).
CURVED = ("ma_ddpg", "pama_ddpg", "pama_ddpg_plus")
#: Baselines played beside them.
BASELINES = ("no-battery", "ramp-limiter", "mpc", "oracle")
#: The pieces a reproduction can run (``--parts``): the comparison (with its PINN curves), the
#: model-completeness ablation and the robustness tables.
PARTS = ("comparison", "completeness", "robustness")
#: The preset the zoo configs train on (their ``env_kwargs.config``); another preset is passed
#: to every training as ``env_kwargs.config``.
ZOO_PRESET = "realistic"


@dataclass(frozen=True)
class Settings:
    """The size of a reproduction.

    :param name: ``quick``, ``full`` or a custom label (it names the run).
    :param seeds: seeds of every learned method in the comparison and the ablations.
    :param robustness_seeds: seeds of each robustness variant.
    :param minutes: training budget of a bi-level method, in minutes (lower steps); the joint
        DDPG gets the same minutes, i.e. ``minutes / f`` decisions.
    :param config_suffix: ``_quick`` to train from the quick zoo configs, ``""`` for the seed's.
    :param curve_points: checkpoints per run used for the PINN learning curves (Fig. 7).
    :param preset: the system preset every experiment uses.
    :param test_days: the days of every test (``test``: the four named days).
    :param test_minutes: length of each test episode (1440: whole days).
    :param eval_every: minutes between validation evaluations during training (``None``: the
        zoo config's); the best validation model is the one tested.
    :param extra_params: ``-params`` given to every training (e.g. to shrink a smoke test).
    :param parts: which of :data:`PARTS` run (the baselines always do).
    """

    name: str
    seeds: int
    robustness_seeds: int
    minutes: int
    config_suffix: str
    curve_points: int
    preset: str = "realistic"
    test_days: str = "test"
    test_minutes: int = 1440
    eval_every: int | None = None
    extra_params: tuple[str, ...] = ()
    parts: tuple[str, ...] = PARTS

    def with_seeds(self, seeds: int | None) -> Settings:
        """A copy with ``seeds`` learned seeds (also for robustness); ``None`` keeps them."""
        if seeds is None:
            return self
        if seeds < 1:
            raise UserError(f"--seeds: must be >= 1, got {seeds}")
        return replace(self, seeds=seeds, robustness_seeds=min(self.robustness_seeds, seeds) or 1)

    def with_robustness_seeds(self, seeds: int | None) -> Settings:
        """A copy with ``seeds`` seeds per robustness variant; ``None`` keeps them."""
        if seeds is None:
            return self
        if seeds < 1:
            raise UserError(f"--robustness-seeds: must be >= 1, got {seeds}")
        return replace(self, robustness_seeds=seeds)

    def with_preset(self, preset: str | None) -> Settings:
        """A copy on ``preset`` (trained and tested there); ``None`` keeps it.

        :raises UserError: not a preset name.
        """
        if preset is None:
            return self

        if preset not in PRESETS:
            raise UserError(f"--preset: '{preset}' is not a preset; allowed: {', '.join(PRESETS)}")
        return replace(self, preset=preset)

    def with_parts(self, parts: str | None) -> Settings:
        """A copy running only the comma-separated ``parts``; ``None`` keeps them.

        :raises UserError: an unknown or empty list.
        """
        if parts is None:
            return self
        chosen = tuple(p.strip() for p in parts.split(",") if p.strip())
        unknown = [p for p in chosen if p not in PARTS]
        if unknown or not chosen:
            raise UserError(
                f"--parts: {', '.join(unknown) or 'nothing given'} is not a part; "
                f"allowed: a comma-separated list of {', '.join(PARTS)}"
            )
        return replace(self, parts=tuple(p for p in PARTS if p in chosen))


#: Minutes: every piece runs in seconds; the README's main job.
QUICK = Settings(
    name="quick", seeds=2, robustness_seeds=1, minutes=2400, config_suffix="_quick", curve_points=6
)
#: The full run of docs/RESULTS.md: the seed's networks and hyperparameters, 5 seeds.
FULL = Settings(
    name="full",
    seeds=5,
    robustness_seeds=5,
    minutes=40_000,
    config_suffix="",
    curve_points=10,
    eval_every=8000,
)


def zoo_config(algo: str, settings: Settings) -> Path:
    """The experiment config of ``algo`` (``zoo_configs/<algo><suffix>.yml`` of the checkout).

    :raises UserError: the configs are not next to the package (an installed wheel).
    """
    root = Path(__file__).resolve().parents[2] / "zoo_configs"
    path = root / f"{algo}{settings.config_suffix}.yml"
    if not path.is_file():
        raise UserError(f"reproduce: {path} not found; run wsis reproduce from a clone of the repository")
    return path
