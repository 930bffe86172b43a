"""The method contract: one signature for every registered method, BEM fields optional."""

import numpy as np
import pytest

from bemap.errors import MethodOptionError
from bemap.mesh.topology import boundary_loops
from bemap.parameterization import (
    COMMON_OPTIONS,
    METHODS,
    DiskMap,
    method_options,
    parameterize_disk,
    register_method,
)
from bemap.shapes import planar_disk


@pytest.fixture
def scratch_registry():
    """Register methods for one test only."""
    before = dict(METHODS)
    yield
    METHODS.clear()
    METHODS.update(before)


def test_every_registered_method_takes_the_common_options():
    for name in METHODS:
        assert set(COMMON_OPTIONS) <= set(method_options(name)), name


@pytest.mark.parametrize("bad", [
    lambda mesh, backend="auto", paper=False: None,            # options not keyword-only
    lambda mesh, /, *, paper=False: None,                     # no backend
    lambda *, backend="auto", paper=False: None,              # no mesh
])
def test_register_refuses_another_signature(bad, scratch_registry):
    with pytest.raises(TypeError, match=r"expected the signature|takes no backend"):
        register_method("bad")(bad)
    assert "bad" not in METHODS


def test_a_non_bem_method_needs_no_fake_bem_fields(scratch_registry):
    """A Tutte-like method returns a DiskMap with bem None; options are still checked."""

    def uniform_tutte(mesh, /, *, backend="auto", paper=False, radius=1.0):
        return DiskMap(mesh=mesh, uv=np.zeros((mesh.n_vertices, 2)),
                       boundary=boundary_loops(mesh)[0],
                       method="tutte", seconds={"total": 0.0})

    register_method("tutte")(uniform_tutte)
    r = parameterize_disk(planar_disk(3), "tutte", radius=1.0)
    assert r.bem is None and r.beta is None and r.energy is None
    assert r.iterations == 0 and r.energies == () and r.evaluations == ()
    with pytest.raises(MethodOptionError, match="tutte method takes no option beta; it takes: "
                                                "backend, paper, radius"):
        parameterize_disk(planar_disk(3), "tutte", beta=0.3)


def test_bem_methods_report_their_run():
    r = parameterize_disk(planar_disk(4), "conformal")
    assert r.bem is not None and r.beta == r.bem.beta == 0.0
    assert r.energy == r.bem.energy and r.energies == r.bem.energies
