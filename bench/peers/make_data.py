#!/usr/bin/env python3
"""Writes the seeded data sets the peer comparison times (bench/peers/run), as rigloop writes CSV.

  make_data.py bj N FILE     y = B/F u + C/D e, the BJ(3,3,4,4,1) system of
                             bench/identification_bench.cpp: B = [1 .5 .25], C = [1 .5 .2 .1],
                             D = [1 -.9 .3 .1 -.05], F = [1 -1.2 .8 -.3 .1], nk = 1, u white
                             unit, e white 0.3
  make_data.py ss4 N FILE    a 4th-order SISO innovations model (poles 0.95, 0.9 +- 0.3i, 0.7),
                             u white unit, e white 0.1

Pure Python (no numpy), seeded (random.Random(SEED)), so the files are the same on every machine.
Columns t,u,y; t = i * 0.001 s.
"""
import random
import sys


def lfilter(b, a, x):
    """y = B(q)/A(q) x with a[0] = 1, zero initial conditions."""
    nb, na = len(b), len(a)
    y = [0.0] * len(x)
    for t in range(len(x)):
        acc = 0.0
        for k in range(nb):
            if t - k >= 0:
                acc += b[k] * x[t - k]
        for k in range(1, na):
            if t - k >= 0:
                acc -= a[k] * y[t - k]
        y[t] = acc
    return y


def poly(roots):
    """Real coefficients of prod (1 - r q^-1) for complex-conjugate-closed roots."""
    c = [1.0 + 0j]
    for r in roots:
        c = [a - r * b for a, b in zip(c + [0j], [0j] + c)]
    return [v.real for v in c]


def main():
    kind, n, path = sys.argv[1], int(float(sys.argv[2])), sys.argv[3]
    rng = random.Random(2024)
    u = [rng.gauss(0.0, 1.0) for _ in range(n)]
    if kind == "bj":
        e = [0.3 * rng.gauss(0.0, 1.0) for _ in range(n)]
        # nk = 1: B(q) = q^-1 (1 + .5 q^-1 + .25 q^-2)
        x = lfilter([0.0, 1.0, 0.5, 0.25], [1.0, -1.2, 0.8, -0.3, 0.1], u)
        v = lfilter([1.0, 0.5, 0.2, 0.1], [1.0, -0.9, 0.3, 0.1, -0.05], e)
    elif kind == "ss4":
        e = [0.1 * rng.gauss(0.0, 1.0) for _ in range(n)]
        a = poly([0.95, 0.9 + 0.3j, 0.9 - 0.3j, 0.7])
        x = lfilter([0.0, 0.5, -0.3, 0.2, 0.1], a, u)
        v = lfilter(poly([0.5, -0.3, 0.2, 0.1]), a, e)
    else:
        sys.exit("make_data.py: unknown kind '%s' (bj or ss4)" % kind)
    with open(path, "w") as out:
        out.write("t,u,y\n")
        for i in range(n):
            out.write("%.10f,%.12g,%.12g\n" % (i * 0.001, u[i], x[i] + v[i]))


if __name__ == "__main__":
    main()
