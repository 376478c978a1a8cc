"""docs/guide.md names every template key, every command and every option the code has."""

from __future__ import annotations

import argparse
from pathlib import Path

GUIDE = (Path(__file__).resolve().parents[1] / "docs" / "guide.md").read_text(encoding="utf-8")


def test_every_template_key_is_in_the_guide():
    from gearcad.core.schema import SECTIONS

    missing = []
    for sec, keys in SECTIONS.items():
        if sec and f"`[{sec}]`" not in GUIDE:
            missing.append(f"[{sec}]")
        for key in keys:
            if f"`{key}`" not in GUIDE:
                missing.append(f"{sec}.{key}" if sec else key)
    assert not missing, missing


def test_every_command_and_option_is_in_the_guide():
    from gearcad.cli import _parser

    parser = _parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = []
    for name, sp in sub.choices.items():
        if f"### `gearcad {name}`" not in GUIDE:
            missing.append(name)
        for action in sp._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help") and flag not in GUIDE:
                    missing.append(f"{name} {flag}")
    assert not missing, missing


def test_every_exit_status_is_in_the_guide():
    for status in ("| 0 |", "| 2 |", "| 3 |", "| 130 |", "| 143 |"):
        assert status in GUIDE
