"""Exact NLP derivatives assembled from per-function derivatives (built once per function).

An optimal-control NLP calls the same few SX functions (one collocation interval, one node's
contact wrench, ...) at every node. CasADi's automatic Hessian of the Lagrangian either
differentiates the expanded graph node by node at build time (seconds for the jump) or, on the
MX graph, sweeps it once per colour of the Hessian at every evaluation (tens of ms). Both repeat
the work of one function for each of its calls. This module differentiates each function
**once**: its Jacobian and the Hessian of ``μᵀ F`` in SX, and assembles the NLP's exact
constraint Jacobian and Lagrangian Hessian from mapped calls of those, by constant sparse
scatter matrices.

The contract (checked when the problem is finalised):

* every nonlinear piece of the NLP is a recorded :meth:`StructuredNlp.call` of a CasADi
  ``Function`` whose inputs are **affine** in the decision vector ``w`` (selections, scalings,
  constants);
* the constraints ``g`` are affine in ``w`` and the recorded outputs; the objective ``f`` is
  affine in the outputs plus at most quadratic in ``w``.

Then, with ``z_i = P_t w + c`` the packed inputs of call ``i`` of term ``t``, ``y_i = F_t(z_i)``
its packed outputs, ``g = A w + Σ B_t y + g0`` and ``f = ½ wᵀ Q w + qᵀ w + Σ b_tᵀ y``:

* ``∂g/∂w = A + Σ_t B_t · blkdiag_i(∂F_t/∂z(z_i)) · P_t``;
* ``∇²L = σ Q + Σ_t P_tᵀ · blkdiag_i(∇²_z(μ_iᵀ F_t)(z_i)) · P_t`` with
  ``μ = B_tᵀ λ_g + σ b_t``.

Both are exact (no approximation); a test compares them with CasADi's own derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from jumpctl.exceptions import ModelError

__all__ = ["StructuredNlp"]


@dataclass
class _Packed:
    """A function with one packed input z and one packed output y, and its derivatives."""

    F: ca.Function  # z -> y
    J: ca.Function  # z -> dy/dz
    H: ca.Function  # (z, mu) -> d2(mu . y)/dz2
    nz: int
    ny: int
    native: bool = False  # J and H are the compiled twins


#: This process's packed functions by (native, name, id of the function), with the function
#: itself: a function of a shared phase library (:func:`jumpctl.ocp.library.shared_library`)
#: is differentiated, and its compiled twins loaded, once per process.
_PACKED: dict[tuple, tuple[ca.Function, _Packed]] = {}


@dataclass
class _Term:
    packed: _Packed
    m: int  # number of calls (columns)
    Z: ca.MX  # nz x m, affine in w
    Yv: ca.MX  # placeholder symbol, ny*m x 1 (column-major ny x m)


class StructuredNlp:
    """Records the calls of an NLP's nonlinear functions; builds the solver's derivatives."""

    def __init__(self, native: bool = True) -> None:
        """Start an empty record.

        Args:
            native: Evaluate the Jacobians and Hessians of the recorded functions compiled
                to C (:func:`jumpctl.ocp.compiled.native_functions`; the same numbers,
                several times faster) when a compiler is available; False keeps them in
                CasADi's virtual machine (needed to expand the NLP or to generate its C as a
                whole).
        """
        self._packed: dict[str, _Packed] = {}
        self._terms: list[_Term] = []
        self.native = native
        from jumpctl.model import fast

        # the key of this process's shared packs: compiled twins only where they may be used
        self._compiled = bool(native and fast.enabled())
        #: Whether the derivatives are evaluated compiled (set by :meth:`finalize`).
        self.native_used = False

    def _pack(self, fn: ca.Function) -> _Packed:
        key = fn.name()
        if key in self._packed:
            return self._packed[key]
        shared = _PACKED.get((self._compiled, key, id(fn)))
        if shared is not None:  # this process differentiated (and compiled) it already
            self._packed[key] = shared[1]
            return shared[1]
        zs = []
        for i in range(fn.n_in()):
            if fn.size2_in(i) != 1:
                raise ModelError(f"{key}: input {fn.name_in(i)} must be a column vector")
            zs.append(ca.SX.sym(fn.name_in(i), fn.size1_in(i)))
        z = ca.vertcat(*zs)
        outs = fn(*zs)
        outs = list(outs) if isinstance(outs, (list, tuple)) else [outs]
        y = ca.vertcat(*[ca.vec(o) for o in outs])
        mu = ca.SX.sym("mu", y.numel())
        packed = _Packed(
            F=ca.Function(f"{key}_z", [z], [y]),
            J=ca.Function(f"{key}_jac", [z], [ca.jacobian(y, z)]),
            H=ca.Function(f"{key}_hess", [z, mu], [ca.hessian(ca.dot(mu, y), z)[0]]),
            nz=int(z.numel()),
            ny=int(y.numel()),
        )
        self._packed[key] = packed
        _PACKED[(self._compiled, key, id(fn))] = (fn, packed)  # fn kept alive: its id stays its own
        return packed

    def call(self, fn: ca.Function, m: int, *args) -> list[ca.MX]:
        """Record ``m`` calls of ``fn`` (a mapped call) and return its outputs.

        Args:
            fn: A CasADi Function with column-vector inputs and outputs.
            m: Number of calls.
            *args: One per input: an MX/DM/number of ``size_in × m`` (one column per call) or
                ``size_in × 1`` (the same for every call); affine in the decision vector.

        Returns:
            The outputs, one ``size_out × m`` MX each (placeholders until the NLP is
            finalised).
        """
        packed = self._pack(fn)
        cols = []
        for i, a in enumerate(args):
            a = ca.MX(a) if not isinstance(a, ca.MX) else a
            rows = fn.size1_in(i)
            if a.shape == (rows, 1) and m != 1:
                a = ca.repmat(a, 1, m)
            if a.shape != (rows, m):
                raise ModelError(f"{fn.name()}: input {i} has shape {a.shape}, need ({rows}, {m})")
            cols.append(a)
        Z = ca.vertcat(*cols)
        Yv = ca.MX.sym(f"y{len(self._terms)}", packed.ny * m)
        self._terms.append(_Term(packed, m, Z, Yv))
        Y = ca.reshape(Yv, packed.ny, m)
        out, off = [], 0
        for j in range(fn.n_out()):
            n = fn.size1_out(j) * fn.size2_out(j)
            out.append(Y[off : off + n, :])
            off += n
        return out

    def _go_native(self) -> None:
        """Swap every packed Jacobian and Hessian for its compiled twin.

        The functions themselves stay interpreted: CasADi differentiates the objective through
        them for IPOPT's gradient, and an external function has no derivatives.
        """
        from jumpctl.ocp.compiled import native_functions

        packed = [p for p in self._packed.values() if not p.native]
        if not packed:  # every one was loaded before, in this process
            self.native_used = True
            return
        loaded = native_functions([(p.J, p.H) for p in packed])
        if loaded is None:
            return
        for p, (J, H) in zip(packed, loaded, strict=True):
            p.J, p.H, p.native = J, H, True
        self.native_used = True

    def finalize(self, w: ca.MX, f: ca.MX, g: ca.MX) -> tuple[dict, dict]:
        """The NLP and the solver options with the assembled derivatives.

        Args:
            w: Decision vector (a symbol).
            f: Objective in ``w`` and the recorded outputs.
            g: Constraints in ``w`` and the recorded outputs.

        Returns:
            (nlp, opts): ``{"x", "f", "g"}`` in ``w`` alone and ``{"jac_g", "hess_lag"}`` for
            :func:`casadi.nlpsol`.

        Raises:
            ModelError: a recorded input is not affine in ``w``, or ``g``/``f`` break the
                contract of the module docstring.
        """
        ng = g.numel()
        terms = self._terms
        if self.native:
            self._go_native()
        Yvs = [t.Yv for t in terms]
        # constant matrices of the affine outer layer, from one evaluation each
        outer_in = [w, *Yvs]
        jac_g = [ca.jacobian(g, v) for v in outer_in]
        jac_f = [ca.jacobian(f, v) for v in Yvs]
        hess_f = ca.hessian(f, w)[0]
        Pz = [ca.jacobian(ca.vec(t.Z), w) for t in terms]
        consts = ca.Function("consts", outer_in, [*jac_g, *jac_f, hess_f, *Pz])
        rng = np.random.default_rng(0)
        probes = [[rng.normal(size=v.sparsity().shape) for v in outer_in] for _ in range(2)]
        vals = [consts(*p) for p in probes]
        for a, b in zip(vals[0], vals[1], strict=True):
            # compared on the nonzeros: a dense copy of the constraint Jacobian's constant
            # part (rows x variables) cost seconds per build on a refined mesh
            same = a.sparsity() == b.sparsity()
            if not same or np.abs(np.subtract(a.nonzeros(), b.nonzeros())).max(initial=0) > 1e-9:
                raise ModelError(
                    "structured NLP: g must be affine, f quadratic in w and affine in the "
                    "recorded outputs, and every recorded input affine in w"
                )
        vals = vals[0]
        A = vals[0]
        B = vals[1 : 1 + len(terms)]
        b = vals[1 + len(terms) : 1 + 2 * len(terms)]
        Q = vals[1 + 2 * len(terms)]
        P = vals[2 + 2 * len(terms) :]
        # the NLP in w alone; the objective through the few terms it uses (the take-off's
        # apex, the flight's effort), so that IPOPT's f and ∇f do not evaluate every
        # interval's function (∇f cost 1.5 ms of an iteration's 8 ms of callbacks)
        Y = [ca.vec(t.packed.F.map(t.m)(t.Z)) for t in terms]
        used = [j for j, bt in enumerate(b) if bt.nnz() > 0]
        outer_f = ca.Function("outer_f", [w, *[Yvs[j] for j in used]], [f])
        f_w = outer_f(w, *[Y[j] for j in used])
        g_w = ca.Function("outer_g", outer_in, [g])(w, *Y)
        nlp = {"x": w, "f": f_w, "g": g_w}
        # constraint Jacobian
        p = ca.MX.sym("p", 0)
        jac = ca.MX(A)
        for t, Bt, Pt in zip(terms, B, P, strict=True):
            if Bt.nnz() == 0:
                continue
            blocks = ca.horzsplit(t.packed.J.map(t.m)(t.Z), t.packed.nz)
            jac = jac + ca.mtimes([Bt, ca.diagcat(*blocks), Pt])
        jac_g_fn = ca.Function("nlp_jac_g", [w, p], [g_w, jac], ["x", "p"], ["g", "jac_g_x"])
        # Lagrangian Hessian
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
        H = lam_f * ca.MX(Q)
        for t, Bt, bt, Pt in zip(terms, B, b, P, strict=True):
            mu = ca.mtimes(Bt.T, lam_g) + lam_f * bt.T
            blocks = ca.horzsplit(
                t.packed.H.map(t.m)(t.Z, ca.reshape(mu, t.packed.ny, t.m)), t.packed.nz
            )
            H = H + ca.mtimes([Pt.T, ca.diagcat(*blocks), Pt])
        hess_fn = ca.Function(
            "nlp_hess_l",
            [w, p, lam_f, lam_g],
            [ca.triu(H)],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )
        return nlp, {"jac_g": jac_g_fn, "hess_lag": hess_fn}
