"""``python -m bemap``: the command line."""

from bemap.cli import main

raise SystemExit(main())
