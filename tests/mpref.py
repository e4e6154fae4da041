"""An independent high-precision reference (mpmath): responses from rest and periodic states as exponential sums.

Nothing of harmonic's engine is used: the state matrix ``[[0, I], [-M^-1 K, -M^-1 C]]`` (plus, for
a_hw, the ISO 8041 Wh filter in controllable canonical form from its own polynomials, harmless at
40+ digits) is diagonalised by ``mpmath.eig``; a force ``F(t) = sum_m a_m e^{mu_m t}`` (a sine is two
terms) gives, from rest,

    x(t) = sum_j V_j r_j sum_m a_m (e^{mu_m t} - e^{lam_j t}) / (mu_m - lam_j),    r = V^-1 b,

so every state is a coefficient vector on the exponents ``e = (mu_1.., lam_1..)``; a force given piece by
piece chains the pieces, and the periodic state starts at ``u_0 = c / (1 - e^{lam P})`` (``c``: one period
chained from 0). The integral of a
product of two such signals over ``[0, T]`` is ``sum_ij x_i y_j Phi(e_i + e_j)`` and of the square of a
product ``sum_{ij,kl} x_i y_j x_k y_l Phi(e_i + e_j + e_k + e_l)``, ``Phi(s) = (e^{sT} - 1) / s``. At a
resonance the terms carry ~1/(mu - lam) and cancel: with 60+ digits 20+ stay right.
"""

from __future__ import annotations

import mpmath as mp


def _Phi(s, T):
    return T if s == 0 else mp.expm1(s * T) / s


def _wh():
    """(A, B, C) of Wh, controllable canonical form of the ISO 8041 polynomials, at mp precision."""
    pi = mp.pi
    w1, w2 = 2 * pi * mp.mpf(10) ** mp.mpf("0.8"), 2 * pi * mp.mpf(10) ** mp.mpf("3.1")
    w3 = w4 = mp.mpf(100)
    q1, q4 = 1 / mp.sqrt(2), mp.mpf("0.64")

    def mul(p, q):
        out = [mp.mpf(0)] * (len(p) + len(q) - 1)
        for i, a in enumerate(p):
            for j, b in enumerate(q):
                out[i + j] += a * b
        return out

    num = mul([w2 ** 2, 0, 0], [w4 ** 2 / w3, w4 ** 2])                  # w2^2 s^2 (s + w3) w4^2 / w3
    den = mul(mul([1, w1 / q1, w1 ** 2], [1, w2 / q1, w2 ** 2]), [1, w4 / q4, w4 ** 2])
    n = len(den) - 1
    A = mp.zeros(n, n)
    for j in range(n):
        A[0, j] = -den[j + 1]
    for i in range(1, n):
        A[i, i - 1] = 1
    C = [mp.mpf(0)] * (n - len(num)) + num
    return A, C


def _system(m, C, K, drive, wh):
    n = len(m)
    Aw, Cw = _wh() if wh else (None, None)
    q = Aw.rows if wh else 0
    s = 2 * n + q
    A = mp.zeros(s, s)
    for i in range(n):
        A[i, n + i] = 1
        for j in range(n):
            A[n + i, j] = -mp.mpf(K[i][j]) / mp.mpf(m[i])
            A[n + i, n + j] = -mp.mpf(C[i][j]) / mp.mpf(m[i])
    b = [mp.mpf(0)] * s
    b[n + drive] = 1 / mp.mpf(m[drive])
    if wh:                                      # x_w' = A_w x_w + e_1 z''_d
        for i in range(q):
            for j in range(q):
                A[2 * n + i, 2 * n + j] = Aw[i, j]
        for j in range(2 * n):
            A[2 * n, j] = A[n + drive, j]
        b[2 * n] = 1 / mp.mpf(m[drive])
    return A, b, Cw


def _modal(A, b):
    E, V = mp.eig(A)
    return E, V, mp.lu_solve(V, mp.matrix(b))


def _piece(E, V, r, u, terms):
    """(exponents, states, end modal state) on a piece from the modal state u under ``F = sum a e^{mu t}``.

    ``u_j(t) = e^{lam_j t} u_j + r_j sum_m a_m (e^{mu_m t} - e^{lam_j t}) / (mu_m - lam_j)``.
    """
    s = len(E)
    exps = [mu for _, mu in terms] + list(E)
    cm = [[r[j] * a / (mu - E[j]) for j in range(s)] for a, mu in terms]          # (M, s)
    cl = [u[j] - sum(cm[k][j] for k in range(len(terms))) for j in range(s)]      # (s,)
    states = []
    for i in range(s):
        row = [sum(V[i, j] * cm[k][j] for j in range(s)) for k in range(len(terms))]
        row += [V[i, j] * cl[j] for j in range(s)]
        states.append(row)
    return exps, states, cm, cl


def _end(E, cm, cl, terms, L):
    return [cl[j] * mp.exp(E[j] * L) + sum(cm[k][j] * mp.exp(mu * L) for k, (_, mu) in enumerate(terms))
            for j in range(len(E))]


def _pieces(A, b, pieces, periodic):
    """[(L, exps, states, force coefficients)] over the pieces, from rest or in the periodic state."""
    E, V, r = _modal(A, b)
    s = len(E)
    u = [mp.mpc(0)] * s
    if periodic:                                # chain from 0, then u0 = c / (1 - e^{lam P})
        for L, terms in pieces:
            _, _, cm, cl = _piece(E, V, r, u, terms)
            u = _end(E, cm, cl, terms, L)
        P = sum(L for L, _ in pieces)
        u = [u[j] / (1 - mp.exp(E[j] * P)) for j in range(s)]
    out = []
    for L, terms in pieces:
        exps, states, cm, cl = _piece(E, V, r, u, terms)
        out.append((L, exps, states, [a for a, _ in terms] + [0] * s))
        u = _end(E, cm, cl, terms, L)
    return out


def _lin(states, w, force=None, wf=0):
    out = [sum(wi * st[k] for wi, st in zip(w, states) if wi != 0) for k in range(len(states[0]))]
    if force is not None:
        out = [o + wf * f for o, f in zip(out, force)]
    return out


def response_means(model_arrays, drive, pieces, *, periodic, dps=60, powers=True):
    """Means over the span of ``pieces`` (a list of ``(L, [(a, mu), ...])``, ``F = sum a e^{mu t}`` on each,
    real in sum): from rest (``periodic=False``) or over one period of the periodic state.

    Returns mp numbers: ``a_rms``, ``a_hw``, ``input_power``, and per point ``inertia``, ``loss``,
    ``elasticity`` (RMS); ``powers=False``: the power products (4 factors, the slow part) are left out.
    """
    m, C, K = model_arrays
    n = len(m)
    with mp.workdps(dps):
        pieces = [(mp.mpf(L), [(mp.mpc(a), mp.mpc(mu)) for a, mu in terms]) for L, terms in pieces]
        span = sum(L for L, _ in pieces)
        A, b, Cw = _system(m, C, K, drive, True)           # a_hw: the filter's output
        a_hw2 = 0
        for L, e, x, _ in _pieces(A, b, pieces, periodic):
            aw = _lin(x[2 * n:], Cw)
            a_hw2 += sum(aw[i] * aw[j] * _Phi(e[i] + e[j], L) for i in range(len(e)) for j in range(len(e)))
        A, b, _ = _system(m, C, K, drive, False)           # the body: fewer terms in the squares
        s = A.rows
        sums = {"a_rms": 0, "input_power": 0, "inertia": [0] * n, "loss": [0] * n, "elasticity": [0] * n}
        for L, e, x, force in _pieces(A, b, pieces, periodic):
            Kn = len(e)
            acc = [_lin(x, [A[n + i, j] for j in range(s)], force, b[n + i]) for i in range(n)]
            z, v = x[:n], x[n:2 * n]
            pairs = [(i, j) for i in range(Kn) for j in range(Kn)]
            S = [e[i] + e[j] for i, j in pairs]
            P1 = [_Phi(x_, L) for x_ in S]
            P2 = [[_Phi(a + b_, L) for b_ in S] for a in S] if powers else None

            def integral(p, q):
                return sum(p[i] * q[j] * P1[k] for k, (i, j) in enumerate(pairs))

            def integral_square(p, q):
                prod = [p[i] * q[j] for i, j in pairs]
                return sum(prod[a] * sum(prod[c] * P2[a][c] for c in range(len(pairs))) for a in range(len(pairs)))

            sums["a_rms"] += integral(acc[drive], acc[drive])
            sums["input_power"] += integral(force, v[drive])
            for j in range(n if powers else 0):
                sums["inertia"][j] += integral_square(acc[j], v[j])
                sums["loss"][j] += integral_square(v[j], v[j])
                sums["elasticity"][j] += integral_square(z[j], v[j])
        mean = lambda x: mp.re(x) / span  # noqa: E731
        out = {"a_rms": mp.sqrt(mean(sums["a_rms"])), "a_hw": mp.sqrt(mean(a_hw2)),
               "input_power": mean(sums["input_power"])}
        if not powers:
            return out
        return {**out,
                "inertia": [mp.mpf(m[j]) * mp.sqrt(mean(x)) for j, x in enumerate(sums["inertia"])],
                "loss": [mp.mpf(C[j][j]) * mp.sqrt(mean(x)) for j, x in enumerate(sums["loss"])],
                "elasticity": [mp.mpf(K[j][j]) * mp.sqrt(mean(x)) for j, x in enumerate(sums["elasticity"])]}


def sine_window(model_arrays, drive, F0, omega, T, *, dps=60, powers=True):
    """Means over [0, T] from rest under ``F0 sin(omega t)`` (see :func:`response_means`)."""
    with mp.workdps(dps):
        F0, om = mp.mpf(F0), mp.mpf(omega)
        terms = [(F0 / mp.mpc(0, 2), mp.mpc(0, om)), (-F0 / mp.mpc(0, 2), mp.mpc(0, -om))]
        return response_means(model_arrays, drive, [(T, terms)], periodic=False, dps=dps, powers=powers)
