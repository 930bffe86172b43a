"""Small meshes that used to take seconds (issue 33), as counts, not times."""

from __future__ import annotations

import warnings

import numpy as np

from bemap.mesh import TriMesh, remove_unreferenced
from bemap.parameterization import balanced_disk_map


def slit_grid(n: int = 24, hole: tuple[int, int] = (8, 15), row: int = 11) -> TriMesh:
    """An n x n vertex grid with a square hole, slit along vertex row `row` from the rim
    to the hole (the slit's vertices doubled below it): a planar disk of 960 faces whose
    BEM map folds along the slit (191 folded faces before the repair)."""
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    V = np.c_[ii.ravel(), jj.ravel(), np.zeros(n * n)].astype(float)
    i, j = (a.ravel() for a in np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij"))
    keep = ~((hole[0] <= i) & (i < hole[1]) & (hole[0] <= j) & (j < hole[1]))
    i, j = i[keep], j[keep]
    a, b, c, d = i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1
    F = np.concatenate([np.c_[a, b, c], np.c_[a, c, d]])
    below = np.tile((j == row - 1) & (i < hole[0]), 2)
    path = np.arange(hole[0] + 1) * n + row
    copy = np.full(n * n, -1)
    copy[path] = n * n + np.arange(path.size)
    Fb = F[below]
    F[below] = np.where(copy[Fb] >= 0, copy[Fb], Fb)
    return remove_unreferenced(TriMesh(np.vstack([V, V[path]]), F)).mesh


def test_the_slit_grid_is_repaired_locally_in_one_round_and_few_evaluations():
    mesh = slit_grid()
    assert mesh.n_faces == 960
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # its four corner ears
        result = balanced_disk_map(mesh)
    repair = result.info["fold_repair"]
    assert repair["folds_before"] > 100 and result.info["folds"] == 0
    assert repair["path"] == "local" and repair["local"]["rounds"] == 1
    assert len(result.bem.evaluations) <= 8
    # the repair keeps the map: better than the folded BEM map on both measures
    assert repair["measures_after"]["angle_mean"] < repair["measures_before"]["angle_mean"]
    assert repair["measures_after"]["area_sd"] < repair["measures_before"]["area_sd"]


def test_a_monotone_g_is_settled_near_the_bound_in_few_evaluations():
    """The shared cowboy hat (4,604 faces): g(beta) falls all the way from 0 to 1, and the
    default search walked to the bound in 23 evaluations (2.1 s), then gave the conformal
    end's own map. The probe near the bound settles it in 8, with the same map."""
    from bemap.io import read_mesh
    from tests.conftest import shared_mesh

    mesh = read_mesh(shared_mesh("disk/cowboy_hat.ply"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")      # beta* at the bound
        result = balanced_disk_map(mesh)
    assert result.info["beta_at_bound"] and result.beta == 0.0
    assert len(result.bem.evaluations) <= 9
    assert result.info["folds"] == 0
