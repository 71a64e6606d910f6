#!/usr/bin/env python3
"""Independent NumPy/SciPy/scikit-learn oracle for shared/learn's tests.

Writes JSON fixtures under shared/learn/tests/fixtures/:
  gp_likelihood.json  — the profiled negative log-likelihood (ML, β by GLS), its gradient in the
                        optimisation variables φ = (log ℓ, log σ_f, γ), σ = σ_LB + e^γ, β̂ and the
                        exact predictive mean and standard deviation, for a few small data sets.
  bca_pearson.json    — scipy.stats.bootstrap(method='BCa', paired=True) of Pearson's r, with the
                        resample indices scipy drew (default_rng(seed).integers(0, n, (B, n))).

Independence from the Rust code: the kernel matrix and its log-hyperparameter derivatives come from
scikit-learn's Matern(nu=1.5) kernel (eval_gradient=True), the likelihood from
scipy.stats.multivariate_normal.logpdf, β̂ from the GLS normal equations solved with numpy, and the
gradient is checked here against central finite differences before it is written.

Rerun (from the repository root):
  python3 -m venv /work/venv-oracle && /work/venv-oracle/bin/pip install numpy scipy scikit-learn
  /work/venv-oracle/bin/python tools/oracle/gp_oracle.py
"""

import json
import pathlib

import numpy as np
import scipy
import sklearn
from scipy import stats
from sklearn.gaussian_process.kernels import Matern

FIXTURES = pathlib.Path(__file__).resolve().parents[2] / "shared" / "learn" / "tests" / "fixtures"


def hyperparameters(phi, noise_lower_bound):
    d = len(phi) - 2
    return np.exp(phi[:d]), np.exp(phi[d]), noise_lower_bound + np.exp(phi[d + 1])


def covariance_and_derivatives(x, phi, noise_lower_bound):
    """V = σ_f² Matern32(ℓ) + σ² I and ∂V/∂φ_j from scikit-learn's kernel gradient."""
    ell, sf, sigma = hyperparameters(phi, noise_lower_bound)
    kernel = Matern(length_scale=ell, nu=1.5)
    k, dk_dlog_ell = kernel(x, eval_gradient=True)  # gradient w.r.t. log ℓ_m, shape (n, n, d)
    n = x.shape[0]
    v = sf**2 * k + sigma**2 * np.eye(n)
    derivatives = [sf**2 * dk_dlog_ell[:, :, m] for m in range(x.shape[1])]
    derivatives.append(2.0 * sf**2 * k)  # ∂/∂ log σ_f
    derivatives.append(2.0 * sigma * np.exp(phi[-1]) * np.eye(n))  # ∂/∂γ
    return v, derivatives


def basis(x):
    return np.hstack([np.ones((x.shape[0], 1)), x])


def profiled_nll(x, y, phi, noise_lower_bound):
    v, _ = covariance_and_derivatives(x, phi, noise_lower_bound)
    h = basis(x)
    vinv_h = np.linalg.solve(v, h)
    beta = np.linalg.solve(h.T @ vinv_h, vinv_h.T @ y)
    nll = -stats.multivariate_normal.logpdf(y, mean=h @ beta, cov=v)
    return nll, beta


def profiled_gradient(x, y, phi, noise_lower_bound):
    v, derivatives = covariance_and_derivatives(x, phi, noise_lower_bound)
    _, beta = profiled_nll(x, y, phi, noise_lower_bound)
    v_inv = np.linalg.inv(v)
    alpha = v_inv @ (y - basis(x) @ beta)
    return np.array([0.5 * np.trace(v_inv @ dv) - 0.5 * alpha @ dv @ alpha for dv in derivatives])


def finite_difference_gradient(x, y, phi, noise_lower_bound, step=1e-5):
    gradient = []
    for j in range(len(phi)):
        up, down = phi.copy(), phi.copy()
        up[j] += step
        down[j] -= step
        gradient.append((profiled_nll(x, y, up, noise_lower_bound)[0] - profiled_nll(x, y, down, noise_lower_bound)[0]) / (2 * step))
    return np.array(gradient)


def predictions(x, y, phi, noise_lower_bound, beta, x_new):
    ell, sf, sigma = hyperparameters(phi, noise_lower_bound)
    kernel = Matern(length_scale=ell, nu=1.5)
    v, _ = covariance_and_derivatives(x, phi, noise_lower_bound)
    cross = sf**2 * kernel(x_new, x)
    mean = basis(x_new) @ beta + cross @ np.linalg.solve(v, y - basis(x) @ beta)
    latent = sf**2 - np.einsum("ij,ji->i", cross, np.linalg.solve(v, cross.T))
    return mean, np.sqrt(latent + sigma**2)


def likelihood_case(name, rng, n, d, phi, noise_lower_bound, m_new=7):
    x = rng.normal(size=(n, d)) * rng.uniform(0.5, 3.0, size=d) + rng.uniform(-2, 2, size=d)
    y = np.sin(x @ rng.normal(size=d)) + 0.3 * x[:, 0] + 0.1 * rng.normal(size=n)
    phi = np.asarray(phi, dtype=float)
    nll, beta = profiled_nll(x, y, phi, noise_lower_bound)
    gradient = profiled_gradient(x, y, phi, noise_lower_bound)
    check = finite_difference_gradient(x, y, phi, noise_lower_bound)
    assert np.allclose(gradient, check, rtol=1e-5, atol=1e-6), (name, gradient, check)
    x_new = rng.normal(size=(m_new, d)) * 2.0
    mean, sd = predictions(x, y, phi, noise_lower_bound, beta, x_new)
    return {
        "name": name,
        "inputs": x.tolist(),
        "targets": y.tolist(),
        "variables": phi.tolist(),
        "noise_lower_bound": noise_lower_bound,
        "negative_log_likelihood": float(nll),
        "gradient": gradient.tolist(),
        "beta": beta.tolist(),
        "new_inputs": x_new.tolist(),
        "predicted_mean": mean.tolist(),
        "predicted_sd": sd.tolist(),
    }


def pearson_statistic(a, b, axis=-1):
    return stats.pearsonr(a, b, axis=axis).statistic


def bca_case(seed, n, resamples):
    data_rng = np.random.default_rng(seed + 1000)
    a = data_rng.normal(size=n)
    b = 0.6 * a + 0.8 * data_rng.gamma(2.0, size=n)
    result = stats.bootstrap((a, b), pearson_statistic, paired=True, vectorized=True, n_resamples=resamples,
                             method="BCa", confidence_level=0.95, rng=np.random.default_rng(seed))
    indices = np.random.default_rng(seed).integers(0, n, (resamples, n))
    replicates = np.array([pearson_statistic(a[i], b[i]) for i in indices])
    # The same resamples as scipy's: its bootstrap distribution must be ours.
    assert np.allclose(result.bootstrap_distribution, replicates, rtol=0, atol=1e-13)
    return {
        "seed": seed,
        "a": a.tolist(),
        "b": b.tolist(),
        "resample_indices": indices.tolist(),
        "estimate": float(pearson_statistic(a, b)),
        "level": 0.95,
        "scipy_low": float(result.confidence_interval.low),
        "scipy_high": float(result.confidence_interval.high),
    }


def main():
    FIXTURES.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(20190611)
    versions = {"numpy": np.__version__, "scipy": scipy.__version__, "scikit-learn": sklearn.__version__}
    cases = [
        likelihood_case("d1_n12", rng, 12, 1, [0.2, -0.1, np.log(0.2)], 0.01),
        likelihood_case("d2_n40", rng, 40, 2, [0.5, -0.3, 0.1, np.log(0.1)], 0.005),
        likelihood_case("d3_n60", rng, 60, 3, [1.0, 0.0, -0.5, -0.2, np.log(0.05)], 0.002),
        likelihood_case("d5_n80", rng, 80, 5, [0.3, 0.8, 1.2, -0.4, 0.6, 0.2, np.log(0.3)], 0.01),
    ]
    with open(FIXTURES / "gp_likelihood.json", "w") as f:
        json.dump({"generator": "tools/oracle/gp_oracle.py", "versions": versions, "cases": cases}, f)
    bca = [bca_case(7, 40, 500), bca_case(11, 60, 500)]
    with open(FIXTURES / "bca_pearson.json", "w") as f:
        json.dump({"generator": "tools/oracle/gp_oracle.py", "versions": versions, "cases": bca}, f)
    print("wrote", FIXTURES / "gp_likelihood.json", "and", FIXTURES / "bca_pearson.json")


if __name__ == "__main__":
    main()
