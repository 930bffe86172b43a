"""MkDocs hook: the command-line reference is generated from bemap's own parser.

A page holding the line ``<!-- bemap-cli-reference -->`` gets, in its place, the
``--help`` text of ``bemap`` and of every subcommand, so the reference cannot drift
from the code.
"""

from __future__ import annotations

import argparse
import os

MARKER = "<!-- bemap-cli-reference -->"
#: the width of the help text on the page: what the theme's code boxes show without scrolling
WIDTH = 80


def _reference() -> str:
    from bemap.cli import SUBCOMMANDS, build_parser

    before = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(WIDTH)   # argparse wraps to it, whatever the build's terminal
    try:
        parser = build_parser()
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        helps = {"bemap": parser.format_help().rstrip()}
        helps |= {f"bemap {n}": sub.choices[n].format_help().rstrip() for n in SUBCOMMANDS}
    finally:
        if before is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = before
    for name, text in helps.items():
        wide = [line for line in text.splitlines() if len(line) > WIDTH]
        if wide:
            raise ValueError(f"{name} --help has lines over {WIDTH} characters, which run past "
                             f"the page's boxes: {wide[0]!r}")
    parts = ["```text", helps["bemap"], "```"]
    for name in SUBCOMMANDS:
        parts += [f"\n### bemap {name}\n", "```text", helps[f"bemap {name}"], "```"]
    return "\n".join(parts)


def on_page_markdown(markdown: str, page, config, files) -> str:  # the MkDocs hook signature
    if MARKER in markdown:
        return markdown.replace(MARKER, _reference())
    return markdown
