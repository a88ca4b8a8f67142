"""Every command and option of ``lgcf`` is documented in docs/cli.md, in its command's own section."""

import argparse
import re
from pathlib import Path

from lgcf.cli import build_parser

DOC = Path(__file__).resolve().parents[1] / "docs" / "cli.md"


def commands(parser, prefix=()):
    """(command words, option strings and positional names) of every leaf command, and of every command
    group with options of its own (the global options, e.g. ``lgcf --debug``: command words "")."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    own = [a.option_strings[0] if a.option_strings else (a.metavar or a.dest) for a in parser._actions
           if not isinstance(a, argparse._HelpAction | argparse._SubParsersAction)]
    if not subs or own:
        yield " ".join(prefix), own
    for s in subs:
        for name, sub in s.choices.items():
            yield from commands(sub, (*prefix, name))


def sections(text: str) -> dict[str, str]:
    """Section text by command, from the ``## `lgcf ...` `` headings (``## `lgcf` ``: the global options)."""
    parts = re.split(r"^## `lgcf ?([^`]*)`$", text, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2], strict=True))


def undocumented(parser, text: str) -> list[str]:
    found = sections(text)
    missing = []
    for command, args in commands(parser):
        name = f"lgcf {command}".strip()
        if command not in found:
            missing.append(name)
            continue
        missing += [f"{name} {a}" for a in args if f"`{a}" not in found[command]]
    return missing


def test_every_command_and_option_is_documented():
    assert undocumented(build_parser(), DOC.read_text(encoding="utf-8")) == []


def test_the_check_sees_a_missing_option_and_a_missing_command():
    text = DOC.read_text(encoding="utf-8")
    assert undocumented(build_parser(), text.replace("`--online`", "`--offline`")) == ["lgcf empc eval --online"]
    start = text.index("## `lgcf sweep`")
    end = text.find("\n## ", start + 1)
    without_sweep = text[:start] + (text[end:] if end >= 0 else "")
    assert undocumented(build_parser(), without_sweep) == ["lgcf sweep"]
    assert undocumented(build_parser(), text.replace("`--debug`", "`--verbose`")) == ["lgcf --debug"]
    without_global = re.sub(r"^## `lgcf`$", "## global", text, flags=re.M)
    assert undocumented(build_parser(), without_global) == ["lgcf"]
