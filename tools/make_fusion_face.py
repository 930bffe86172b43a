"""Make bemap's built-in face for fusion, ``src/bemap/data/ict_fusion_face.npz``, from the ICT
FaceKit model (MIT, (c) 2020 USC Institute for Creative Technologies).

Usage: python tools/make_fusion_face.py [ICT_FACEKIT.npz]
(default: ../shared/meshes/ict_facekit/ict_facekit.npz beside the checkout)

The FaceKit's face part (forehead to chin, with its eye and mouth holes) with another identity
than the built-in talking head's: the neutral face plus `WEIGHTS` times its six identity
components, in metres. With the 68 Multi-PIE landmarks (the FaceKit README's), renumbered.
`bemap fuse` with no HEAD fuses it into the built-in head, the built-in pair.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "src" / "bemap" / "data" / "ict_fusion_face.npz"

#: the identity: coefficients of the FaceKit's six identity components
WEIGHTS = (4.5, -3.0, 2.4, 0.0, -1.8, 1.5)


def main() -> int:
    src = Path(sys.argv[1]) if len(sys.argv) > 1 else \
        ROOT.parent / "shared" / "meshes" / "ict_facekit" / "ict_facekit.npz"
    d = np.load(src, allow_pickle=False)
    names = [str(n) for n in d["part_names"]]
    F = d["faces"].astype(np.int64)
    face = F[d["face_part"] == names.index("face")]
    used = np.unique(face)
    new = np.full(len(d["vertices"]), -1, dtype=np.int64)
    new[used] = np.arange(used.size)
    V = d["vertices"].astype(np.float64) + np.einsum(
        "k,knd->nd", np.asarray(WEIGHTS), d["identity_offsets"].astype(np.float64))
    lm_file = ROOT.parent / "shared" / "meshes" / "faces_ict" / "ict_landmarks_multipie68.json"
    lm = new[np.array(json.loads(lm_file.read_text())["multipie68"], dtype=np.int64)]
    if (lm < 0).any():
        raise SystemExit("a landmark is off the face part")
    np.savez_compressed(
        OUT, vertices=(V[used] * 0.01).astype(np.float32), faces=new[face].astype(np.int32),
        landmarks68=lm.astype(np.int32), identity_weights=np.array(WEIGHTS),
        source=np.array("ICT FaceKit @da5f95a (github ICT-VGL/ICT-FaceKit), MIT, (c) 2020 USC "
                        "Institute for Creative Technologies; made by tools/make_fusion_face.py"))
    print(f"{OUT}: {used.size} vertices, {len(face)} faces, {OUT.stat().st_size / 1e3:.0f} kB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
