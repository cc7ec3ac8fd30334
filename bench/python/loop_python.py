"""Baseline for `hapticnet bench`: the two-user loop of sim::netloop::floor::InlinedLoop
(x axis, d = 1, spring VE, steps of +-1 N), tick for tick in plain Python floats, in
the same operation order, so the final X1 and C1 are bit-identical to Rust's.

The loop is a recurrence (each tick needs the last), so numpy cannot vectorise it
across ticks; per tick the state is 2 numbers, where numpy's per-call overhead would
only slow it down. Plain Python is the fair interpreted baseline of the same algorithm.

Input (stdin, JSON): phi (n x n), gamma (n), c (n), ke, be, k, b, t, ks, ticks, repeats.
Output (stdout, JSON): best seconds, final x1 and c1 as float.hex().
"""
import json
import sys
import time


def run(p, ticks):
    n = len(p["gamma"])
    phi, gamma, c = p["phi"], p["gamma"], p["c"]
    ke, be, k, b, t, ks = p["ke"], p["be"], p["k"], p["b"], p["t"], p["ks"]
    x = [[0.0] * n, [0.0] * n]
    prev_x = [0.0, 0.0]
    y_prev = [0.0, 0.0]
    o_prev = [0.0, 0.0]
    v_prev = 0.0
    e_prev = 0.0
    r = (1.0, -1.0)
    x1 = c1 = 0.0
    for _ in range(ticks):
        xs = [0.0, 0.0]
        for u in (0, 1):
            y = 0.0
            xu = x[u]
            for i in range(n):
                y += c[i] * xu[i]
            xs[u] = y
        xj = prev_x
        prev_x = xs
        g = be + t * ke
        o1 = xs[0] - xj[1]
        o2 = xs[1] - xj[0]
        y1 = y_prev[0] + g * o1 - be * o_prev[0]
        y2 = y_prev[1] + g * o2 - be * o_prev[1]
        y_prev = [y1, y2]
        o_prev = [o1, o2]
        e = y1 - y2
        v = v_prev + t / 2.0 * (e + e_prev)
        c1 = k * v + b * (v - v_prev) / t
        c2 = -c1
        e_prev = e
        v_prev = v
        for u, cu in ((0, c1), (1, c2)):
            f = ks * (r[u] - cu)
            xu = x[u]
            nx = [0.0] * n
            for i in range(n):
                acc = gamma[i] * f
                row = phi[i]
                for j in range(n):
                    acc += row[j] * xu[j]
                nx[i] = acc
            x[u] = nx
        x1 = xs[0]
    return x1, c1


def main():
    p = json.load(sys.stdin)
    best = float("inf")
    out = None
    for _ in range(max(1, p.get("repeats", 1))):
        t0 = time.perf_counter()
        out = run(p, p["ticks"])
        best = min(best, time.perf_counter() - t0)
    json.dump({"seconds": best, "x1": out[0].hex(), "c1": out[1].hex(),
               "python": sys.version.split()[0]}, sys.stdout)


if __name__ == "__main__":
    main()
