#!/usr/bin/env python3
"""scikit-learn's GaussianProcessRegressor on the Rust bench's data, for the ratio in BENCHMARKS.md.

The closest scikit-learn gets to fitrgp's model: Matérn ν = 1.5 with one length scale per input
(ARD) times a constant, plus a WhiteKernel for the noise; no explicit basis, so an ordinary
least-squares fit supplies the linear mean and the GP is fitted to its residuals; one optimiser
start (n_restarts_optimizer=0), L-BFGS-B as scikit-learn's default, on all training rows (exact,
no subset of data). Predictions are OLS + GP means on the test rows.

Usage (the CSV is written by `cargo bench -p learn --bench gp_fit`, path printed first):
  OMP_NUM_THREADS=1 /work/venv-oracle/bin/python tools/oracle/sklearn_bench.py DATA.csv [--rows N]
--rows N fits on the first N training rows only (a smaller stand-in when time is short).
Wall and CPU (process) time are both printed: on a shared machine the CPU time is the fair one.
"""

import argparse
import time

import numpy as np
import scipy.optimize
import sklearn
from scipy import stats
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel
from sklearn.linear_model import LinearRegression


def load(path):
    table = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    columns = [name for name in table.dtype.names if name not in ("split", "apwv_m_s")]
    x = np.column_stack([table[name] for name in columns]).astype(float)
    y = table["apwv_m_s"].astype(float)
    train = table["split"] == "train"
    return x[train], y[train], x[~train], y[~train]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("data")
    parser.add_argument("--rows", type=int, default=None)
    args = parser.parse_args()
    x, y, x_test, y_test = load(args.data)
    if args.rows is not None:
        x, y = x[: args.rows], y[: args.rows]
    evaluations = []

    def lbfgsb(objective, initial, bounds):
        result = scipy.optimize.minimize(objective, initial, method="L-BFGS-B", jac=True, bounds=bounds)
        evaluations.append(result.nfev)
        return result.x, result.fun

    start, cpu_start = time.perf_counter(), time.process_time()
    ols = LinearRegression().fit(x, y)
    residual = y - ols.predict(x)
    kernel = ConstantKernel(residual.var() / 2) * Matern(length_scale=x.std(axis=0), nu=1.5) + WhiteKernel(residual.var() / 2)
    gp = GaussianProcessRegressor(kernel, optimizer=lbfgsb, n_restarts_optimizer=0, normalize_y=False, random_state=0)
    gp.fit(x, residual)
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    r = stats.pearsonr(ols.predict(x_test) + gp.predict(x_test), y_test).statistic
    count = max(1, sum(evaluations))
    print(f"scikit-learn {sklearn.__version__}: n = {len(y)}, d = {x.shape[1]}: {seconds:.1f} s wall, {cpu:.1f} s CPU "
          f"per fit, {sum(evaluations)} evaluations ({cpu / count:.2f} CPU s each), test r = {r:.4f}")
    print(f"kernel: {gp.kernel_}")


if __name__ == "__main__":
    main()
