"""Time stepping of the body under a recorded handle acceleration: the independent check of respond(recording).

Of harmonic it uses only the model (:meth:`harmonic.Model.matrices`, the element
dampings and incidence) and the recording's samples. The drive point's motion is
the recording read as one period: its band-limited (trigonometric) interpolation
``a_d(t) = sum_k Im(A_k e^{i k w0 t})``, ``A_k = 2 i c_k / N``, ``c = rfft(samples)``,
for the lines ``k f0 <= fmax``, and its zero-mean integrals ``v_d``, ``z_d``
(the steady periodic motion). The other points obey

    M_rr z_r'' + C_rr z_r' + K_rr z_r = -(C_rd v_d(t) + K_rd z_d(t)),

stepped with scipy's DOP853. Steady state by shooting: one period stepped from
rest gives ``x(T) = Phi x(0) + b``; ``Phi = expm(A T)`` of the free reduced
system gives the periodic state ``x* = (I - Phi)^{-1} b``; one more period from
``x*`` integrates quadrature states ``q' = c_e (z'_a - z'_b)^2`` (absorbed power
of each element) and ``q' = F_d z'_d`` with ``F_d = (M z'' + C z' + K z)_d`` (the
input power). Means are ``q / T``.

Examples
--------
>>> import numpy as np
>>> t = np.arange(512) / 512.0
>>> r = simulate_prescribed("iso10068-z", 3.0 * np.sin(2 * np.pi * 16 * t), 512.0, fmax=100.0)
>>> bool(abs(r["input_power"] - r["absorbed"].sum()) < 1e-6 * r["input_power"])
True
"""

from __future__ import annotations

import time

import numpy as np

from harmonic import HarmonicError
from harmonic.sweep import resolve_variants

__all__ = ["simulate_prescribed"]


def simulate_prescribed(variant, samples, rate: float, *, fmax: float, tool_mass: float = 6.0,
                        rtol: float = 1e-11) -> dict:
    """Steady response to the recorded drive-point acceleration ``samples`` (one period, N samples at ``rate``).

    Returns
    -------
    dict
        ``absorbed`` (e,) [W], ``input_power`` [W], ``harmonics`` H, ``nfev``, ``seconds``.
    """
    from scipy.integrate import solve_ivp
    from scipy.linalg import expm

    x = np.asarray(samples, dtype=float)
    if x.ndim != 1 or x.size < 4:
        raise HarmonicError(f"samples must be 1-D with at least 4 values, got shape {x.shape}")
    model = resolve_variants(variant, tool_mass=tool_mass)[0]
    M, C, K = model.matrices()
    n, d = model.n, model.drive_index
    r = [i for i in range(n) if i != d]
    N = x.size
    f0 = rate / N
    H = min(int(np.floor(fmax / f0 * (1 + 1e-12))), (N - 1) // 2)
    A = 2j * np.fft.rfft(x)[1:H + 1] / N                         # a_d = sum Im(A_k e^{i k w0 t})
    w = 2 * np.pi * f0 * np.arange(1, H + 1)
    V, Z = A / (1j * w), A / (1j * w) ** 2

    def drive(t):
        e = np.exp(1j * w * t)
        return np.imag(e @ Z), np.imag(e @ V), np.imag(e @ A)

    m = np.diag(M)[r]
    Crr, Krr = C[np.ix_(r, r)], K[np.ix_(r, r)]
    Crd, Krd = C[r, d], K[r, d]
    nr = len(r)
    Afree = np.zeros((2 * nr, 2 * nr))
    Afree[:nr, nr:] = np.eye(nr)
    Afree[nr:, :nr] = -Krr / m[:, None]
    Afree[nr:, nr:] = -Crr / m[:, None]
    B = model.incidence()
    c = model.dampings

    def accel(zr, vr, zd, vd):
        return (-(Crr @ vr + Krr @ zr) - (Crd * vd + Krd * zd)) / m

    def rhs(t, y):
        zr, vr = y[:nr], y[nr:2 * nr]
        zd, vd, ad = drive(t)
        out = np.empty_like(y)
        out[:nr] = vr
        out[nr:2 * nr] = accel(zr, vr, zd, vd)
        if y.size > 2 * nr:
            z = np.empty(n)
            v = np.empty(n)
            a = np.empty(n)
            z[r], v[r], a[r] = zr, vr, out[nr:2 * nr]
            z[d], v[d], a[d] = zd, vd, ad
            dv = B @ v
            out[2 * nr:2 * nr + c.size] = c * dv * dv
            Fd = M[d, d] * ad + C[d] @ v + K[d] @ z
            out[-1] = Fd * vd
        return out

    start = time.perf_counter()
    T = 1.0 / f0
    opts = {"method": "DOP853", "rtol": rtol, "atol": 1e-14, "max_step": 1.0 / (8.0 * w[-1] / (2 * np.pi))}
    first = solve_ivp(rhs, (0.0, T), np.zeros(2 * nr), **opts)
    b = first.y[:, -1]
    x0 = np.linalg.solve(np.eye(2 * nr) - expm(Afree * T), b)
    second = solve_ivp(rhs, (0.0, T), np.concatenate([x0, np.zeros(c.size + 1)]), **opts)
    q = second.y[2 * nr:, -1] / T
    return {"absorbed": q[:c.size], "input_power": float(q[-1]), "harmonics": H,
            "nfev": int(first.nfev + second.nfev), "seconds": time.perf_counter() - start}
