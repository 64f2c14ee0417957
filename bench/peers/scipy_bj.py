#!/usr/bin/python3
"""Times a Box-Jenkins fit in scipy (bench/peers/run calls it), on the exact criterion:
the sum of squared e = D/C (y - B/F u), minimised by scipy.optimize.least_squares (method 'lm',
MINPACK, finite-difference Jacobian), as a user of scipy would write it.

  scipy_bj.py FILE NB NC ND NF NK

Start: B and F from an ARX(NF, NB, NK) least-squares fit (F := A), C = D = 1. Prints
"fit_s SECONDS" (the start and the minimisation; reading the CSV is not counted), "fit_cpu_s
SECONDS" (the same span's CPU time, time.process_time), "loss V" (mean of e^2 at the optimum,
over all samples) and "nfev N".
"""
import sys
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter


def main():
    path = sys.argv[1]
    nb, nc, nd, nf, nk = (int(v) for v in sys.argv[2:7])
    d = np.loadtxt(path, delimiter=",", skiprows=1)
    u, y = d[:, 1], d[:, 2]
    n = len(y)
    start = time.perf_counter()
    cpu_start = time.process_time()
    # ARX start: y(t) = -a1 y(t-1) .. - a_nf y(t-nf) + b1 u(t-nk) .. + b_nb u(t-nk-nb+1)
    lag = max(nf, nk + nb - 1)
    rows = np.arange(lag, n)
    phi = np.column_stack([-y[rows - k] for k in range(1, nf + 1)] +
                          [u[rows - nk - k] for k in range(nb)])
    theta, *_ = np.linalg.lstsq(phi, y[rows], rcond=None)
    x0 = np.concatenate([theta[nf:], np.zeros(nc), np.zeros(nd), theta[:nf]])

    def residuals(x):
        b = np.concatenate([np.zeros(nk), x[:nb]])
        c = np.concatenate([[1.0], x[nb:nb + nc]])
        dd = np.concatenate([[1.0], x[nb + nc:nb + nc + nd]])
        f = np.concatenate([[1.0], x[nb + nc + nd:]])
        v = y - lfilter(b, f, u)
        return lfilter(dd, c, v)

    fit = least_squares(residuals, x0, method="lm")
    elapsed = time.perf_counter() - start
    cpu = time.process_time() - cpu_start
    print("fit_s %.6f" % elapsed)
    # The fit's CPU time (this process, all threads): on a loaded machine the figure to compare.
    print("fit_cpu_s %.6f" % cpu)
    print("loss %.15g" % np.mean(fit.fun ** 2))
    print("nfev %d" % fit.nfev)


if __name__ == "__main__":
    main()
