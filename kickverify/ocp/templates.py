"""An NLP written as a few template functions mapped over the knots, with its exact derivatives.

CasADi's ``nlpsol`` differentiates a flat SX problem as one graph: for the 3-D kick (2 023
variables, 5 327 rows) the constraint Jacobian and the Hessian of the Lagrangian cost 4–5 s to
build, every time, although every knot's rows are the same function of that knot's variables.
Here each kind of row is one SX function of its own few variables (a knot's q, v, a, u and the
durations; an interval's two knots) and numeric parameters (the knot's time coefficients); its
Jacobian and its Hessian of λᵀg are differentiated once, on the template, and mapped over the
instances. The rows that join distant knots (the impact, the contact, the objective) stay one SX
function of all the variables, small enough to differentiate whole.

The pieces' derivatives are scattered into the NLP's sparse matrices by constant index maps
(:class:`TemplatedNLP`): the Jacobian's nonzeros by a permutation (every row belongs to one
piece), the Hessian's upper triangle by a 0/1 summation matrix (the durations, and the variables
two neighbouring pieces share, collect several pieces' terms). The rows come out in the order
the pieces were added, instance by instance, so the NLP is the flat one's row for row; the
functions are handed to ``nlpsol`` as ``jac_g``, ``grad_f`` and ``hess_lag``.
``tests/test_ocp_templates.py`` checks g, f and both derivatives against CasADi's own on the
flat problem.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: gcc flags of the templates' library unless ``$KICKVERIFY_CFLAGS`` says otherwise. -O0 compiles
#: the OP2X's 2.2 MB of C in 1.9-2.3 s, -O1 in 8.4-8.5 s; -O1's code is twice as fast (the knots'
#: Hessian 1.1 against 2.2 ms per evaluation), 0.3-0.8 s per 3-D solve. The compile runs while the
#: improved design aimed is made for the analytic start (4-5 s), so at -O0 a leg's first 3-D
#: solve takes no longer than its later ones (bench/README.md, "The 3-D OCP from knot templates").
TEMPLATE_FLAGS = ("-O0",)


@dataclass
class _Piece:
    g: object          #: casadi.Function (z, p) -> g   (mapped) or (x) -> g (global)
    jac: object        #: the same inputs -> dg/dz
    hess: object       #: (z, p, lam) -> d²(lamᵀg)/dz²  or (x, lam_f, lam) -> d²(lam_f f + lamᵀg)/dx²
    idx: np.ndarray | None   #: (nz, K): the NLP variable behind each template input, per instance
    par: np.ndarray | None   #: (np, K): the numeric parameters per instance
    ng: int            #: rows per instance
    K: int             #: instances
    lbg: np.ndarray    #: (ng K,)
    ubg: np.ndarray
    f: object = None   #: global piece: casadi.Function x -> (f, grad f), or None


class TemplatedNLP:
    """Builder: ``add_mapped`` / ``add_global`` in row order, then :meth:`functions`."""

    def __init__(self, nx: int):
        self.nx = int(nx)
        self.pieces: list[_Piece] = []

    def add_mapped(self, z, p, g, lbg, ubg, idx, par):
        """Rows ``g(z, p)`` (SX of the template symbols ``z`` and ``p``) for every column of
        ``idx`` (which NLP variable each entry of z is, per instance) and ``par`` (p's values)."""
        import casadi as ca

        idx = np.asarray(idx, dtype=np.int64).reshape(z.shape[0], -1)
        K = idx.shape[1]
        par = np.asarray(par, float).reshape(p.shape[0], K)
        if idx.min() < 0 or idx.max() >= self.nx:
            raise ValueError("a template input is not an NLP variable")
        for k in range(K):
            if len(set(idx[:, k])) != idx.shape[0]:
                raise ValueError(f"instance {k} binds one NLP variable to two template inputs")
        ng = g.shape[0]
        lam = ca.SX.sym("lam", ng)
        name = f"kv_template{sum(pc.idx is not None for pc in self.pieces)}"  # its name in a compiled library
        self.pieces.append(_Piece(
            g=ca.Function(f"{name}_g", [z, p], [g]),
            jac=ca.Function(f"{name}_jac", [z, p], [ca.jacobian(g, z)]),
            hess=ca.Function(f"{name}_hess", [z, p, lam], [ca.hessian(ca.dot(lam, g), z)[0]]),
            idx=idx, par=par, ng=ng, K=K,
            lbg=np.tile(np.broadcast_to(np.asarray(lbg, float), (ng,)), K),
            ubg=np.tile(np.broadcast_to(np.asarray(ubg, float), (ng,)), K)))

    def add_global(self, x, g, lbg, ubg, f=None):
        """Rows ``g(x)`` of all the variables (SX of the NLP's own symbol ``x``), and the
        objective ``f(x)`` (one piece may carry it)."""
        import casadi as ca

        if f is not None and any(pc.f is not None for pc in self.pieces):
            raise ValueError("the objective is given twice")
        ng = g.shape[0]
        lam = ca.SX.sym("lam", ng)
        lam_f = ca.SX.sym("lam_f")
        fx = ca.SX(0.0) if f is None else f
        self.pieces.append(_Piece(
            g=ca.Function("gg", [x], [g]),
            jac=ca.Function("gj", [x], [ca.jacobian(g, x)]),
            hess=ca.Function("gh", [x, lam_f, lam], [ca.hessian(lam_f * fx + ca.dot(lam, g), x)[0]]),
            idx=None, par=None, ng=ng, K=1,
            lbg=np.broadcast_to(np.asarray(lbg, float), (ng,)).copy(),
            ubg=np.broadcast_to(np.asarray(ubg, float), (ng,)).copy(),
            f=None if f is None else ca.Function("gf", [x], [fx, ca.densify(ca.gradient(fx, x))])))

    @property
    def ng(self) -> int:
        return sum(pc.ng * pc.K for pc in self.pieces)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.concatenate([pc.lbg for pc in self.pieces]), np.concatenate([pc.ubg for pc in self.pieces]))

    def compile(self, progress=None):
        """The mapped pieces' derivative templates from a compiled library in the compile cache
        (:mod:`kickverify.ocp.cache`), keyed by the templates themselves (their serialised
        graphs: every number they hold) and the toolchain: a problem of another direction, ball or
        knot count with the same leg reuses it. Returns the entry's CacheInfo; without a compiler
        (or when the compile fails) the templates stay on CasADi's VM (``compiled`` False)."""
        import hashlib
        import os
        import subprocess

        import casadi as ca

        from kickverify.ocp import cache

        mapped = [pc for pc in self.pieces if pc.idx is not None]
        functions = [f for pc in mapped for f in (pc.jac, pc.hess)]
        h = hashlib.sha256()
        for f in functions:
            h.update(f.serialize().encode())
        cflags = cache.flags() if os.environ.get(cache.FLAGS_ENV, "").strip() else list(TEMPLATE_FLAGS)
        parts = dict(kind="knot templates", functions=h.hexdigest(), cflags=cflags)
        key = cache.digest(parts)
        info = cache.CacheInfo(key=key, path=str(cache.entry_dir(key)), hit=False)
        path, why = cache.lookup(key)
        if path is None:
            info.rebuilt, info.reason = bool(why), why
            if progress:
                progress("compiling the knot templates of this leg (once: the compile cache keeps them for every "
                         "direction, ball and knot count; KICKVERIFY_COMPILE=0 skips it)")
            try:
                path, info.generate_s, info.compile_s = cache.store(key, parts, functions, cflags=cflags)
            except (OSError, subprocess.CalledProcessError) as exc:
                info.compiled, info.reason = False, f"not compiled: {exc}"
                return info
        else:
            info.hit = True
        lib = str(path / "lib.so")
        for pc in mapped:
            pc.jac, pc.hess = ca.external(pc.jac.name(), lib), ca.external(pc.hess.name(), lib)
        return info

    def functions(self):
        """(nlp, options): the MX problem {x, f, g} for ``nlpsol`` and its ``jac_g``, ``grad_f``
        and ``hess_lag`` functions (on the compiled templates after :meth:`compile`)."""
        import casadi as ca

        nx, ng = self.nx, self.ng
        x = ca.MX.sym("x", nx)
        p = ca.MX.sym("p", 0)
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", ng)
        gs, jnz, hnz = [], [], []
        j_rows, j_cols, h_rows, h_cols = [], [], [], []
        f, grad = ca.MX(0.0), ca.MX(nx, 1)
        row0 = 0
        for pc in self.pieces:
            lam = lam_g[row0:row0 + pc.ng * pc.K]
            if pc.idx is None:
                gs.append(pc.g(x))
                J, H = pc.jac(x), pc.hess(x, lam_f, lam)
                jr, jc = pc.jac.sparsity_out(0).get_triplet()
                hr, hc = pc.hess.sparsity_out(0).get_triplet()
                j_rows.append(np.asarray(jr) + row0)
                j_cols.append(np.asarray(jc))
                h_rows.append(np.asarray(hr))
                h_cols.append(np.asarray(hc))
                if pc.f is not None:
                    f, grad = pc.f(x)
            else:
                K, nz = pc.K, pc.idx.shape[0]
                Z = ca.reshape(x[pc.idx.ravel(order="F").tolist()], nz, K)
                P = ca.DM(pc.par)
                L = ca.reshape(lam, pc.ng, K)
                gs.append(ca.vec(pc.g.map(K)(Z, P)))
                J, H = pc.jac.map(K)(Z, P), pc.hess.map(K)(Z, P, L)
                # the k-th instance's nonzeros follow the (k-1)-th's, each in the template's order
                jr, jc = (np.asarray(a) for a in pc.jac.sparsity_out(0).get_triplet())
                hr, hc = (np.asarray(a) for a in pc.hess.sparsity_out(0).get_triplet())
                ks = np.arange(K)
                j_rows.append((row0 + ks[:, None] * pc.ng + jr[None, :]).ravel())
                j_cols.append(pc.idx[jc, :].T.ravel())
                h_rows.append(pc.idx[hr, :].T.ravel())
                h_cols.append(pc.idx[hc, :].T.ravel())
            jnz.append(_nonzeros(J))
            hnz.append(_nonzeros(H))
            row0 += pc.ng * pc.K
        g = ca.vertcat(*gs)
        j_sp, j_map = _scatter(ng, nx, np.concatenate(j_rows), np.concatenate(j_cols), upper=False)
        h_sp, h_map = _scatter(nx, nx, np.concatenate(h_rows), np.concatenate(h_cols), upper=True)
        jac = ca.sparsity_cast(j_map(ca.vertcat(*jnz)), j_sp)
        hess = ca.sparsity_cast(h_map(ca.vertcat(*hnz)), h_sp)
        opts = dict(
            jac_g=ca.Function("jac_g", [x, p], [g, jac], ["x", "p"], ["g", "jac_g_x"]),
            grad_f=ca.Function("grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
            hess_lag=ca.Function("hess_lag", [x, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"],
                                 ["triu_hess_gamma_x_x"]))
        return dict(x=x, f=f, g=g), opts


def with_frozen(xf, const, free):
    """The leg's whole coordinate vector (CasADi SX) from its free coordinates ``xf``: coordinate i
    is the next of ``xf`` where i is in ``free``, else the number ``const[i]``."""
    import casadi as ca

    out, fi = [], 0
    for i in range(len(const)):
        if i in free:
            out.append(xf[fi])
            fi += 1
        else:
            out.append(ca.SX(float(const[i])))
    return ca.vertcat(*out)


def _nonzeros(M):
    """An MX matrix's nonzeros as a column (their column-major order)."""
    import casadi as ca

    return ca.sparsity_cast(M, ca.Sparsity.dense(M.nnz(), 1))


def _scatter(nrow, ncol, rows, cols, upper):
    """The sparsity of the entries (rows, cols) (summed where they repeat; the upper triangle
    only when ``upper``) and a function from the contributions' column to its nonzeros."""
    import casadi as ca

    rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
    keep = np.flatnonzero(rows <= cols) if upper else np.arange(rows.size)
    key = cols[keep] * nrow + rows[keep]
    uniq, target = np.unique(key, return_inverse=True)
    u_cols, u_rows = uniq // nrow, uniq % nrow
    colind = np.searchsorted(u_cols, np.arange(ncol + 1)).tolist()
    sp = ca.Sparsity(nrow, ncol, colind, u_rows.tolist())
    n = rows.size
    if keep.size == n and uniq.size == n:  # a permutation: pick the nonzeros in their new order
        order = np.empty(n, np.int64)
        order[target] = np.arange(n)
        return sp, (lambda c: c[order.tolist()])
    S = ca.DM(ca.Sparsity.triplet(uniq.size, n, target.tolist(), keep.tolist()), 1.0)
    return sp, (lambda c: ca.mtimes(S, c))
