"""The command-line help shows what its texts say, square brackets included."""

from __future__ import annotations

import re

import pytest
import typer

from sb3_wsis.cli import app, main


def _commands() -> dict[str, typer.core.TyperCommand]:
    group = typer.main.get_command(app)
    assert isinstance(group, typer.core.TyperGroup)
    return dict(group.commands)


@pytest.mark.parametrize("name", sorted(_commands()))
def test_bracketed_help_text_survives_rich_markup(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    # Typer renders help as rich markup, where "[cluster]" is a style tag that disappears.
    assert main([name, "--help"]) == 0
    shown = "".join(capsys.readouterr().out.replace("│", " ").split())
    for param in _commands()[name].params:
        text = getattr(param, "help", None) or ""
        for fragment in re.findall(r"\[[^\]\s]+\]", text.replace("\\[", "[")):
            assert fragment in shown, f"{name} --{param.name}: {fragment} is not in the help"


def test_the_cluster_extra_is_named_in_reproduce_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "--help"]) == 0
    assert "'sb3_wsis[cluster]'" in "".join(capsys.readouterr().out.replace("│", " ").split())
