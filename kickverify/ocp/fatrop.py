"""The kick OCP in stage form, for the structure-exploiting interior-point solver Fatrop.

Fatrop (shipped in the ``casadi`` wheel: ``nlpsol(..., "fatrop", ...)``) solves NLPs of optimal-
control form: decision variables in stage order x₀, w₀, x₁, w₁, …, x_N; for every stage k the
gap-closing rows x_{k+1} − F_k(x_k, w_k) = 0 first (an identity block on x_{k+1}), then the
stage's own constraints g_k(x_k, w_k); a cost Σ ℓ_k(x_k, w_k). Its Riccati factorisation costs
O(N) where a general sparse KKT factorisation (IPOPT + MUMPS) pays for fill-in and pivoting.

The transcription of :mod:`kickverify.ocp.problem` (trapezoidal collocation with implicit
dynamics) couples knot k+1 with knot k through a_{k+1} as well as through q and v, and it has
variables that belong to no knot (the free durations T₁, T₂, the edge offset s) and constraints
that join distant knots (the contact knots and the follow-through compare with the impact knot).
The stage form lifts all of it into the state, without changing the feasible set or the cost:

- state   x_k = (q_k, v_k, a_k, u_k, T₁, T₂, s, v_d, p_d), control w_k = (a_{k+1}, u_{k+1});
- gap     q_{k+1} = q_k + h_k/2 (v_k + v_{k+1}),  v_{k+1} = v_k + h_k/2 (a_k + a_{k+1}),
          a_{k+1}, u_{k+1} from w_k, and T₁, T₂, s, v_d, p_d constant (zero dynamics), with
          h_k from the knot times (N₁ intervals of T₁/N₁, the contact, N₂ of T₂/N₂);
- v_d and p_d are the impact's foot speed along the kick and contact point along the kick,
  pinned at the impact stage (v_d = v_dir(q_i, v_i, s), p_d = p_c(q_i, s)·d) and compared
  with at the contact stages and at the follow-through stage;
- the actuator-rate regulariser (u_{k+1} − u_k)² is stage k's cost, the objective the impact
  stage's, the price on time stage 0's.

Every variable of the collocation NLP appears once in the stage form (the globals N + 1 times,
equal by the gaps), so a point of one maps to a point of the other with the same cost:
:meth:`StagedNLP.lift` and :meth:`StagedNLP.select`. ``tests/test_ocp_fatrop.py`` checks that
IPOPT on the collocation NLP and Fatrop on the stage form reach the same optimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

N_GLOBAL = 5  #: T1, T2, s, v_d, p_d carried in every stage's state


@dataclass
class StagedNLP:
    nlp: dict | None          #: x, f, g (CasADi SX); None when loaded from the compile cache
    bounds: dict              #: lbx, ubx, lbg, ubg (numpy)
    structure: dict           #: N, nx, nu, ng (Fatrop's manual structure) and equality
    select_index: np.ndarray  #: for each collocation variable its position in the stage vector
    nX: int                   #: state size
    nW: int                   #: control size
    nf: int                   #: free leg coordinates
    na: int                   #: actuators
    impact_function: object = None  #: casadi.Function: impact stage's state -> (v_dir, p_d)
    impact_stage: int = 0
    outputs: object = None          #: casadi.Function: collocation x -> KickOCP.outputs

    def select(self, z: np.ndarray) -> np.ndarray:
        """The collocation NLP's variables (KickOCP's layout) from a stage-form point."""
        return np.asarray(z, float).ravel()[self.select_index]

    def lift(self, x: np.ndarray) -> np.ndarray:
        """A stage-form point from a collocation point ``x`` (the lifted v_d, p_d evaluated at
        its impact knot)."""
        x = np.asarray(x, float).ravel()
        z = np.zeros(self.nz)
        z[self.select_index] = x
        nf, na, N = self.nf, self.na, self.structure["N"]
        for k in range(N + 1):
            o = self._state_offset(k) + 3 * nf + na
            z[o:o + 3] = x[:3]
            if k < N:  # the control repeats the next state's a and u
                ox, ow = self._state_offset(k + 1), self._state_offset(k) + self.nX
                z[ow:ow + nf + na] = z[ox + 2 * nf:ox + 3 * nf + na]
        oi = self._state_offset(self.impact_stage)
        v_dir, p_d = (float(y) for y in self.impact_function(z[oi:oi + self.nX]))
        for k in range(N + 1):
            o = self._state_offset(k) + 3 * nf + na
            z[o + 3:o + 5] = v_dir, p_d
        return z

    def _state_offset(self, k: int) -> int:
        return k * (self.nX + self.nW)

    @property
    def nz(self) -> int:
        N = self.structure["N"]
        return N * (self.nX + self.nW) + self.nX

    def layout(self) -> dict:
        """The numbers that rebuild this object without its expressions (the compile cache)."""
        s = self.structure
        return dict(fatrop_N=np.array(s["N"]), fatrop_nx=np.array(s["nx"]), fatrop_nu=np.array(s["nu"]),
                    fatrop_ng=np.array(s["ng"]), fatrop_equality=np.array(s["equality"]),
                    fatrop_select=self.select_index, fatrop_dims=np.array([self.nX, self.nW, self.nf, self.na,
                                                                            self.impact_stage]))

    @classmethod
    def from_layout(cls, payload: dict, impact_function, outputs) -> "StagedNLP":
        nX, nW, nf, na, ki = (int(v) for v in payload["fatrop_dims"])
        structure = dict(N=int(payload["fatrop_N"]), nx=[int(v) for v in payload["fatrop_nx"]],
                         nu=[int(v) for v in payload["fatrop_nu"]], ng=[int(v) for v in payload["fatrop_ng"]],
                         equality=[bool(v) for v in payload["fatrop_equality"]])
        bounds = {k: payload[k] for k in ("lbx", "ubx", "lbg", "ubg")}
        return cls(nlp=None, bounds=bounds, structure=structure, select_index=payload["fatrop_select"], nX=nX, nW=nW,
                   nf=nf, na=na, impact_function=impact_function, impact_stage=ki, outputs=outputs)


def build_staged(ocp) -> StagedNLP:
    """The stage form of ``ocp`` (a :class:`~kickverify.ocp.problem.KickOCP`): the same
    constraints and cost as ``KickOCP.build``, ordered for Fatrop (module docstring)."""
    import casadi as ca

    from kickverify.errors import SpecError
    # the transcription's settings come with the problem (kickverify.ocp.problem), so this module
    # does not import it back
    st = ocp.settings
    DISTANCE_SCALE, FOOT_CLEARANCE, RAMP_TIME, TIME_PRICE = (st[k] for k in (
        "distance_scale", "foot_clearance", "ramp_time", "time_price"))
    ENVELOPE_MARGIN = ocp.envelope_margin
    # a derived problem (ocp.standing) adds rows and costs through hooks; the stage form writes the
    # kicking-leg problem only
    changed = ocp.changed_hooks()
    if changed:
        raise SpecError(f"solver fatrop: {type(ocp).__name__} changes {', '.join(changed)}, which the stage form "
                        "does not write; use solver ipopt")
    from kickverify.task.ball import launch_distance

    leg, spec, sc = ocp.leg, ocp.spec, ocp.scenario
    n, na, N = leg.nq, len(leg.actuators), ocp.N
    C = ca.DM(leg.coupling)
    act = sc.actuators
    A = act.actuation
    stall, no_load = act.stall, act.no_load
    rnea = ocp.dyn.rnea()
    place = ocp.dyn.frame_placement(leg.contact)
    place_sole = ocp.dyn.frame_placement(leg.sole)
    jac = ocp.dyn.frame_jacobian(leg.contact, "LOCAL_WORLD_ALIGNED")
    crba = ocp.dyn.crba()
    free = ocp.free = [i for i in range(n) if i not in ocp.frozen]
    nf = len(free)
    nX, nW = 3 * nf + na + N_GLOBAL, nf + na
    X = [ca.SX.sym(f"x{k}", nX) for k in range(N + 1)]
    W = [ca.SX.sym(f"w{k}", nW) for k in range(N)]

    from kickverify.ocp.templates import with_frozen

    def full(vf, const):
        return with_frozen(vf, const, free)

    def unpack(x):
        q, v, a = x[:nf], x[nf:2 * nf], x[2 * nf:3 * nf]
        u = x[3 * nf:3 * nf + na]
        g = x[3 * nf + na:]
        return q, v, a, u, g[0], g[1], g[2], g[3], g[4]

    def edge_point(qt, s):
        p, R = place(qt)
        r = s * R[:, 1]
        J6 = jac(qt) @ C
        J = J6[:3, :] - ca.skew(r) @ J6[3:, :]
        return p + r, J, R

    zero = np.zeros(n)
    tau_scale = np.maximum(np.abs(A.T) @ stall, 1.0)
    m = ENVELOPE_MARGIN
    d = ca.DM(ocp.direction)
    ki = ocp.N1
    k_ext = ocp.N1 + ocp.Nc + max(2, ocp.N2 // 4) if ocp.follow_through > 0 else None
    g, lbg, ubg, nx_s, nu_s, ng_s = [], [], [], [], [], []
    cost = 0

    def add(rows, expr, lo, hi):
        expr = ca.vec(expr)
        size = expr.shape[0]
        rows.append(expr)
        lbg.extend(np.broadcast_to(lo, size).tolist())
        ubg.extend(np.broadcast_to(hi, size).tolist())
        return size

    impact_out = None
    for k in range(N + 1):
        q, v, a, u, T1, T2, S, vd, pd = unpack(X[k])
        Q, V, Acc = full(q, leg.q_stance), full(v, zero), full(a, zero)
        qt, vt, at = C @ Q, C @ V, C @ Acc
        rows, count = [], 0
        if k < N:
            # gap-closing rows first: x_{k+1} - F(x_k, w_k)
            a1, u1 = W[k][:nf], W[k][nf:]
            h = ocp._knot_time(k + 1, T1, T2) - ocp._knot_time(k, T1, T2)
            v1 = v + h / 2 * (a + a1)
            q1 = q + h / 2 * (v + v1)
            F = ca.vertcat(q1, v1, a1, u1, T1, T2, S, vd, pd)
            rows.append(X[k + 1] - F)
            lbg.extend([0.0] * nX)
            ubg.extend([0.0] * nX)
        # the stage's own constraints, as KickOCP.build has them at knot k
        if k in (0, N):
            # rest at the stance: equality rows (a variable with equal bounds is a zero-width
            # interval to an interior-point method without IPOPT's removal of fixed variables)
            count += add(rows, ca.vertcat(q - leg.q_stance[free], v), 0.0, 0.0)
        tau = C.T @ rnea(qt, vt, at)
        count += add(rows, (tau - ca.DM(A.T) @ (stall * u)) / tau_scale, 0.0, 0.0)
        count += add(rows, *act.casadi_rows(u, ca.DM(A) @ V / no_load, m))
        p, _ = place(qt)
        ps, _ = place_sole(qt)
        t_k = ocp._knot_time(k, T1, T2)
        ramp = ca.fmin(1.0, (ca.fmin(t_k, T1 + ocp.t_contact + T2 - t_k) / RAMP_TIME) ** 2)
        count += add(rows, ca.vertcat(p[2], ps[2] - FOOT_CLEARANCE * ramp) - ocp.floor, 0.0, np.inf)
        if k < N:
            V1, A1 = full(v1, zero), full(a1, zero)
            v_mid = (V + V1) / 2 + h * (Acc - A1) / 8
            count += add(rows, *act.casadi_rows((u + u1) / 2, ca.DM(A) @ v_mid / no_load, m))
            cost = cost + 1e-4 * ca.sumsqr(u1 - u) / N
        if k == 0:
            if ocp.objective == "min-time":
                cost = cost + T1
            else:
                cost = cost + TIME_PRICE * (T1 + T2)
        if k == ki:
            p_c, J, R_i = edge_point(qt, S)
            v_c = J @ V
            rel = ocp.ball_centre - p_c
            count += add(rows, ca.sumsqr(rel) - spec.ball_radius ** 2, 0.0, 0.0)
            if sc.contact_width > 0 or not ocp.sagittal:
                count += add(rows, ca.dot(rel, R_i[:, 1]), 0.0, 0.0)
            normal = rel / spec.ball_radius
            v_n = ca.dot(v_c, normal)
            count += add(rows, v_n, 0.0, np.inf)
            v_dir = ca.dot(v_c, d)
            count += add(rows, ca.vertcat(vd - v_dir, pd - ca.dot(p_c, d)), 0.0, 0.0)
            M = C.T @ crba(qt) @ C
            m_eff = 1.0 / ca.dot(normal, J @ ca.solve(M, J.T @ normal))
            launch = v_n * (1 + spec.restitution) * m_eff / (m_eff + spec.ball_mass) * normal
            v_ball = ca.dot(launch, d)
            v_h = ca.sqrt(launch[0] ** 2 + launch[1] ** 2 + 1e-12)
            distance = launch_distance(v_h, launch[2], sc.ball, xp=ca) * v_ball / v_h
            if ocp.objective == "min-time":
                count += add(rows, v_dir, spec.target_speed, np.inf)
            elif ocp.objective == "foot-speed":
                cost = cost - v_dir
            elif ocp.objective == "ball-speed":
                cost = cost - v_ball
            else:
                cost = cost - distance / DISTANCE_SCALE
            impact_out = (X[k], [v_dir, ca.dot(p_c, d)], [v_dir, v_ball, m_eff, v_n, distance, launch, S])
        if ki < k <= ki + ocp.Nc:
            _, J_k, _ = edge_point(qt, S)
            count += add(rows, ca.dot(J_k @ V, d) - vd, 0.0, np.inf)
        if k == k_ext:
            p_ext, _, _ = edge_point(qt, S)
            count += add(rows, ca.dot(p_ext, d) - pd, ocp.follow_through, np.inf)
        g.extend(rows)
        nx_s.append(nX)
        nu_s.append(nW if k < N else 0)
        ng_s.append(count)

    z = ca.vertcat(*[ca.vertcat(X[k], W[k]) for k in range(N)], X[N])
    # bounds: the collocation NLP's, on the states; the controls repeat the next state's a and u
    lo_q, hi_q, vl = ocp._box()
    lbx, ubx = [], []
    for k in range(N + 1):
        lq, hq = lo_q[free].copy(), hi_q[free].copy()
        lv, hv = -vl[free], vl[free].copy()
        if k in (0, N):  # pinned by equality rows instead
            lq, hq = np.full(nf, -np.inf), np.full(nf, np.inf)
            lv, hv = np.full(nf, -np.inf), np.full(nf, np.inf)
        glo = [ocp.t_bounds[0]] * 2 + [-sc.half_width] if k == 0 else [-np.inf] * 3
        ghi = [ocp.t_bounds[1]] * 2 + [sc.half_width] if k == 0 else [np.inf] * 3
        lbx += [*lq, *lv, *[-ocp.A_BIG] * nf, *[-m] * na, *glo, -np.inf, -np.inf]
        ubx += [*hq, *hv, *[ocp.A_BIG] * nf, *[m] * na, *ghi, np.inf, np.inf]
        if k < N:
            lbx += [-np.inf] * nW
            ubx += [np.inf] * nW
    lbg, ubg = np.array(lbg), np.array(ubg)
    # where each collocation variable (T1, T2, s, vec(Q), vec(V), vec(A), vec(U)) sits
    off = lambda k: k * (nX + nW)  # noqa: E731
    sel = [off(0) + 3 * nf + na + i for i in range(3)]
    for block, width in ((0, nf), (nf, nf), (2 * nf, nf), (3 * nf, na)):
        sel += [off(k) + block + j for k in range(N + 1) for j in range(width)]
    staged = StagedNLP(nlp=dict(x=z, f=cost, g=ca.vertcat(*g)),
                       bounds=dict(lbx=np.array(lbx), ubx=np.array(ubx), lbg=lbg, ubg=ubg),
                       structure=dict(N=N, nx=nx_s, nu=nu_s, ng=ng_s, equality=[bool(a == b) for a, b in zip(lbg, ubg)]),
                       select_index=np.array(sel), nX=nX, nW=nW, nf=nf, na=na)
    staged.impact_function = ca.Function("impact_lift", [impact_out[0]], impact_out[1])
    staged.impact_stage = ki
    # KickOCP.outputs on the collocation variables: the impact stage's state picked out of them
    xc = ca.SX.sym("x", len(sel))
    pick = np.array(sel)
    oi = off(ki)
    state = ca.vertcat(*[xc[int(np.where(pick == oi + j)[0][0])] for j in range(3 * nf + na)],
                       xc[0], xc[1], xc[2], 0.0, 0.0)
    staged.outputs = ca.Function("outputs", [xc], ca.Function("o", [impact_out[0]], impact_out[2])(state))
    return staged
