"""Residual and analytic Jacobian of a fit, batched over parameter vectors; a batched Levenberg-Marquardt.

Arrays in, arrays out (no xarray). A model's dynamic stiffness is *linear* in
every parameter (masses, k, c and the tool mass):

    D(w; p) = K - w^2 M + i w C = sum_i p_i G_i(w),

with ``G_i = dD/dp_i`` (the sensitivity matrices of :mod:`harmonic.sensitivity`):
``-w^2 e_j e_j^T`` for the mass of point j, ``-w^2 e_d e_d^T`` for the tool mass
(drive d), ``b_e b_e^T`` for the stiffness and ``i w b_e b_e^T`` for the damping
of element e (``b_e`` its signed incidence row). So ``D`` of S parameter vectors
is one contraction, and the unit-force response ``H = D^{-1} e_d`` one batched
solve. Its derivatives are the direct differentiation of the sensitivity module,
``dH/dp_i = -D^{-1} G_i H``, read through the symmetry of ``D`` (``D^T = D``):
the component j is

    dH_j / dp_i = -(D^{-1} e_j)^T G_i H = -Y_j^T G_i H,     Y_j = D^{-1} e_j,

so one extra right-hand side per transmissibility point gives every column
(``Y_d = H`` for the drive point).

Quantities and their logarithmic derivatives (``w`` the angular frequency):

- impedance ``Z_m = 1 / (i w H_d)``, apparent mass ``-1 / (w^2 H_d)``:
  ``d ln q / dp_i = -(dH_d/dp_i) / H_d``;
- transmissibility of point j, ``H_j / H_d`` (= V_j / V_d = A_j / A_d):
  ``d ln q / dp_i = (dH_j/dp_i) / H_j - (dH_d/dp_i) / H_d``.

Residual. Parameters are fitted as ``theta = ln p``. For a measured ``q_data`` the
complex log-ratio ``rho = ln(q_model / q_data)`` (principal branch) has the
log-modulus error as real part and the phase error in (-pi, pi] as imaginary part;
the residual is ``r = [w_m Re rho, w_p Im rho]`` over all frequencies of all data
sets, and ``dr/dtheta_i = p_i [w_m Re, w_p Im](d ln q / dp_i)``. The cost is
``|r|^2 / 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Target", "Problem", "levenberg_marquardt", "model_curve", "QUANTITIES", "GEODESIC_AFTER"]

#: Iterations of a start after which every step gets the geodesic acceleration (before: only after a failed step).
GEODESIC_AFTER = 20

#: Quantities a fit compares.
QUANTITIES = ("impedance", "apparent_mass", "transmissibility")


@dataclass(frozen=True)
class Target:
    """One measured curve, as the kernel needs it.

    Parameters
    ----------
    quantity : str
        One of :data:`QUANTITIES`.
    point : int or None
        0-based point of a transmissibility (None otherwise).
    frequency : ndarray, shape (F,)
        Frequencies [Hz].
    values : ndarray, shape (F,), complex
        The measured quantity (SI: N s/m, kg or 1).
    modulus_weight, phase_weight : ndarray, shape (F,)
        Weights of the log-modulus and of the phase [rad] residuals.
    """

    quantity: str
    point: int | None
    frequency: np.ndarray
    values: np.ndarray
    modulus_weight: np.ndarray
    phase_weight: np.ndarray


def model_curve(model, quantity: str, frequency, *, point: int | None = None) -> np.ndarray:
    """A model's impedance [N s/m], apparent mass [kg] or transmissibility of point ``point`` (0-based) [1]: (F,).

    From :mod:`harmonic.quantities` (not from this module's kernel), for data and checks.

    Examples
    --------
    >>> import harmonic
    >>> z = model_curve(harmonic.load("iso10068-z", tool_mass=0.0), "impedance", [16.0])
    >>> round(abs(complex(z[0])), 1)
    208.6
    """
    from .quantities import apparent_mass, impedance, transmissibility, unit_response
    from .sweep import model_arrays

    f = np.asarray(frequency, dtype=float)
    w = 2.0 * np.pi * f
    m, C, K = model_arrays(model)
    d = model.drive_index
    H = unit_response(m, C, K, w, d)
    if quantity == "impedance":
        return impedance(H[:, d], w)
    if quantity == "apparent_mass":
        return apparent_mass(H[:, d], w)
    return transmissibility(H, d)[:, point]


class Problem:
    """The fit of some parameters of one model to some targets: residuals and Jacobians of ``theta = ln p``.

    Parameters
    ----------
    model : harmonic.Model
        The model; the parameters not in ``free`` keep its values.
    free : sequence of str
        Free parameter names (:meth:`harmonic.Model.parameters`).
    targets : sequence of Target

    Examples
    --------
    The residual of a model against its own impedance is 0:

    >>> import harmonic
    >>> from harmonic.fitkernel import Problem, Target, model_curve
    >>> m = harmonic.load("iso10068-z", tool_mass=0.0)
    >>> f = np.array([10.0, 50.0, 200.0])
    >>> t = Target("impedance", None, f, model_curve(m, "impedance", f), np.ones(3), np.ones(3))
    >>> p = Problem(m, ["z1.mass", "z2-z3.k"], [t])
    >>> r, J = p.residual_jacobian(p.theta0[None])
    >>> float(np.abs(r).max()) < 1e-12, J.shape
    (True, (1, 6, 2))
    """

    def __init__(self, model, free, targets):
        params = model.parameters()
        self.names = tuple(params)
        self.values = np.array([params[k] for k in self.names], dtype=float)
        index = {k: i for i, k in enumerate(self.names)}
        self.free = tuple(free)
        self.free_index = np.array([index[k] for k in self.free], dtype=int)
        with np.errstate(divide="ignore"):                                # a zero start is clipped into its bounds
            self.theta0 = np.log(self.values[self.free_index]) if self.free else np.zeros(0)
        self.model = model
        self.targets = tuple(targets)
        n, d = model.n, model.drive_index
        self.n, self.drive = n, d
        freqs = [t.frequency for t in self.targets]
        self.frequency = np.unique(np.concatenate(freqs)) if freqs else np.zeros(0)
        where = [np.searchsorted(self.frequency, t.frequency) for t in self.targets]
        #: Indices of each target's frequencies in :attr:`frequency` (None: all of them, in order).
        self.where = [None if w.size == self.frequency.size else w for w in where]
        points = sorted({t.point for t in self.targets if t.quantity == "transmissibility"} - {d})
        self.columns = [d, *points]                       # right-hand sides e_d, e_j
        self.column_of = {j: c for c, j in enumerate(self.columns)}
        self._setup()

    def _setup(self) -> None:
        """Every ``G_i = s_i(w) u_i u_i^T`` (rank one): ``u`` (Np, n), ``s`` (F, Np); the fixed part of D."""
        model, n, d = self.model, self.n, self.drive
        w = 2.0 * np.pi * self.frequency
        Np = len(self.names)
        col = {k: i for i, k in enumerate(self.names)}
        U = np.zeros((Np, n))
        kind = np.zeros(Np, int)                          # 0: a mass (-w^2), 1: a stiffness (1), 2: a damping (i w)
        for j, point in enumerate(model.points):
            U[col[f"{point.id}.mass"], j] = 1.0
        U[col["tool_mass"], d] = 1.0
        B = model.incidence()
        for r, element in enumerate(model.elements):
            U[col[f"{element.name}.k"]] = U[col[f"{element.name}.c"]] = B[r]
            kind[col[f"{element.name}.k"]], kind[col[f"{element.name}.c"]] = 1, 2
        factor = np.stack([-(w**2) + 0j, np.ones_like(w) + 0j, 1j * w], axis=-1)   # (F, 3)
        self.U, self.s = U, factor[:, kind]                                      # (Np, n), (F, Np)
        fixed = np.ones(Np, bool)
        fixed[self.free_index] = False
        self.D0 = np.einsum("fi,ia,ib->fab", self.s[:, fixed] * self.values[fixed], U[fixed], U[fixed])
        self.Uf = np.ascontiguousarray(U[self.free_index])                      # (P, n)
        self._UU = (self.Uf[:, :, None] * self.Uf[:, None, :]).reshape(len(self.free), -1).astype(complex)
        self._D0 = self.D0.reshape(self.D0.shape[0], -1)                         # (F, n * n)
        self.sf = np.ascontiguousarray(self.s[:, self.free_index])              # (F, P)
        self.E = np.zeros((self.n, len(self.columns)), dtype=complex)
        self.E[self.columns, np.arange(len(self.columns))] = 1.0
        self.log_scale = [self._log_scale(t) for t in self.targets]
        #: ``ln(q_model / q_data) = -ln(H_d c)`` (impedance ``c = i w q_data``, apparent mass ``-w^2 q_data``), or
        #: ``-ln(H_d q_data / H_j)`` (transmissibility): one complex log on the principal branch per target.
        self.data_factor = [t.values * np.exp(-ls) for t, ls in zip(self.targets, self.log_scale)]

    def sensitivity_matrices(self, frequency=None) -> np.ndarray:
        """``G_i = dD/dp_i`` at the problem's frequencies: (F, Np, n, n) complex, in :attr:`names` order."""
        return self.s[:, :, None, None] * (self.U[:, :, None] * self.U[:, None, :])

    def _log_scale(self, t: Target) -> np.ndarray:
        """``ln`` of the factor between the quantity and ``1 / H_d`` (impedance, apparent mass) or 1."""
        w = 2.0 * np.pi * t.frequency
        if t.quantity == "impedance":
            return -np.log(1j * w)
        if t.quantity == "apparent_mass":
            return -np.log(-(w**2) + 0j)
        return np.zeros(w.shape, dtype=complex)

    def parameters(self, theta) -> np.ndarray:
        """All parameter values for ``theta`` (..., P): (..., Np)."""
        theta = np.asarray(theta, dtype=float)
        p = np.broadcast_to(self.values, theta.shape[:-1] + self.values.shape).copy()
        p[..., self.free_index] = np.exp(theta)
        return p

    def _solve(self, theta):
        with np.errstate(all="ignore"):                                    # a wild trial step: checked by the caller
            p = np.exp(np.asarray(theta, dtype=float))                    # (S, P)
            ps = p[:, None, :] * self.sf                                  # (S, F, P)
            D = (self._D0 + ps @ self._UU).reshape(ps.shape[:2] + (self.n, self.n))   # sum_i p_i s_i u_i u_i^T
            try:
                X = np.linalg.solve(D, self.E)                                  # (S, F, n, Q)
            except np.linalg.LinAlgError:                                 # an exactly singular D somewhere
                X = np.full(D.shape[:-2] + self.E.shape, np.nan + 0j)
        return p, X

    def _log_model(self, X, k: int):
        """``ln q_model`` (S, F_k) of target k."""
        t, where = self.targets[k], self.where[k]
        H = X[:, where, :, 0] if where is not None else X[..., 0]        # (S, F_k, n)
        if t.quantity == "transmissibility":
            return np.log(H[..., t.point] / H[..., self.drive])
        return self.log_scale[k] - np.log(H[..., self.drive])

    def model_values(self, theta=None) -> list:
        """The model's quantity of every target at ``theta`` (default: the model's own values): list of (F_t,)."""
        theta = self.theta0 if theta is None else np.asarray(theta, dtype=float)
        _, X = self._solve(theta[None])
        return [np.exp(self._log_model(X, k))[0] for k in range(len(self.targets))]

    def residual(self, theta) -> np.ndarray:
        """Residuals ``r`` (S, N) for ``theta`` (S, P) (NaN where the response is not finite)."""
        _, X = self._solve(theta)
        with np.errstate(all="ignore"):
            return self._residual(X)

    def _residual(self, X) -> np.ndarray:
        parts = []
        for k, t in enumerate(self.targets):
            rho = self._rho(X, k)
            parts += [t.modulus_weight * rho.real, t.phase_weight * rho.imag]
        return np.concatenate(parts, axis=-1)

    def _rho(self, X, k: int):
        """``ln(q_model / q_data)`` (S, F_k), principal branch: the phase difference in (-pi, pi]."""
        t, where = self.targets[k], self.where[k]
        H = X[:, where, :, 0] if where is not None else X[..., 0]        # (S, F_k, n)
        if t.quantity == "transmissibility":
            return -np.log(H[..., self.drive] * self.data_factor[k] / H[..., t.point])
        return -np.log(H[..., self.drive] * self.data_factor[k])

    def residual_jacobian(self, theta):
        """Residuals (S, N) and their analytic Jacobian ``dr / dtheta`` (S, N, P) for ``theta`` (S, P)."""
        with np.errstate(all="ignore"):                                    # non-finite trials are rejected
            return self._residual_jacobian(theta)

    def _residual_jacobian(self, theta):
        p, X = self._solve(theta)
        H = X[..., 0]                                                      # (S, F, n)
        UX = X.swapaxes(-1, -2) @ self.Uf.T                               # (S, F, Q, P): u_i . Y_q
        dX = -(self.sf * p[:, None, :])[:, :, None, :] * UX * UX[:, :, :1]   # -p_i s_i (u_i.Y_q)(u_i.H): p dH_q/dp_i
        Hd = H[..., self.drive]
        dlogHd = dX[:, :, 0] / Hd[..., None]                              # (S, F, P): d ln H_d / d theta
        r_parts, j_parts = [], []
        for k, (t, where) in enumerate(zip(self.targets, self.where)):
            rho = self._rho(X, k)
            sel = slice(None) if where is None else where
            if t.quantity == "transmissibility":
                Hj = H[:, sel, t.point]
                dHj = dX[:, sel, self.column_of[t.point]] if t.point != self.drive else dX[:, sel, 0]
                dlog = dHj / Hj[..., None] - dlogHd[:, sel]
            else:
                dlog = -dlogHd[:, sel]
            r_parts += [t.modulus_weight * rho.real, t.phase_weight * rho.imag]
            j_parts += [t.modulus_weight[:, None] * dlog.real, t.phase_weight[:, None] * dlog.imag]
        return np.concatenate(r_parts, axis=-1), np.concatenate(j_parts, axis=-2)


def levenberg_marquardt(fun, theta0, lower, upper, *, residual=None, max_iter: int = 200, xtol: float = 1e-10,
                        ftol: float = 1e-14, gtol: float = 1e-12, callback=None):
    """Minimise ``|r(theta)|^2 / 2`` from S starts at once, within box bounds (Levenberg-Marquardt, Marquardt scaling).

    Each iteration solves ``(J^T J + lam diag(J^T J)) step = -J^T r`` for every
    unfinished start, in the column-scaled form ``(S^T S + lam I) D step = -S^T r``,
    ``S = J D^-1``, ``D = diag(|J_i|)`` (unit columns: the scaled normal matrix has
    condition number cond(S)^2, below 1e16 for the cond(S) <= 1e8 that
    :func:`harmonic.fit` accepts without a warning), in one batched solve, and
    evaluates all trial points in one call
    of ``fun``; a step that lowers the cost is taken and ``lam`` shrinks by
    ``max(1/3, 1 - (2 rho - 1)^3)``, rho the actual over the predicted decrease,
    otherwise ``lam`` grows by nu (2, doubled at each failure in a row; Nielsen,
    1999, IMM-REP-1999-05). Trial points are clipped to the box; a
    parameter on a bound whose gradient pushes outward is held there for the step.

    Parameters
    ----------
    fun : callable
        ``fun(theta (s, P)) -> (r (s, N), J (s, N, P))``.
    theta0 : ndarray, shape (S, P)
    lower, upper : ndarray, shape (P,)
    residual : callable, optional, keyword-only
        ``residual(theta (s, P)) -> r (s, N)``: with it each step gets the geodesic
        acceleration ``a = -(J^T J + lam D^2)^{-1} J^T r_vv``, ``r_vv`` the second
        directional derivative of r along the step v (by one finite difference),
        and moves by ``v + a / 2`` when ``2 |a| / |v| <= 3/4`` (Transtrum & Sethna,
        2012, arXiv:1201.5885): it follows the curved valleys of sloppy models. It
        is applied to a start whose last step failed or after
        :data:`GEODESIC_AFTER` iterations (it costs one residual evaluation).
    callback : callable, optional, keyword-only
        ``callback(active)`` after every iteration, with the number of unfinished starts.
    max_iter, xtol, ftol, gtol : keyword-only
        Stop a start after ``max_iter`` iterations; converged when a taken step is
        below ``xtol`` (max-norm, in theta: relative in p), or lowers the cost by
        less than ``ftol`` of it, or the projected scaled gradient is below ``gtol``.

    Returns
    -------
    theta : ndarray, (S, P)
    cost : ndarray, (S,)
    status : ndarray of int, (S,)
        1 step below xtol, 2 cost change below ftol, 3 gradient below gtol,
        4 no step lowers the cost any more, 0 iteration limit, -1 the cost is not finite.
    iterations : ndarray of int, (S,)
    nfev : int
        Calls of ``fun`` (each for all unfinished starts).

    Examples
    --------
    A straight line through three points:

    >>> x = np.array([0.0, 1.0, 2.0]); y = 1.0 + 2.0 * x
    >>> def fun(t):
    ...     r = t[:, :1] + t[:, 1:] * x - y
    ...     return r, np.stack([np.ones_like(r), np.broadcast_to(x, r.shape)], axis=-1)
    >>> theta, cost, status, it, nfev = levenberg_marquardt(fun, np.zeros((2, 2)), np.full(2, -9.0), np.full(2, 9.0))
    >>> np.round(theta, 9).tolist(), bool(cost.max() < 1e-20)
    ([[1.0, 2.0], [1.0, 2.0]], True)
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    theta = np.clip(np.array(theta0, dtype=float, ndmin=2), lower, upper)
    S, P = theta.shape
    if S == 1:                                   # one start: the same steps with the bookkeeping in Python floats
        return _one_start(fun, theta, lower, upper, residual, max_iter, xtol, ftol, gtol, callback)
    r, J = fun(theta)
    nfev = 1
    cost = 0.5 * np.einsum("sn,sn->s", r, r)
    status = np.where(np.isfinite(cost), -2, -1)                        # -2: running
    lam = np.full(S, 1e-3)
    nu = np.full(S, 2.0)
    iterations = np.zeros(S, int)
    diag = np.arange(P)
    for _ in range(max_iter):
        act = np.flatnonzero(status == -2)
        if act.size == 0:
            break
        whole = act.size == S
        iterations[act] += 1
        Ja, ra, th, ca, la = (J, r, theta, cost, lam) if whole else (J[act], r[act], theta[act], cost[act], lam[act])
        JT = Ja.swapaxes(-1, -2)
        g = (JT @ ra[..., None])[..., 0]                                   # J^T r: the gradient of the cost
        A = JT @ Ja
        scale = np.sqrt(np.maximum(np.diagonal(A, axis1=-2, axis2=-1), 1e-300))   # column norms |J_i|
        blocked = ((th <= lower + 1e-12) & (g > 0)) | ((th >= upper - 1e-12) & (g < 0))
        gs = np.where(blocked, 0.0, g) / scale                              # S^T r, S = J D^-1
        small = np.max(np.abs(gs), axis=-1) <= gtol * np.sqrt(np.maximum(2.0 * ca, 1e-300))
        As = A / (scale[:, :, None] * scale[:, None, :])                     # S^T S: unit diagonal
        if blocked.any():
            As = np.where(blocked[:, :, None] | blocked[:, None, :], 0.0, As)
        As[:, diag, diag] += la[:, None]
        try:
            step = -np.linalg.solve(As, gs[..., None])[..., 0] / scale
            geo = np.flatnonzero((nu[act] > 2.0) | (iterations[act] > GEODESIC_AFTER)) if residual is not None else ()
            if len(geo):                               # geodesic acceleration (Transtrum & Sethna, 2012)
                h = 0.1
                v = step[geo]
                rh = residual(th[geo] + h * v)
                nfev += 1
                rvv = (2.0 / h) * ((rh - ra[geo]) / h - (Ja[geo] @ v[..., None])[..., 0])
                gv = (JT[geo] @ np.where(np.isfinite(rvv), rvv, 0.0)[..., None])[..., 0] / scale[geo]
                acc = -np.linalg.solve(As[geo], np.where(blocked[geo], 0.0, gv)[..., None])[..., 0] / scale[geo]
                ratio = np.linalg.norm(acc * scale[geo], axis=-1) / np.maximum(np.linalg.norm(v * scale[geo], axis=-1),
                                                                               1e-300)
                step[geo] += np.where((2.0 * ratio <= 0.75)[:, None], 0.5 * acc, 0.0)
        except np.linalg.LinAlgError:
            step = -np.where(blocked, 0.0, g) / (la[:, None] * scale**2)
        trial = np.clip(th + step, lower, upper)
        d = trial - th
        Jd = (Ja @ d[..., None])[..., 0]
        predicted = -np.einsum("sp,sp->s", g, d) - 0.5 * np.einsum("sn,sn->s", Jd, Jd)   # by the linear model
        rt, Jt = fun(trial)
        nfev += 1
        ct = 0.5 * np.einsum("sn,sn->s", rt, rt)
        better = np.isfinite(ct) & (ct < ca)
        moved = np.max(np.abs(d), axis=-1)
        drop = ca - ct
        take = act[better]
        theta[take], r[take], J[take] = trial[better], rt[better], Jt[better]
        with np.errstate(invalid="ignore", divide="ignore"):
            gain = np.where(predicted > 0, drop / predicted, 0.0)        # Nielsen's update of lam
        shrink = np.maximum(1.0 / 3.0, 1.0 - (2.0 * np.clip(gain, 0.0, 1.0) - 1.0) ** 3)
        lam[act] = np.where(better, np.maximum(la * shrink, 1e-16), la * nu[act])
        nu[act] = np.where(better, 2.0, nu[act] * 2.0)
        new = np.full(act.size, -2)
        new[better & (drop <= ftol * ca)] = 2
        new[better & (moved <= xtol)] = 1
        new[small] = 3
        new[~better & ((lam[act] > 1e15) | (moved <= xtol))] = 4
        cost[take] = ct[better]
        status[act] = new
        if callback is not None:
            callback(int(np.sum(status == -2)))
    status[status == -2] = 0
    return theta, cost, status, iterations, nfev


def _one_start(fun, theta, lower, upper, residual, max_iter, xtol, ftol, gtol, callback):
    """:func:`levenberg_marquardt` for one start (theta (1, P)): the same formulas, scalars as Python floats."""
    r, J = fun(theta)
    nfev = 1
    cost = 0.5 * float(r[0] @ r[0])
    status = -2 if math.isfinite(cost) else -1
    lam, nu, iterations = 1e-3, 2.0, 0
    P = theta.shape[1]
    diag = np.arange(P)
    th = theta[0]
    while status == -2 and iterations < max_iter:
        iterations += 1
        Jm, rv = J[0], r[0]
        g = Jm.T @ rv
        A = Jm.T @ Jm
        scale = np.sqrt(np.maximum(A[diag, diag], 1e-300))
        blocked = ((th <= lower + 1e-12) & (g > 0)) | ((th >= upper - 1e-12) & (g < 0))
        some = bool(blocked.any())
        gs = (np.where(blocked, 0.0, g) if some else g) / scale
        small = float(np.abs(gs).max()) <= gtol * math.sqrt(max(2.0 * cost, 1e-300))
        As = A / np.outer(scale, scale)
        if some:
            As[blocked, :] = 0.0
            As[:, blocked] = 0.0
        As[diag, diag] += lam
        try:
            step = -np.linalg.solve(As, gs) / scale
            if residual is not None and (nu > 2.0 or iterations > GEODESIC_AFTER):
                h = 0.1
                rh = residual((th + h * step)[None])[0]
                nfev += 1
                rvv = (2.0 / h) * ((rh - rv) / h - Jm @ step)
                gv = (Jm.T @ np.where(np.isfinite(rvv), rvv, 0.0)) / scale
                acc = -np.linalg.solve(As, np.where(blocked, 0.0, gv) if some else gv) / scale
                if 2.0 * float(np.linalg.norm(acc * scale)) <= 0.75 * max(float(np.linalg.norm(step * scale)), 1e-300):
                    step = step + 0.5 * acc
        except np.linalg.LinAlgError:
            step = -np.where(blocked, 0.0, g) / (lam * scale**2)
        trial = np.minimum(np.maximum(th + step, lower), upper)
        d = trial - th
        Jd = Jm @ d
        predicted = -float(g @ d) - 0.5 * float(Jd @ Jd)
        rt, Jt = fun(trial[None])
        nfev += 1
        ct = 0.5 * float(rt[0] @ rt[0])
        better = math.isfinite(ct) and ct < cost
        moved = float(np.abs(d).max())
        drop = cost - ct if better else 0.0
        if better:
            gain = drop / predicted if predicted > 0 else 0.0
            lam = max(lam * max(1.0 / 3.0, 1.0 - (2.0 * min(max(gain, 0.0), 1.0) - 1.0) ** 3), 1e-16)
            nu = 2.0
            th, r, J = trial, rt, Jt
        else:
            lam *= nu
            nu *= 2.0
        new = -2
        if better and drop <= ftol * cost:
            new = 2
        if better and moved <= xtol:
            new = 1
        if small:
            new = 3
        if not better and (lam > 1e15 or moved <= xtol):
            new = 4
        if better:
            cost = ct
        status = new
        if callback is not None:
            callback(int(status == -2))
    if status == -2:
        status = 0
    return th[None], np.array([cost]), np.array([status]), np.array([iterations]), nfev
