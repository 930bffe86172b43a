"""``bemap blender-addon -o bemap_addon.zip``: bemap's Blender add-on, ready to install."""

from __future__ import annotations

import argparse
import zipfile
from importlib import resources
from pathlib import Path

from bemap.cli._common import check_output_suffix, emit_json
from bemap.io import atomic_path

OPTIONS = ("json",)

#: the add-on's module name inside the zip (what Blender's preferences list)
MODULE = "bemap_unwrap"


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", required=True, metavar="ZIP",
                   help="the add-on zip (install: Blender > Edit > Preferences > Add-ons > "
                        "Install...)")
    p.add_argument("--site-packages", metavar="DIRS", default=None,
                   help="the folders the add-on imports bemap from (default: this "
                        "environment's: bemap's and its dependencies'; '' for Blender's own "
                        "Python)")
    p.add_argument("--requirement", metavar="SPEC", default=None,
                   help="what the add-on's 'Install bemap with pip' button installs into "
                        "Blender's Python (default: this bemap: its checkout folder when it "
                        "was installed from one, else bemap==VERSION)")


def environment_folders() -> list[str]:
    """The folders Blender's Python needs on its path to import this bemap: bemap's own
    parent folder and those of numpy and scipy (one site-packages, or more)."""
    import numpy
    import scipy

    import bemap

    return list(dict.fromkeys(str(Path(str(m.__file__)).resolve().parents[1])
                              for m in (bemap, numpy, scipy)))


def default_requirement() -> str:
    """What pip should install to get this bemap: the local folder it was installed from
    (an editable or a folder install, as pip records in direct_url.json), else
    ``bemap==VERSION``."""
    import json
    from importlib.metadata import PackageNotFoundError, distribution
    from urllib.parse import unquote, urlparse

    import bemap

    try:
        record = distribution("bemap").read_text("direct_url.json")
    except PackageNotFoundError:
        record = None
    if record:
        url = urlparse(json.loads(record).get("url", ""))
        if url.scheme == "file" and Path(unquote(url.path)).is_dir():
            return unquote(url.path)
    return f"bemap=={bemap.__version__}"


def write_addon(path: str | Path, site_packages: str, requirement: str = "bemap") -> None:
    """Write the add-on zip: ``bemap_unwrap/__init__.py`` with `site_packages` as the
    default of its 'bemap environment' preference and `requirement` as its pip
    requirement's (atomically)."""
    source = resources.files("bemap").joinpath("blender_addon", "__init__.py").read_text("utf-8")
    for marker, value in (('DEFAULT_SITE = ""', site_packages),
                          ('DEFAULT_REQUIREMENT = "bemap"', requirement)):
        if marker not in source:  # pragma: no cover - a guard for editors of the add-on
            raise RuntimeError(f"the add-on source lost its {marker.split()[0]} line")
        source = source.replace(marker, f"{marker.split()[0]} = {value!r}", 1)
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(f"{MODULE}/__init__.py", source)


def run(args: argparse.Namespace) -> int:
    import os

    check_output_suffix(args.output, (".zip",))
    folders = environment_folders() if args.site_packages is None else \
        [f for f in args.site_packages.split(os.pathsep) if f]
    requirement = default_requirement() if args.requirement is None else args.requirement
    write_addon(args.output, os.pathsep.join(folders), requirement)
    if args.json:
        emit_json({"output": args.output, "module": MODULE, "site_packages": folders,
                   "requirement": requirement})
    elif not args.quiet:
        print(f"Blender add-on {MODULE} -> {args.output} (imports bemap from "
              f"{os.pathsep.join(folders) or 'Blender'!s}); install it in Blender > Edit > "
              "Preferences > Add-ons > Install..., then Edit Mode > UV > Unwrap to Disk (bemap)")
    return 0
