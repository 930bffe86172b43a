"""Example data, reachable from Python and the command line (like ``skimage.data``).

``bemap.examples.lion()`` is the paper's benchmark model, the Chinese Lion (Apache-2.0, shipped
in the package with its licence); ``write_example("faces", folder)`` writes bemap's own face set,
one mesh per mouth shape with a landmark file, for `register`, `morph` and `broadcast --faces`.
On the command line: ``bemap example lion -o lion.ply``, ``bemap example faces -o faces/``.
"""

from __future__ import annotations

import json
import os
from importlib import resources
from pathlib import Path

from bemap.mesh.core import TriMesh

__all__ = ["EXAMPLES", "lion", "write_example"]

#: example name: what it is
EXAMPLES = {
    "lion": "the Chinese Lion, the paper's benchmark model (34,421 faces, one boundary loop; "
            "Apache-2.0, credits in bemap/data/examples/CREDITS.md)",
    "faces": "bemap's own face set: one mesh per mouth shape (neutral, open, closed, rounded, "
             "spread, ...) and landmarks.json pairing 20 features across them",
}


def _lion_path() -> Path:
    return Path(str(resources.files("bemap.data").joinpath("examples", "chinese_lion.ply")))


def lion() -> TriMesh:
    """The Chinese Lion (34,421 faces), the benchmark model of the paper's Table 4.1.

    Examples
    --------
    >>> lion().n_faces
    34421
    """
    from bemap.io import read_mesh

    return read_mesh(_lion_path())


def write_example(name: str, path: str | os.PathLike[str]) -> list[Path]:
    """Write example `name` to `path` (a mesh file for ``"lion"``, a folder for ``"faces"``:
    one mesh per mouth shape, ``landmarks.json`` and the manifest ``faces.json`` that
    ``bemap broadcast --faces`` takes).

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ValueError
        An unknown `name`.
    MeshIOError
        An output that cannot be written.
    """
    from bemap.io import write_mesh

    if name not in EXAMPLES:
        raise ValueError(f"unknown example {name!r}; choose one of {sorted(EXAMPLES)}")
    out = Path(path)
    if name == "lion":
        write_mesh(out, lion(), double=True)
        return [out]
    from bemap.applications.broadcast.faces import builtin_face_set
    from bemap.io import atomic_path

    out.mkdir(parents=True, exist_ok=True)
    written, sets = [], {}
    for shape, face in builtin_face_set().items():
        target = out / f"{shape}.ply"
        write_mesh(target, face.mesh, double=True)
        written.append(target)
        sets[shape] = {"features": face.landmarks.tolist()}
    lm = out / "landmarks.json"
    with atomic_path(lm) as tmp:
        tmp.write_text(json.dumps({"_about": "bemap's own face set: 20 features per mouth "
                                             "shape, keyed by file stem", **sets}, indent=1))
    # the manifest `bemap broadcast --faces DIR` reads (docs/formats.md, "Face manifest")
    manifest = out / "faces.json"
    with atomic_path(manifest) as tmp:
        tmp.write_text(json.dumps({"neutral": "neutral.ply", "landmarks": lm.name,
                                   "shapes": {s: f"{s}.ply" for s in sets if s != "neutral"}},
                                  indent=1))
    return [*written, lm, manifest]
