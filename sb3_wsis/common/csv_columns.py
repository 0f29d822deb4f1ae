"""The columns of a user's wind CSV and the ``data.columns`` map (light: the system config reads it)."""

from __future__ import annotations

from collections.abc import Mapping

from sb3_wsis.errors import DataError

#: Canonical column -> accepted header names (lower case).
HEADER_NAMES: dict[str, tuple[str, ...]] = {
    "timestamp": ("timestamp", "time", "datetime"),
    "speed": ("speed", "wind_speed", "ws"),
    "speed_std": ("std", "speed_std", "sd"),
    "direction": ("direction", "wind_direction", "dir"),
    "price": ("price",),
}


def parse_columns(text: str | Mapping[str, str] | None, where: str = "data.columns") -> dict[str, str]:
    """A column map ``speed=Spd_50m,direction=Dir_50m`` (or a mapping) as canonical -> header.

    :raise DataError: an unknown column or a malformed pair (names what is allowed).
    """
    if not text:
        return {}
    pairs = dict(text) if isinstance(text, Mapping) else {}
    if not isinstance(text, Mapping):
        for item in str(text).split(","):
            key, sep, value = item.partition("=")
            if not sep or not key.strip() or not value.strip():
                raise DataError(f"{where}: '{item.strip()}' is not column=header (e.g. speed=Spd_50m)")
            pairs[key.strip()] = value.strip()
    unknown = sorted(set(pairs) - set(HEADER_NAMES))
    if unknown:
        raise DataError(f"{where}: unknown column {', '.join(unknown)}; allowed: {', '.join(HEADER_NAMES)}")
    return {str(k): str(v) for k, v in pairs.items()}


__all__ = ["HEADER_NAMES", "parse_columns"]
