"""An independent high-precision reference (mpmath): responses from rest as exponential sums.

Nothing of harmonic's engine is used: the state matrix ``[[0, I], [-M^-1 K, -M^-1 C]]`` (plus, for
a_hw, the ISO 8041 Wh filter in controllable canonical form from its own polynomials, harmless at
40+ digits) is diagonalised by ``mpmath.eig``; a force ``F(t) = sum_m a_m e^{mu_m t}`` (a sine is two
terms) gives, from rest,

    x(t) = sum_j V_j r_j sum_m a_m (e^{mu_m t} - e^{lam_j t}) / (mu_m - lam_j),    r = V^-1 b,

so every state is a coefficient vector on the exponents ``e = (mu_1.., lam_1..)``. The integral of a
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


def _from_rest(A, b, terms):
    """(exponents (K,), states: list of s coefficient lists (K,)) of the response from rest."""
    E, V = mp.eig(A)
    s = A.rows
    r = mp.lu_solve(V, mp.matrix(b))
    exps = [mu for _, mu in terms] + list(E)
    states = []
    for i in range(s):
        row = [sum(V[i, j] * r[j] * a / (mu - E[j]) for j in range(s)) for a, mu in terms]
        row += [-V[i, j] * r[j] * sum(a / (mu - E[j]) for a, mu in terms) for j in range(s)]
        states.append(row)
    return exps, states


def _lin(states, w, force=None, wf=0):
    out = [sum(wi * st[k] for wi, st in zip(w, states) if wi != 0) for k in range(len(states[0]))]
    if force is not None:
        out = [o + wf * f for o, f in zip(out, force)]
    return out


def sine_window(model_arrays, drive, F0, omega, T, *, dps=60):
    """Means over [0, T] from rest under ``F0 sin(omega t)`` (mp numbers): a_rms, a_hw, input_power, and the
    RMS of inertia, loss, elasticity per point (lists)."""
    m, C, K = model_arrays
    n = len(m)
    with mp.workdps(dps):
        T = mp.mpf(T)
        om = mp.mpf(omega)
        terms = [(mp.mpf(F0) / mp.mpc(0, 2), mp.mpc(0, om)), (-mp.mpf(F0) / mp.mpc(0, 2), mp.mpc(0, -om))]
        # a_hw: the filter's output, a product of two signals
        A, b, Cw = _system(m, C, K, drive, True)
        e, x = _from_rest(A, b, terms)
        aw = _lin(x[2 * n:], Cw)
        Kn = len(e)
        a_hw2 = sum(aw[i] * aw[j] * _Phi(e[i] + e[j], T) for i in range(Kn) for j in range(Kn)).real / T
        # the body
        A, b, _ = _system(m, C, K, drive, False)
        e, x = _from_rest(A, b, terms)
        Kn, s = len(e), A.rows
        force = [a for a, _ in terms] + [0] * s
        acc = [_lin(x, [A[n + i, j] for j in range(s)], force, b[n + i]) for i in range(n)]
        z, v = x[:n], x[n:2 * n]
        pairs = [(i, j) for i in range(Kn) for j in range(Kn)]
        S = [e[i] + e[j] for i, j in pairs]
        P1 = [_Phi(x_, T) for x_ in S]
        P2 = [[_Phi(a + b_, T) for b_ in S] for a in S]

        def mean(p, q):
            return sum(p[i] * q[j] * P1[k] for k, (i, j) in enumerate(pairs)).real / T

        def mean_square(p, q):
            prod = [p[i] * q[j] for i, j in pairs]
            return sum(prod[a] * sum(prod[c] * P2[a][c] for c in range(len(pairs)))
                       for a in range(len(pairs))).real / T

        out = {"a_rms": mp.sqrt(mean(acc[drive], acc[drive])), "a_hw": mp.sqrt(a_hw2),
               "input_power": mean(force, v[drive]), "inertia": [], "loss": [], "elasticity": []}
        for j in range(n):
            out["inertia"].append(mp.mpf(m[j]) * mp.sqrt(mean_square(acc[j], v[j])))
            out["loss"].append(mp.mpf(C[j][j]) * mp.sqrt(mean_square(v[j], v[j])))
            out["elasticity"].append(mp.mpf(K[j][j]) * mp.sqrt(mean_square(z[j], v[j])))
        return out
