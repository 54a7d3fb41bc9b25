"""jumpctl.ocp.structured: the assembled derivatives against CasADi's AD."""

import casadi as ca
import numpy as np
import pytest
from jumpctl.ocp.jump import JumpOcp, JumpOcpSettings


@pytest.mark.parametrize(
    "settings",
    [
        JumpOcpSettings(layout="flat", nodes=3, free_squat_knee_range_rad=(0.7, 1.9)),
        JumpOcpSettings(layout="toe", nodes=3, transcription="shooting"),
        JumpOcpSettings(layout="no_link", nodes=3),
    ],
    ids=["collocation-flat-free-squat", "shooting-toe", "collocation-no-link"],
)
def test_assembled_derivatives_equal_casadis(leg, rng, settings):
    """The per-function Jacobian and Lagrangian Hessian equal CasADi's AD of the whole NLP."""
    ocp = JumpOcp(leg, settings)
    x, f, g = ocp.nlp["x"], ocp.nlp["f"], ocp.nlp["g"]
    lam_f, lam_g = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    ref_j = ca.Function("j", [x], [ca.jacobian(g, x)])
    ref_h = ca.Function(
        "h", [x, lam_f, lam_g], [ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])]
    )
    lo = np.where(np.isfinite(ocp.lbw), ocp.lbw, -1.0)
    hi = np.where(np.isfinite(ocp.ubw), ocp.ubw, 1.0)
    for _ in range(3):
        w = rng.uniform(lo, np.maximum(hi, lo))
        lf, lg = rng.normal(), rng.normal(size=g.numel())
        j_ref = np.array(ca.densify(ref_j(w)))
        j = np.array(ca.densify(ocp.derivatives["jac_g"](w, [])[1]))
        assert np.abs(j - j_ref).max() <= 1e-9 * max(1.0, np.abs(j_ref).max())
        h_ref = np.array(ca.densify(ref_h(w, lf, lg)))
        h = np.array(ca.densify(ocp.derivatives["hess_lag"](w, [], lf, lg)))
        assert np.abs(h - h_ref).max() <= 1e-9 * max(1.0, np.abs(h_ref).max())


def test_structured_nlp_rejects_a_nonaffine_input():
    from jumpctl.ocp.structured import StructuredNlp

    from jumpctl.exceptions import ModelError

    z = ca.SX.sym("z")
    fn = ca.Function("sq", [z], [z**2])
    w = ca.MX.sym("w", 2)
    rec = StructuredNlp()
    (y,) = rec.call(fn, 1, ca.sin(w[0]))
    with pytest.raises(ModelError, match="affine"):
        rec.finalize(w, y, w[1])


def _packed_classes(rec):
    return {p.H.class_name() for p in rec._packed.values()}


def test_compiled_derivatives_equal_the_interpreted_ones_bitwise(leg, rng):
    """The C-compiled Jacobian and Hessian blocks give the same numbers, bit for bit."""
    from jumpctl.model import fast

    settings = JumpOcpSettings(layout="toe", nodes=3)
    native = JumpOcp(leg, settings)  # the shared cache: built once, as in a solve
    with fast.disabled():
        interpreted = JumpOcp(leg, settings)
    assert native.native_derivatives and not interpreted.native_derivatives
    lo = np.where(np.isfinite(native.lbw), native.lbw, -1.0)
    hi = np.where(np.isfinite(native.ubw), native.ubw, 1.0)
    for _ in range(2):
        w = rng.uniform(lo, np.maximum(hi, lo))
        lf, lg = rng.normal(), rng.normal(size=native.lbg.size)
        for name, args in (("jac_g", (w, [])), ("hess_lag", (w, [], lf, lg))):
            a = native.derivatives[name](*args)
            b = interpreted.derivatives[name](*args)
            a, b = (a[-1], b[-1]) if isinstance(a, (list, tuple)) else (a, b)
            assert a.sparsity() == b.sparsity()
            assert np.array_equal(np.array(a.nonzeros()), np.array(b.nonzeros())), name


def test_native_blocks_are_external_and_fall_back_without_a_compiler(tmp_path, monkeypatch):
    """Compiled when a compiler exists; interpreted (with a warning on a failed build) if not."""
    import shutil

    from jumpctl.ocp import compiled
    from jumpctl.ocp.structured import StructuredNlp

    monkeypatch.setenv("JUMPCTL_CACHE", str(tmp_path))
    false = shutil.which("false")  # a "compiler" that always fails

    def record():
        z = ca.SX.sym("z", 2)
        fn = ca.Function("f_sq", [z], [ca.vertcat(z[0] * z[1], ca.sin(z[1]))])
        w = ca.MX.sym("w", 2)
        rec = StructuredNlp()
        (y,) = rec.call(fn, 1, w)
        rec.finalize(w, y[0], y[1])
        return rec

    assert _packed_classes(record()) == {"External"}
    monkeypatch.setattr(compiled.shutil, "which", lambda name: None)
    assert _packed_classes(record()) == {"SXFunction"}
    shutil.rmtree(tmp_path / "blocks")
    monkeypatch.setattr(compiled.shutil, "which", lambda name: false)
    with pytest.warns(RuntimeWarning, match="interpreted"):
        assert _packed_classes(record()) == {"SXFunction"}
    assert not list((tmp_path / "blocks").glob("*.so")), "a failed build left a library"
