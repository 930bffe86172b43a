"""MkDocs hook: the command-line reference is generated from bemap's own parser.

A page holding the line ``<!-- bemap-cli-reference -->`` gets, in its place, the
``--help`` text of ``bemap`` and of every subcommand, so the reference cannot drift
from the code.
"""

from __future__ import annotations

import argparse
import os

MARKER = "<!-- bemap-cli-reference -->"


def _reference() -> str:
    from bemap.cli import SUBCOMMANDS, build_parser

    os.environ.setdefault("COLUMNS", "100")
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    parts = ["```text", parser.format_help().rstrip(), "```"]
    for name in SUBCOMMANDS:
        parts += [f"\n### bemap {name}\n", "```text", sub.choices[name].format_help().rstrip(),
                  "```"]
    return "\n".join(parts)


def on_page_markdown(markdown: str, page, config, files) -> str:  # the MkDocs hook signature
    if MARKER in markdown:
        return markdown.replace(MARKER, _reference())
    return markdown
