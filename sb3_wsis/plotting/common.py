"""What every figure shares: the error type, the look, controller colours, titles and saving.

Figures are built on :class:`matplotlib.figure.Figure` directly instead of through ``pyplot``:
nothing is registered in pyplot's global figure list, so a plotting function can never leak a
figure or open a window, and no backend has to be chosen (saving picks Agg, PDF or SVG from the
format).
"""

from __future__ import annotations

import functools
import re
import zlib
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ParamSpec, TypeVar

import matplotlib as mpl
from matplotlib.figure import Figure

if TYPE_CHECKING:  # matplotlib >= 3.9 names the rc keys; the annotation alone uses them
    from matplotlib.typing import RcKeyType

from sb3_wsis.common.io import atomic_write
from sb3_wsis.errors import UserError

P = ParamSpec("P")
R = TypeVar("R")

#: File formats :func:`save_figure` writes.
FIGURE_FORMATS = ("png", "pdf", "svg")
#: Resolution of raster output (dots per inch): sharp on a screen and in a printed A4 page.
DEFAULT_DPI = 150

#: Matplotlib settings every figure is drawn with (fonts stay readable at 60 % page width).
STYLE: dict[RcKeyType, Any] = {
    "font.size": 10,
    "axes.titlesize": 10.5,
    "axes.labelsize": 10,
    "legend.fontsize": 9,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "figure.titlesize": 12,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.framealpha": 0.9,
    # TrueType fonts in PDF keep the text selectable and editable in a paper's figure.
    "pdf.fonttype": 42,
    "svg.fonttype": "none",
}

#: Fixed colours of the controllers the project ships, keyed by :func:`colour_key`. The seed's
#: Fig. 7 draws PAMA-DDPG in blue and MA-DDPG in red; the rest follow matplotlib's tab10.
KNOWN_COLOURS: dict[str, str] = {
    "pamaddpg": "#1f77b4",
    "pamaddpgplus": "#000080",
    "pama": "#1f77b4",
    "maddpg": "#d62728",
    "ddpg": "#2ca02c",
    "mpc": "#7f7f7f",
    "nobattery": "#8c564b",
    "idle": "#8c564b",
    "oracle": "#9467bd",
    "ramplimiter": "#ff7f0e",
    "ramp": "#ff7f0e",
    "lowpass": "#e377c2",
    "filter": "#e377c2",
    "movingaverage": "#17becf",
    "wakesteering": "#bcbd22",
}
#: Colours for any other name, chosen by a stable hash of the name (so a controller keeps its
#: colour from one figure and one process to the next). None of them is close to a known colour:
#: a reader must not take an unknown method for PAMA-DDPG.
PALETTE: tuple[str, ...] = (
    "#1b9e77",  # teal
    "#e6ab02",  # gold
    "#e7298a",  # magenta
    "#a6761d",  # ochre
    "#000000",  # black
    "#66a61e",  # lime
    "#7570b3",  # slate
)


class PlotError(UserError, ValueError):
    """A plotting input is missing, malformed or does not contain what was asked for."""


def styled(func: Callable[P, R]) -> Callable[P, R]:
    """Run a figure-building function under :data:`STYLE`.

    Matplotlib reads most settings when an artist is created, so the whole body must run
    inside the context, not only the save.
    """

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with mpl.rc_context(STYLE):
            return func(*args, **kwargs)

    return wrapper


def new_figure(width: float, height: float) -> Figure:
    """A figure of ``width`` x ``height`` inches with constrained layout (no overlapping labels)."""
    return Figure(figsize=(width, height), layout="constrained")


def colour_key(name: str) -> str:
    """The lookup key of a controller name: lower case, letters and digits only.

    ``"PAMA-DDPG"``, ``"pama_ddpg"`` and ``"pama ddpg"`` share one colour.
    """
    return re.sub(r"[^a-z0-9]", "", name.lower())


def controller_colours(names: Iterable[str]) -> dict[str, str]:
    """A colour for each name: fixed for known controllers, a stable hashed one otherwise.

    Two unknown names that hash to the same colour in one figure get the next free palette
    entry (in the order given), so every colour in a figure is distinct.

    :param names: controller or run labels.
    :return: name to a hex colour.
    """
    out: dict[str, str] = {}
    used: set[str] = set()
    pending: list[str] = []
    for name in dict.fromkeys(names):
        known = KNOWN_COLOURS.get(colour_key(name))
        if known is not None and known not in used:
            out[name] = known
            used.add(known)
        else:
            pending.append(name)
    for name in pending:
        # crc32, not hash(): Python salts str hashes per process.
        start = zlib.crc32(colour_key(name).encode()) % len(PALETTE)
        order = [PALETTE[(start + k) % len(PALETTE)] for k in range(len(PALETTE))]
        # The first free colour of the rotation; all taken, the last one.
        colour = next((c for c in order if c not in used), order[-1])
        out[name] = colour
        used.add(colour)
    return out


def set_title(fig: Figure, title: str, preset: str | Sequence[str] | None = None, note: str = "") -> None:
    """Title a figure, naming the preset(s) the results come from on a second line.

    :param fig: the figure.
    :param title: what the figure shows.
    :param preset: the config preset name(s), when known.
    :param note: more facts for the second line (days, band definition, ...).
    """
    presets = [preset] if isinstance(preset, str) else list(dict.fromkeys(p for p in preset or [] if p))
    parts = []
    if presets:
        parts.append(("preset: " if len(presets) == 1 else "presets: ") + ", ".join(presets))
    if note:
        parts.append(note)
    fig.suptitle(title + ("\n" + " · ".join(parts) if parts else ""))


def parse_formats(formats: str | Sequence[str]) -> tuple[str, ...]:
    """Figure formats from ``"png,pdf"`` or a sequence, checked against :data:`FIGURE_FORMATS`.

    :raises PlotError: on an empty list or an unknown format.
    """
    items = formats.split(",") if isinstance(formats, str) else list(formats)
    out = tuple(dict.fromkeys(f.strip().lower().lstrip(".") for f in items if f.strip()))
    if not out:
        raise PlotError(f"no figure format given; choose from {', '.join(FIGURE_FORMATS)}")
    bad = [f for f in out if f not in FIGURE_FORMATS]
    if bad:
        raise PlotError(f"unknown figure format {', '.join(bad)}; choose from {', '.join(FIGURE_FORMATS)}")
    return out


def save_figure(
    fig: Figure,
    path: str | Path,
    formats: str | Sequence[str] = ("png", "pdf"),
    dpi: int = DEFAULT_DPI,
) -> list[Path]:
    """Write a figure in each format, atomically (a reader never sees half a file).

    Each file is written to a temporary file in the destination folder and renamed into place
    (:func:`sb3_wsis.common.io.atomic_write`).

    :param fig: the figure.
    :param path: destination without suffix; ``.png``, ``.pdf``... are appended (the folder is
        created).
    :param formats: formats, as a sequence or ``"png,pdf"``.
    :param dpi: resolution of raster formats.
    :return: the written paths, in the order of ``formats``.
    """
    path = Path(path)
    written = []
    with mpl.rc_context(STYLE):
        for fmt in parse_formats(formats):
            # Appended, not with_suffix(): a name like "day_2016-05.12" must keep its dots.
            target = path.with_name(f"{path.name}.{fmt}")
            atomic_write(target, functools.partial(fig.savefig, format=fmt, dpi=dpi))
            written.append(target)
    return written


def safe_name(text: str) -> str:
    """``text`` as a file-name part: letters, digits, ``.``, ``_`` and ``-`` only."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", str(text)).strip("-") or "unnamed"
