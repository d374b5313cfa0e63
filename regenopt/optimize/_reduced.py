"""Indices of a design as exact functions of the design alone (the ``"reduced"`` NLP).

The ``"lyapunov"`` formulation of :mod:`regenopt.optimize.nlp` keeps the n(n+1)/2 entries of
the scaled covariance S as NLP variables with the Lyapunov rows L(u, s, G) = 0; for the full
car (58 states) that is 1711 variables and rows, and IPOPT's sparse factorisation of that KKT
system is most of the time of a front. Here the same equations are solved numerically per
design instead, and IPOPT sees only the indices y(u) it needs, with exact first and second
derivatives:

* value: G(u) (the delayed columns: :class:`regenopt.lyapunov.DelayExponential` of the
  vehicle block and the filters' part from :func:`filter_split`), the right-hand side
  R = -L(u, 0, G) and S from A_s S + S A_sᵀ + R = 0 (Bartels-Stewart on the scaled matrix
  A_s = D⁻¹ A D with one real Schur form per design for every solve below, the convention of
  :func:`regenopt.lyapunov.solve_unit`); y = Φ(u, s), Φ the registry's formulas
  (:func:`regenopt.h2.indices_from_covariance` on the symbolic X = D S D). A trial design
  that is not stable by the rule of :func:`regenopt.lyapunov.stability` gives NaN to IPOPT,
  which then shortens its step;
* Jacobian: per design variable k one more Lyapunov solve of the same A_s,
  A_s S_k + S_k A_sᵀ + (∂L/∂u_k + ∂L/∂G G_k) = 0, then dy/du = Φ_u + Φ_s s_u;
* Hessian of μ·y: the adjoint P of A_sᵀ P + P A_s + W = 0 (W the symmetric matrix of μ·Φ_s)
  makes ℒ = μ·Φ + π·L stationary in s, so
  ∇²(μ·y) = Zᵀ ∇²ℒ Z + Σ_j (π·∂L/∂G_j) ∇²G_j with Z = [I; s_u; G_u]; the first term is one
  forward-over-reverse product of the SX graph of ℒ, the second the delay exponential's own
  Hessian contraction (with the filter split, the auxiliary unknowns z of its linear rows
  M z = r get their own sensitivities and adjoint ρ, Mᵀ ρ = -(∂ℒ/∂z), in the same way).

The symbols, the Lyapunov rows and the index formulas are those of the ``"lyapunov"`` NLP (one
builder, one registry), so both formulations solve the same problem; only where the linear
algebra is done differs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .. import lyapunov

#: Largest condition number of a filter block's eigenvector matrix accepted by
#: :func:`filter_split` (above it the delayed columns are those of the whole state).
SPLIT_CONDITION_LIMIT = 1e8


@dataclass(frozen=True)
class FilterSplit:
    """The delayed columns of the whole state from those of the vehicle block (exact).

    Attributes
    ----------
    vehicle : tuple of int
        The states x1 whose delayed columns g1 = e^{A11 d} b1 are exponentiated.
    filters : tuple of tuple of int
        The downstream blocks x2 (the weighting filters): no noise enters them, nothing
        outside them depends on them, their own dynamics A22 are constant.
    g1, z : casadi.SX
        Symbols of g1 (column major over the delayed pairs) and of the auxiliary unknowns.
    columns : casadi.SX
        The delayed columns of the whole state, vec of the n x k matrix, as Γ(u, g1, z).
    blocks : tuple of (indices into z, casadi.SX)
        The rows (A11 - λ I) h - (g1 - e^{λ d} b1) = 0 (real and imaginary parts), one block
        per distinct filter pole λ and delayed pair, that define z = (h).
    """

    vehicle: tuple[int, ...]
    filters: tuple[tuple[int, ...], ...]
    g1: Any
    z: Any
    columns: Any
    blocks: tuple[tuple[np.ndarray, Any], ...]


def _downstream_blocks(A_s: Any, b: np.ndarray) -> list[list[int]] | None:
    """The largest set of states that no noise enters and nothing else depends on, with
    constant own dynamics, as its connected blocks (None if there is none)."""
    n = A_s.shape[0]
    nonzero = np.array([[not A_s[i, j].is_zero() for j in range(n)] for i in range(n)])
    T = {k for k in range(n) if not np.any(b[k] != 0.0)}
    changed = True
    while changed:
        changed = False
        for k in sorted(T):
            if any(nonzero[i, k] for i in range(n) if i not in T):
                T.discard(k)
                changed = True
    if not T or len(T) == n:
        return None
    T_list = sorted(T)
    if not all(A_s[i, j].is_constant() for i in T_list for j in T_list):
        return None
    blocks: list[list[int]] = []
    seen: set[int] = set()
    for k in T_list:
        if k in seen:
            continue
        comp, stack = [], [k]
        seen.add(k)
        while stack:
            i = stack.pop()
            comp.append(i)
            for j in T_list:
                if j not in seen and (nonzero[i, j] or nonzero[j, i]):
                    seen.add(j)
                    stack.append(j)
        blocks.append(sorted(comp))
    return blocks


def filter_split(A_s: Any, b: np.ndarray, delays: Sequence[float]) -> FilterSplit | None:
    """Write the delayed columns g = e^{A_s d} b of the whole state through those of the
    vehicle block, exactly, or None where the model has no such structure.

    With the states ordered x = (x1, x2), A_s = [[A11, 0], [A21, A22]], b = (b1, 0) and the
    constant A22 = V Λ V⁻¹ of each downstream block (the weighting filters):
    g1 = e^{A11 d} b1 and, per filter pole λ_i, (V⁻¹ g2)_i = c_i (A11 - λ_i I)⁻¹
    (g1 - e^{λ_i d} b1), c_i = (V⁻¹ A21)_i (= ∫₀^d e^{λ_i (d - s)} c_i e^{A11 s} b1 ds, the
    relation the batch evaluator uses, :mod:`regenopt.batch`). The solves are kept as
    auxiliary unknowns h_i with linear rows; one per conjugate pair (the pair's
    contributions are complex conjugates) and per distinct pole (the filters at the CG and
    at the seats are the same filter).

    Parameters
    ----------
    A_s : casadi.SX
        The scaled state matrix (n x n) of the design symbols.
    b : numpy.ndarray
        The input column of each delayed pair (n, k), constant.
    delays : sequence of float
        The delay d [s] of each pair.
    """
    import casadi as ca

    b = np.asarray(b, dtype=float)
    blocks = _downstream_blocks(A_s, b)
    if blocks is None:
        return None
    n = A_s.shape[0]
    down = {k for f in blocks for k in f}
    x1 = [k for k in range(n) if k not in down]
    n1, k_pairs = len(x1), b.shape[1]
    A11 = A_s[x1, x1]
    eye = ca.DM.eye(n1)
    g1 = ca.SX.sym("g1", n1, k_pairs)
    G = ca.SX(n, k_pairs)
    for a, i in enumerate(x1):
        for kk in range(k_pairs):
            G[i, kk] = g1[a, kk]
    z_parts: list[Any] = []
    rows: list[tuple[np.ndarray, Any]] = []
    h_of: dict[tuple[int, complex], tuple[Any, Any]] = {}
    count = 0
    for f in blocks:
        A22 = np.array(ca.DM(ca.evalf(A_s[f, f])))
        lam, V = np.linalg.eig(A22)
        if not np.all(lam.real < 0) or np.linalg.cond(V) > SPLIT_CONDITION_LIMIT:
            return None
        W = np.linalg.inv(V)
        tol = 1e-12 * np.maximum(np.abs(lam), 1e-300)
        upper, lower = lam.imag > tol, lam.imag < -tol
        if upper.sum() != lower.sum():
            return None
        A21 = A_s[f, x1]
        for kk in range(k_pairs):
            b1 = b[x1, kk]
            g2 = ca.SX.zeros(len(f), 1)
            for i in np.flatnonzero(~lower):
                # the same pole in another block (the CG's and the seats' filters, scaled
                # differently: equal to rounding) shares its unknowns
                key = next((k for k in h_of if k[0] == kk and abs(k[1] - lam[i])
                            <= 1e-9 * abs(lam[i])), (kk, complex(lam[i])))
                if key not in h_of:
                    a_i, w_i = float(lam[i].real), float(lam[i].imag) if upper[i] else 0.0
                    e = np.exp(complex(a_i, w_i) * float(delays[kk]))
                    hr = ca.SX.sym(f"hr{count}", n1)
                    M = A11 - a_i * eye
                    if upper[i]:
                        hi = ca.SX.sym(f"hi{count}", n1)
                        r = ca.vertcat(M @ hr + w_i * hi - (g1[:, kk] - e.real * b1),
                                       M @ hi - w_i * hr + e.imag * b1)
                        z_new = ca.vertcat(hr, hi)
                    else:
                        hi = ca.SX.zeros(n1, 1)
                        r = M @ hr - (g1[:, kk] - e.real * b1)
                        z_new = hr
                    start = sum(int(p.shape[0]) for p in z_parts)
                    rows.append((np.arange(start, start + z_new.shape[0]), r))
                    z_parts.append(z_new)
                    h_of[key] = (hr, hi)
                    count += 1
                hr, hi = h_of[key]
                cr = ca.DM(W[i].real).T @ A21
                ci = ca.DM(W[i].imag).T @ A21
                v_re = cr @ hr - ci @ hi
                v_im = cr @ hi + ci @ hr
                weight = 2.0 if upper[i] else 1.0
                g2 = g2 + weight * (ca.DM(V[:, i].real) * v_re - ca.DM(V[:, i].imag) * v_im)
            for a, i in enumerate(f):
                G[i, kk] = g2[a]
    return FilterSplit(vehicle=tuple(x1), filters=tuple(tuple(f) for f in blocks),
                       g1=ca.vec(g1), z=ca.vertcat(*z_parts), columns=ca.vec(G),
                       blocks=tuple(rows))


class ReducedIndices:
    """y(u), its Jacobian and Σ μ_i ∇²y_i(u) through the numeric covariance (module notes).

    Parameters
    ----------
    u, s, G : casadi.SX
        Symbols of the box position (nv), of the covariance entries (the lower triangle of
        the scaled covariance S, column by column) and of the delayed columns of the whole
        state (column major; empty without a delay).
    rows : casadi.SX
        The Lyapunov rows L(u, s, G), lower triangle of A_s S + S A_sᵀ + q Q_s(G), column by
        column (the same order as ``s``).
    A_s : casadi.SX
        The scaled state matrix A_s(u) (n x n).
    needed, every : casadi.SX
        The indices y = Φ(u, s) the NLP uses, and every index (:meth:`all_indices`).
    delay : DelayExponential or None
        The delayed columns g1(u) it computes, with their derivatives.
    split : FilterSplit, optional
        G = Γ(u, g1, z) with the auxiliary unknowns z of :func:`filter_split` (default: G =
        g1, the delayed columns of the whole state).
    """

    def __init__(self, u: Any, s: Any, G: Any, rows: Any, A_s: Any, needed: Any, every: Any,
                 delay: lyapunov.DelayExponential | None,
                 split: "FilterSplit | None" = None) -> None:
        import casadi as ca

        self.nv = int(u.shape[0])
        self.ny = int(needed.shape[0])
        self.n = int(A_s.shape[0])
        self.delay = delay
        n = self.n
        order = [(i, j) for j in range(n) for i in range(j, n)]   # the order of s
        self._rows_i = np.array([i for i, _ in order])
        self._cols_j = np.array([j for _, j in order])
        self._diag = self._rows_i == self._cols_j
        if split is None:
            g1, z, columns, blocks = G, ca.SX(0, 1), G, []
        else:
            g1, z, columns, blocks = split.g1, split.z, split.columns, split.blocks
        self.nk, self.nz, self.nG = int(g1.shape[0]), int(z.shape[0]), int(G.shape[0])
        self._blocks = [np.asarray(b, dtype=int) for b, _ in blocks]
        aux_rows = ca.vertcat(*[r for _, r in blocks]) if blocks else ca.SX(0, 1)
        F = ca.Function
        self._A = _Fast(F("reduced_state_matrix", [u], [A_s]))
        self._L = _Fast(F("reduced_rows", [u, s, G], [rows]))
        L_G = ca.jacobian(rows, G)
        if ca.depends_on(L_G, ca.vertcat(u, s)):
            raise ValueError("the Lyapunov rows are not linear in the delayed columns with a "
                             "constant coefficient")
        self._L_G = (_Fast(F("reduced_rows_G", [G], [L_G]))(np.zeros(self.nG))[0]
                     if self.nG else np.zeros((rows.shape[0], 0)))
        self._L_u = _Fast(F("reduced_rows_u", [u, s, G], [ca.jacobian(rows, u)]))
        self._gamma = _Fast(F("reduced_columns", [u, g1, z], [columns]))
        self._gamma_jac = _Fast(F("reduced_columns_jac", [u, g1, z],
                                  [ca.jacobian(columns, u), ca.jacobian(columns, g1),
                                   ca.jacobian(columns, z)]))
        if self.nz:
            self._aux = _Fast(F("reduced_aux", [u, g1, z],
                                [aux_rows, *[ca.jacobian(r, z[b]) for b, r in blocks]]))
            self._aux_jac = _Fast(F("reduced_aux_jac", [u, g1, z],
                                    [ca.jacobian(aux_rows, u), ca.jacobian(aux_rows, g1)]))
        self._phi = _Fast(F("reduced_indices", [u, s], [needed]))
        self._phi_all = _Fast(F("reduced_all_indices", [u, s], [every]))
        self._phi_jac = _Fast(F("reduced_indices_jac", [u, s],
                                [ca.jacobian(needed, u), ca.jacobian(needed, s)]))
        # Zᵀ ∇²ℒ Z by forward over reverse, ℒ = μ·Φ + π·L(u, s, Γ) + ρ·M, w = (u, s, g1, z),
        # Z = dw/du
        mu = ca.SX.sym("mu", self.ny)
        pi = ca.SX.sym("pi", rows.shape[0])
        rho = ca.SX.sym("rho", self.nz)
        w = ca.vertcat(u, s, g1, z)
        rows_w = ca.substitute(rows, G, columns) if self.nG else rows
        lagrangian = ca.dot(mu, needed) + ca.dot(pi, rows_w) + ca.dot(rho, aux_rows)
        Z = ca.SX.sym("Z", w.shape[0], self.nv)
        HZ = ca.jtimes(ca.gradient(lagrangian, w), w, Z)
        self._hess = _Fast(F("reduced_hessian", [u, s, g1, z, mu, pi, rho, Z], [Z.T @ HZ]))
        self._cache: tuple[bytes, int, dict[str, Any]] | None = None

    # ---- numeric helpers ---------------------------------------------------------------
    def _unvech(self, v: np.ndarray) -> np.ndarray:
        """The symmetric matrix of lower-triangle entries ``v`` (the order of s)."""
        M = np.zeros((self.n, self.n))
        M[self._rows_i, self._cols_j] = v
        M[self._cols_j, self._rows_i] = v
        return M

    def _vech(self, M: np.ndarray) -> np.ndarray:
        return M[self._rows_i, self._cols_j]

    def _state(self, u: np.ndarray, order: int) -> dict[str, Any]:
        """Everything at ``u`` up to ``order`` (0: S; 1: and its derivatives), cached (IPOPT
        asks for the value and then the derivatives at the same point: the second call
        only adds the derivatives)."""
        key = u.tobytes()
        cached = self._cache is not None and self._cache[0] == key
        if cached and self._cache[1] >= order:
            return self._cache[2]
        with lyapunov._one_blas_thread():
            st = self._cache[2] if cached else self._primal(u)
            if order > 0 and st["ok"]:
                self._derivatives(u, st)
        self._cache = (key, order, st)
        return st

    def _block_inverses(self, blocks: Sequence[np.ndarray]) -> list[tuple[np.ndarray, Any]]:
        """The inverses of the diagonal blocks of M, stacked by block size: (the z indices of
        each block (count, size), the inverses (count, size, size))."""
        out = []
        for size in sorted({len(b) for b in self._blocks}):
            which = [k for k, b in enumerate(self._blocks) if len(b) == size]
            idx = np.array([self._blocks[k] for k in which])
            out.append((idx, np.linalg.inv(np.array([blocks[k] for k in which]))))
        return out

    def _block_solve(self, inverses: list[tuple[np.ndarray, Any]], rhs: np.ndarray,
                     trans: bool = False) -> np.ndarray:
        """M⁻¹ rhs (or M⁻ᵀ rhs) for the block-diagonal M of the auxiliary rows."""
        out = np.empty_like(rhs)
        vector = rhs.ndim == 1
        for idx, inv in inverses:
            part = rhs[idx] if not vector else rhs[idx][..., None]
            res = (inv.transpose(0, 2, 1) if trans else inv) @ part
            out[idx] = res[..., 0] if vector else res
        return out

    def _primal(self, u: np.ndarray) -> dict[str, Any]:
        """g1, z, G and S at ``u`` (``ok`` False where A_s is unstable or not finite)."""
        nk, nz = self.nk, self.nz
        A = self._A(u)[0]
        g1 = self.delay.evaluate(u, order=0)[0] if nk else np.zeros(0)
        st: dict[str, Any] = {"A": A, "g1": g1, "ok": False}
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(g1))):
            return st
        z = np.zeros(nz)
        if nz:
            out = self._aux(u, g1, z)
            inverses = self._block_inverses(out[1:])
            z = self._block_solve(inverses, -out[0].ravel())
            st.update(M_inv=inverses)
        st["z"] = z
        schur = lyapunov.SchurLyapunov(A)
        if not (schur.stable and np.all(np.isfinite(z))):
            return st
        G = self._gamma(u, g1, z)[0].ravel()
        zero = np.zeros(self.n * (self.n + 1) // 2)
        R = self._unvech(self._L(u, zero, G)[0].ravel())
        s = self._vech(schur.solve(R))
        st.update(ok=bool(np.all(np.isfinite(s))), s=s, G=G, schur=schur)
        return st

    def _derivatives(self, u: np.ndarray, st: dict[str, Any]) -> None:
        """Add dg1/du, dz/du, ds/du and dy/du to the state ``st`` of ``u``."""
        nv, nk, nz = self.nv, self.nk, self.nz
        g1, z, s, G = st["g1"], st["z"], st["s"], st["G"]
        J1 = self.delay.evaluate(u, order=1)[1] if nk else np.zeros((0, nv))
        z_u = np.zeros((nz, nv))
        M_g = None
        if nz:
            M_u, M_g = self._aux_jac(u, g1, z)
            z_u = -self._block_solve(st["M_inv"], M_u + M_g @ J1)
        G_u = np.zeros((self.nG, nv))
        if self.nG:
            Gm_u, Gm_g, Gm_z = self._gamma_jac(u, g1, z)
            G_u = Gm_u + Gm_g @ J1 + Gm_z @ z_u
            st.update(Gm_g=Gm_g, Gm_z=Gm_z)
        r = self._L_u(u, s, G)[0] + self._L_G @ G_u
        schur = st["schur"]
        s_u = np.column_stack([self._vech(schur.solve(self._unvech(r[:, k])))
                               for k in range(nv)])
        phi_u, phi_s = self._phi_jac(u, s)
        st.update(J1=J1, M_g=M_g, s_u=s_u, z_u=z_u, phi_s=phi_s, J=phi_u + phi_s @ s_u)

    # ---- the interface of the NLP's callbacks ------------------------------------------
    def evaluate(self, u: Any, order: int = 0) -> tuple[np.ndarray, Any, None]:
        """y (ny) and, for ``order`` 1, dy/du (ny x nv); NaN where the design is unstable
        (IPOPT then shortens its step)."""
        u = np.asarray(u, dtype=float).ravel()
        st = self._state(u, order)
        if not st["ok"]:
            return (np.full(self.ny, np.nan),
                    np.full((self.ny, self.nv), np.nan) if order > 0 else None, None)
        y = self._phi(u, st["s"])[0].ravel()
        return y, (st["J"] if order > 0 else None), None

    def hessian_contraction(self, u: Any, mu: Any) -> np.ndarray:
        """Σ_i mu_i ∇²y_i(u) (nv x nv), module notes."""
        with lyapunov._one_blas_thread():
            return self._hessian_contraction(u, mu)

    def _hessian_contraction(self, u: Any, mu: Any) -> np.ndarray:
        u = np.asarray(u, dtype=float).ravel()
        mu = np.asarray(mu, dtype=float).ravel()
        st = self._state(u, 1)
        if not st["ok"]:
            return np.full((self.nv, self.nv), np.nan)
        gamma = mu @ st["phi_s"]
        W = self._unvech(np.where(self._diag, gamma, 0.5 * gamma))
        P = st["schur"].solve(W, transpose=True)
        pi = np.where(self._diag, 1.0, 2.0) * self._vech(P)
        pi_G = pi @ self._L_G if self.nG else np.zeros(0)
        rho = np.zeros(self.nz)
        if self.nz:
            rho = -self._block_solve(st["M_inv"], pi_G @ st["Gm_z"], trans=True)
        Z = np.vstack([np.eye(self.nv), st["s_u"], st["J1"], st["z_u"]])
        H = self._hess(u, st["s"], st["g1"], st["z"], mu, pi, rho, Z)[0]
        if self.nk:
            mu_g = pi_G @ st["Gm_g"] + (rho @ st["M_g"] if self.nz else 0.0)
            H = H + self.delay.hessian_contraction(u, mu_g)
        return 0.5 * (H + H.T)

    def all_indices(self, u: Sequence[float]) -> np.ndarray | None:
        """Every index at ``u`` (None where the design is unstable)."""
        u = np.asarray(u, dtype=float).ravel()
        st = self._state(u, 0)
        if not st["ok"]:
            return None
        return self._phi_all(u, st["s"])[0].ravel()

    def delayed_columns(self, u: Sequence[float]) -> np.ndarray:
        """The delayed columns of the whole (scaled) state at ``u``, column major."""
        u = np.asarray(u, dtype=float).ravel()
        st = self._state(u, 0)
        return self._gamma(u, st["g1"], st["z"])[0].ravel()


class _Fast:
    """A CasADi function called through its buffer interface (no per-number conversion):
    dense numpy inputs (column major), dense numpy outputs."""

    def __init__(self, function: Any) -> None:
        self.function = function
        self._buffer, self._run = function.buffer()
        self._ins = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self._outs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        for i, a in enumerate(self._ins):
            if function.nnz_in(i) != function.numel_in(i):
                raise ValueError(f"{function.name()}: input {i} is not dense")
            self._buffer.set_arg(i, memoryview(a))
        for i, a in enumerate(self._outs):
            self._buffer.set_res(i, memoryview(a))
        self._shapes = [(function.size1_out(i), function.size2_out(i))
                        for i in range(function.n_out())]
        self._where = [tuple(np.asarray(t, dtype=int)
                             for t in function.sparsity_out(i).get_triplet())
                       for i in range(function.n_out())]

    def __call__(self, *args: Any) -> list[np.ndarray]:
        for a, value in zip(self._ins, args):
            a[:] = np.ravel(np.asarray(value, dtype=float), order="F")
        self._run()
        out = []
        for values, shape, (r, c) in zip(self._outs, self._shapes, self._where):
            dense = np.zeros(shape)
            dense[r, c] = values
            out.append(dense)
        return out
