"""``python -m research``: its help, and every command's, prints."""

from __future__ import annotations

import re

import pytest

from research.__main__ import main


def _help(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as exit_:
        main([*argv, "--help"])
    assert exit_.value.code == 0
    return capsys.readouterr().out


def test_every_command_prints_its_help(capsys: pytest.CaptureFixture[str]) -> None:
    top = _help([], capsys)
    commands = re.search(r"\{([a-z,-]+)\}", top)
    assert commands is not None, top
    names = commands.group(1).split(",")
    assert {"compare", "by-step", "selection"} <= set(names)
    # a docstring's "95 % CI" reaches the help as it is written
    assert "mean [95 % CI] over seeds" in " ".join(top.split())
    for name in names:
        assert _help([name], capsys).startswith(f"usage: python -m research {name}")
