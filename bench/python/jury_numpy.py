#!/usr/bin/env python3
"""Baselines for `hapticnet bench`: the Jury map of sim::region::jury_map written
with numpy.

Reads one JSON object on stdin:
  {"a": [...], "b": [...], "c": [...]   ascending coefficients of A, B, C with
                                         P(Ke, be) = A + Ke*B + be*C,
   "ke": [...], "be": [...],             the grid (verdict index j*len(ke)+i),
   "tol": 1e-9, "repeats": 3, "roots_points": 2000}
and prints one JSON object on stdout:
  {"vector_s": best wall time of the vectorised Jury map over the whole grid,
   "counts": {"stable": n, "marginal": n, "unstable": n},
   "roots_s_per_point": numpy.roots per point on an evenly strided subsample,
   "roots_points": n, "roots_agree": points whose max |root| < 1 agrees with the
   Jury verdict (marginal points excluded), "roots_compared": n,
   "numpy": version}

The vectorised test applies exactly the rules of sim/src/stability/jury_fast.rs
(same operation order, so the same verdicts): D(1) > 0, (-1)^n D(-1) > 0, then
|b_n| > |b_0| and |r_0| > |r_m| on every reduced row, each comparison "tight"
(marginal) when |p - q| <= tol * scale.
"""

import json
import sys
import time

import numpy as np

STABLE, MARGINAL, UNSTABLE = 0, 1, 2


def tight_cmp(p, q, scale, tol):
    """(strictly_false, tight) masks of the comparison p > q."""
    s = np.maximum(scale, np.finfo(np.float64).tiny)
    tight = np.abs(p - q) <= tol * s
    return (~tight) & ~(p > q), tight


def jury_map(a, b, c, ke, be, tol):
    # Coefficients at every point, rows of constant be (index j * nk + i).
    KE = np.tile(ke, len(be))[:, None]
    BE = np.repeat(be, len(ke))[:, None]
    rows = a[None, :] + KE * b[None, :] + BE * c[None, :]
    n = rows.shape[1] - 1
    sign = np.where(rows[:, n] < 0.0, -1.0, 1.0)
    rows = rows * sign[:, None]
    norm = np.abs(rows).sum(axis=1)
    d1 = rows.sum(axis=1)
    alt = np.where(np.arange(n + 1) % 2 == 0, 1.0, -1.0)
    dm1 = (rows * alt[None, :]).sum(axis=1)
    if n % 2 == 1:
        dm1 = -dm1
    bad = np.zeros(rows.shape[0], dtype=bool)
    marg = np.zeros(rows.shape[0], dtype=bool)
    for p in (d1, dm1):
        f, t = tight_cmp(p, 0.0, norm, tol)
        bad |= f
        marg |= t
    m = n
    level = 0
    with np.errstate(all="ignore"):
        while True:
            if level == 0:
                first, last = np.abs(rows[:, m]), np.abs(rows[:, 0])
            else:
                first, last = np.abs(rows[:, 0]), np.abs(rows[:, m])
            f, t = tight_cmp(first, last, np.maximum(first, last), tol)
            bad |= f
            marg |= t
            if m <= 2:
                break
            r0 = rows[:, 0:1].copy()
            rm = rows[:, m : m + 1].copy()
            cur = rows[:, : m + 1]
            rows = r0 * cur - rm * cur[:, ::-1]
            m -= 1
            level += 1
    out = np.full(rows.shape[0], STABLE, dtype=np.int8)
    out[marg] = MARGINAL
    out[bad] = UNSTABLE
    return out


def main():
    req = json.load(sys.stdin)
    a = np.asarray(req["a"], dtype=np.float64)
    b = np.asarray(req["b"], dtype=np.float64)
    c = np.asarray(req["c"], dtype=np.float64)
    # Drop leading coefficients that are zero everywhere (Rust strips them per point).
    while len(a) > 1 and a[-1] == 0.0 and b[-1] == 0.0 and c[-1] == 0.0:
        a, b, c = a[:-1], b[:-1], c[:-1]
    if b[-1] != 0.0 or c[-1] != 0.0 or a[-1] == 0.0:
        print(json.dumps({"error": "leading coefficient depends on the coupling"}))
        return 1
    ke = np.asarray(req["ke"], dtype=np.float64)
    be = np.asarray(req["be"], dtype=np.float64)
    tol = float(req.get("tol", 1e-9))
    repeats = int(req.get("repeats", 3))
    best = float("inf")
    verdicts = None
    for _ in range(max(repeats, 1)):
        t0 = time.perf_counter()
        verdicts = jury_map(a, b, c, ke, be, tol)
        best = min(best, time.perf_counter() - t0)
    counts = {
        "stable": int((verdicts == STABLE).sum()),
        "marginal": int((verdicts == MARGINAL).sum()),
        "unstable": int((verdicts == UNSTABLE).sum()),
    }
    total = len(ke) * len(be)
    k = max(1, min(int(req.get("roots_points", 2000)), total))
    idx = np.linspace(0, total - 1, k).astype(np.int64)
    agree = compared = 0
    t0 = time.perf_counter()
    for p in idx:
        i, j = p % len(ke), p // len(ke)
        coeffs = a + ke[i] * b + be[j] * c
        r = np.roots(coeffs[::-1])
        stable = bool(np.max(np.abs(r)) < 1.0) if len(r) else True
        v = verdicts[p]
        if v != MARGINAL:
            compared += 1
            agree += int(stable == (v == STABLE))
    roots_s = (time.perf_counter() - t0) / k
    print(
        json.dumps(
            {
                "vector_s": best,
                "counts": counts,
                "roots_s_per_point": roots_s,
                "roots_points": int(k),
                "roots_agree": agree,
                "roots_compared": compared,
                "numpy": np.__version__,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
