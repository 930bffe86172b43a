"""The scanned-face path against ground truth: the built-in head's visemes, remeshed apart.

Each mouth shape of bemap's built-in talking head (ICT FaceKit, shipped in the package) is
posed by the viseme table, its face region (the FaceKit's face part: eye and mouth holes
filled) is remeshed through its own balanced disk map with its own vertex count, so no two
meshes share a vertex order, as with scans. The neutral remesh is then registered onto each
viseme remesh through the paper's path (balanced disk maps, the 68 landmarks snapped to the
nearest remesh vertex, the penalized biharmonic registration), and compared in the same run
with two baselines: the disk maps aligned only by the best rotation, and nearest-vertex
projection. The truth is exact: a neutral remesh vertex sits at barycentric coordinates in a
FaceKit triangle, and the same coordinates in the same triangle of the posed head are where it
must land. Errors in % of the face's bounding-box diagonal, for the lips (within 1.5 cm of
the 20 mouth landmarks) and the rest; vertices on the hole patches are not scored.

    python bench/viseme_groundtruth.py [--out bench/out/viseme_groundtruth.md]
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from _child import write_table
from scipy.spatial import cKDTree

from bemap import balanced_disk_map, fill_holes
from bemap.applications import Landmarks, register_landmarks, surface_points
from bemap.applications.broadcast.head import VISEME_WEIGHTS, load_talking_head
from bemap.applications.remesh import locate_points, remesh
from bemap.mesh.core import TriMesh
from bemap.mesh.topology import boundary_loops
from bemap.parameterization.kernels import to_complex, to_uv

#: landmarks as exact target points (face, barycentric), not snapped to the nearest vertex
EXACT = "--vertex-landmarks" not in sys.argv
#: boundary landmarks (the chy scans have 16)
BOUNDARY = 0 if "--no-boundary" in sys.argv else 16


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).parent / "out" / "viseme_groundtruth.md")
    ap.add_argument("--no-boundary", action="store_true", help="no boundary landmarks")
    ap.add_argument("--vertex-landmarks", action="store_true",
                    help="snap the target landmarks to their nearest vertex (as before)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    head = load_talking_head()
    F = head.faces[head.face_faces]
    used = np.unique(F)
    local = np.searchsorted(used, F)
    lm_local = np.searchsorted(used, head.landmarks)
    mouth = lm_local[48:68]

    def pose(w):
        return head.pose(w)[used]

    neutral = fill_holes(TriMesh(pose({}), local))
    n_faces = len(local)
    r0 = remesh(balanced_disk_map(neutral.mesh), n_vertices=9000)
    f = balanced_disk_map(r0.mesh)
    on_face = r0.source_faces < n_faces            # not on a hole patch
    src_lm = cKDTree(r0.mesh.vertices).query(neutral.mesh.vertices[lm_local])[1]
    # 16 boundary landmarks, as the scans have: FaceKit vertices evenly spaced along the face
    # region's outer loop, snapped to the nearest boundary vertex of each remesh
    loop = neutral.outer_loop
    ring = loop[np.linspace(0, len(loop), BOUNDARY, endpoint=False).astype(int)]
    b0 = boundary_loops(r0.mesh)[0]
    src_b = b0[cKDTree(r0.mesh.vertices[b0]).query(neutral.mesh.vertices[ring])[1]]
    rows = ["| viseme | target vertices | landmarks | lips: registration mean | p95 "
            "| rotation-only mean | p95 | nearest vertex mean | p95 | rest: registration mean "
            "| p95 | rotation-only mean | p95 | nearest vertex mean | p95 | folds | seconds |",
            "|---|---:|---:|" + "---:|" * 14]
    for k, (name, weights) in enumerate(VISEME_WEIGHTS.items()):
        X = pose(weights)
        target = fill_holes(TriMesh(X, local))
        t0 = time.perf_counter()
        gt = balanced_disk_map(target.mesh)
        rv = remesh(gt, n_vertices=7000 + 450 * k)
        g = balanced_disk_map(rv.mesh)
        tgt_lm = cKDTree(rv.mesh.vertices).query(X[lm_local])[1]
        # the exact target points: where each source landmark vertex truly lands, located
        # in the target remesh (through the target's own disk, where its lattice lies)
        sf0, w0 = r0.source_faces[src_lm], r0.barycentric[src_lm]
        tuv = np.einsum("kc,kcd->kd", w0, gt.uv[target.mesh.faces[sf0]])
        tri, bary = locate_points(rv.uv, rv.mesh.faces, tuv)
        outside = np.flatnonzero(tri < 0)   # off the lattice's edge: the nearest vertex, exactly
        for i in outside:  # a handful at most
            face = int(np.flatnonzero((rv.mesh.faces == tgt_lm[i]).any(axis=1))[0])
            tri[i] = face
            bary[i] = (rv.mesh.faces[face] == tgt_lm[i]).astype(float)
        # landmarks that snap to one vertex on either side (the inner lips of a closed
        # mouth) count once
        _, first_s = np.unique(src_lm, return_index=True)
        _, first_t = np.unique(tgt_lm, return_index=True)
        keep = np.intersect1d(first_s, first_t)
        exact = EXACT
        bv = boundary_loops(rv.mesh)[0]
        tgt_b = bv[cKDTree(rv.mesh.vertices[bv]).query(X[ring])[1]]
        nb = BOUNDARY if BOUNDARY else 0
        lm = Landmarks(src_lm[keep], tgt_lm[keep],
                       src_b[:nb] if nb else np.zeros(0, dtype=np.int64),
                       tgt_b[:nb] if nb else np.zeros(0, dtype=np.int64),
                       interior_target_faces=tri[keep] if exact else None,
                       interior_target_barycentric=bary[keep] if exact else None)
        reg = register_landmarks(r0.mesh, rv.mesh, lm, f=f, g=g)
        secs = time.perf_counter() - t0
        sf, w = r0.source_faces[on_face], r0.barycentric[on_face]
        truth = np.einsum("kc,kcd->kd", w, X[local[sf]])
        diag = float(np.linalg.norm(X.max(0) - X.min(0)))
        lips = np.zeros(len(truth), dtype=bool)
        lips[cKDTree(X[mouth]).query(truth)[0] < 0.015] = True
        fz, gz = to_complex(f.uv), to_complex(g.uv)
        c = np.vdot(fz[src_lm[keep]], gz[tgt_lm[keep]])
        X_rot, _, _ = surface_points(g, to_uv(fz * c / abs(c)))
        nearest = rv.mesh.vertices[cKDTree(rv.mesh.vertices).query(r0.mesh.vertices)[1]]
        errors = {m: 100 * np.linalg.norm(P[on_face] - truth, axis=1) / diag
                  for m, P in (("reg", reg.mesh.vertices), ("rot", X_rot), ("nn", nearest))}
        cells = []
        for part in (lips, ~lips):
            for m in ("reg", "rot", "nn"):
                e = errors[m][part]
                cells += [f"{e.mean():.3f}", f"{np.percentile(e, 95):.3f}"]
        rows.append(f"| {name} | {rv.mesh.n_vertices} | {keep.size} | " + " | ".join(cells)
                    + f" | {reg.info['folds']} | {secs:.1f} |")
        print(rows[-1], file=sys.stderr, flush=True)
    write_table(rows, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
