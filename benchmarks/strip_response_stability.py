"""The exact strip's forced response at large k h: the propagated minors against the 4 x 4 product.

    python benchmarks/strip_response_stability.py

One sine term n of ``beamdamp.plane2d.exact.strip_response`` (the receptance term W_n at the top
surface, unit force at mid-span, at 500 Hz and 5 kHz) of the validity map's corner sandwich (aluminium faces
2 mm, an elastic core 20 mm of G = 70 kPa = 1e-6 E_f, nu 0.3, L = 0.2 m; k h_c = 0.314 n), three ways:
the committed code (bivector Y = a ^ b propagated as minors, Cramer's rule), the former one (the
4 x 4 transfer-matrix product, then the 2 x 2 solve of P[2:4, 0:2] (U0, W0) = (0, q)), and a
reference: the same 4 x 4 product and solve in 80-digit decimal arithmetic (``decimal``; each
layer's exp(A h) by scaling and squaring of its Taylor series), so that only round-off differs.
Prints per n the relative error of both against the reference.
"""

from __future__ import annotations

import itertools
import math
from decimal import Decimal, getcontext

import numpy as np

from beamdamp.plane2d.exact import Layer, _scale, _system, response_term, transfer_matrix

getcontext().prec = 80
FACE = Layer.from_E(2e-3, E=70e9, nu=0.33, density=2700)
CORE = Layer(20e-3, G=70e3, nu=0.3, density=1000)
LAYERS, L, WIDTH, X_F = [FACE, CORE, FACE], 0.2, 0.01, 0.1


def _mul(A, B):
    return [[sum(A[i][m] * B[m][j] for m in range(4)) for j in range(4)] for i in range(4)]


def _expm_decimal(A):
    norm = max(sum(abs(A[i][j]) for i in range(4)) for j in range(4))
    s = max(0, math.ceil(math.log2(float(norm) / 0.25))) if norm > 0 else 0
    X = [[a / Decimal(2) ** s for a in row] for row in A]
    E = [[Decimal(int(i == j)) for j in range(4)] for i in range(4)]
    term = [row[:] for row in E]
    for j in range(1, 60):
        term = [[t / j for t in row] for row in _mul(term, X)]
        E = [[e + t for e, t in zip(re, rt)] for re, rt in zip(E, term)]
    for _ in range(s):
        E = _mul(E, E)
    return E


def reference_term(n: int, f_hz: float) -> float:
    """W_n at the top surface by the 4 x 4 product and 2 x 2 solve in 80-digit arithmetic."""
    k, lam, g_ref = n * math.pi / L, (2 * math.pi * f_hz) ** 2, _scale(LAYERS)
    P = [[Decimal(int(i == j)) for j in range(4)] for i in range(4)]
    for layer in LAYERS:
        g = abs(layer.G)
        A = _system(layer, k, lam, "stress", g) * layer.thickness
        d = [1.0, 1.0, g / g_ref, g / g_ref]
        step = _expm_decimal([[Decimal(float(A[i, j])) for j in range(4)] for i in range(4)])
        step = [[step[i][j] * Decimal(d[i]) / Decimal(d[j]) for j in range(4)] for i in range(4)]
        P = _mul(step, P)
    q = Decimal(2.0 * math.sin(k * X_F) / (WIDTH * L) / g_ref)
    det = P[2][0] * P[3][1] - P[2][1] * P[3][0]
    U0, W0 = -q * P[2][1] / det, q * P[2][0] / det
    return float(P[1][0] * U0 + P[1][1] * W0)


def product_term(n: int, f_hz: float) -> float:
    """The former strip_response term: the float 4 x 4 product and its 2 x 2 solve."""
    k, lam = n * math.pi / L, (2 * math.pi * f_hz) ** 2
    P = transfer_matrix(LAYERS, k, lam)
    q = 2.0 * math.sin(k * X_F) / (WIDTH * L) / _scale(LAYERS)
    y0 = np.linalg.solve(P[2:4, 0:2], np.array([0.0, q]))
    return float(P[1, 0:2] @ y0)


def minors_term(n: int, f_hz: float) -> float:
    """The committed code's term n (``response_term``, at the top surface)."""
    k = n * math.pi / L
    q = 2.0 * math.sin(k * X_F) / (WIDTH * L)
    return float((q * response_term(LAYERS, [], k, np.array([(2 * math.pi * f_hz) ** 2]))[0]).real)


def main() -> None:
    print("| f (Hz) | n | k h_c | W_n reference (m/N) | minors: rel. error | 4x4 product: rel. error |")
    print("|---|---|---|---|---|---|")
    for f_hz, n in itertools.product((500.0, 5000.0), (1, 51, 101, 151, 201, 251, 301)):
        ref = reference_term(n, f_hz)
        new, old = minors_term(n, f_hz), product_term(n, f_hz)
        print(f"| {f_hz:g} | {n} | {n * math.pi / L * CORE.thickness:.1f} | {ref:.4e} | {abs(new / ref - 1):.1e} | "
              f"{abs(old / ref - 1):.1e} |", flush=True)


if __name__ == "__main__":
    main()
