"""Print the config reference table of docs/configuration.md from the dataclasses themselves.

    python scripts/config_reference.py > /tmp/keys.md

Descriptions come from each section's ``:param name:`` docstring lines, values from the presets,
so the table cannot drift from the code.
"""

from __future__ import annotations

import dataclasses
import inspect
import re

from sb3_wsis.system.config import WSISConfig, preset


def param_docs(cls: type) -> dict[str, str]:
    doc = inspect.getdoc(cls) or ""
    out: dict[str, str] = {}
    for match in re.finditer(r":param (\w+):(.*?)(?=\n:param |\Z)", doc, flags=re.S):
        out[match.group(1)] = " ".join(match.group(2).split())
    return out


def main() -> None:
    seed, realistic = preset("seed"), preset("realistic")
    print("| key | seed | realistic | meaning |")
    print("|---|---|---|---|")
    for section in dataclasses.fields(WSISConfig):
        if section.name == "name":
            continue
        s_sec, r_sec = getattr(seed, section.name), getattr(realistic, section.name)
        docs = param_docs(type(s_sec))
        for f in dataclasses.fields(s_sec):
            sv, rv = getattr(s_sec, f.name), getattr(r_sec, f.name)
            mark = "" if sv == rv else " **"
            text = docs.get(f.name, "").replace("|", "\\|")
            print(f"| `{section.name}.{f.name}` | {sv!r} | {rv!r}{mark} | {text} |")


if __name__ == "__main__":
    main()
