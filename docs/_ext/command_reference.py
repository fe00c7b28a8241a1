"""The command reference: every ``crane-servo`` command, every option and its default, read
from the command line's own parser, so the page cannot drift from the code."""

from __future__ import annotations

import argparse
import re

__all__ = ["command_reference"]


def _flags(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    names = ", ".join(f"`{name}`" for name in action.option_strings)
    if action.nargs == 0:  # store_true and friends take no value
        return names
    value = action.metavar or (action.dest.upper() if not action.choices else
                              "{" + ",".join(str(c) for c in action.choices) + "}")
    return f"{names} `{value}`"


def _default(action: argparse.Action) -> str:
    if action.nargs == 0 or action.default in (None, argparse.SUPPRESS):
        return ""
    if isinstance(action.default, (list, tuple)):
        return ", ".join(f"`{v}`" for v in action.default)
    return f"`{action.default}`"


def _cell(text: str | None) -> str:
    """Help text as Markdown table text: one line, ``|`` escaped, ``<name>`` not a tag."""
    text = " ".join((text or "").split()).replace("%%", "%")
    text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    # an option named in the help is code (else the page's typography makes -- a dash)
    return re.sub(r"(?<![\w`-])(--[a-z][\w-]*)", r"`\1`", text).replace("|", "\\|")


def command_reference(parser: argparse.ArgumentParser) -> str:
    """Markdown of every subcommand of ``parser``: what it does, its usage, its options.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command line (``crane_servo.cli``'s parser).
    """
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    parts = []
    for name, command in sub.choices.items():
        usage = " ".join(command.format_usage().split())
        usage = usage.removeprefix("usage: ")
        rows = [f"| {_flags(a)} | {_default(a)} | {_cell(a.help)} |"
                for a in command._actions if not isinstance(a, argparse._HelpAction)]
        table = ("| option | default | what |\n|---|---|---|\n" + "\n".join(rows) + "\n"
                 if rows else "No options.\n")
        parts.append(f"## `crane-servo {name}`\n\n{_cell(helps.get(name))}.\n\n"
                     f"```text\n{usage}\n```\n\n{table}")
    return "\n".join(parts)
