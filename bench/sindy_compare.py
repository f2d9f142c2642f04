"""Side by side, beyond the catalogue: bbsim's discovery stage against PySINDy (SINDy with
control, from PyPI) on the same logs, in one run.

For every log (a measured-data manifest), both methods get the same measured positions and
the logged input:

* **bbsim**: ``bbcore.fit(manifest, discover=True)`` (or the ``report.json`` next to the
  manifest, written by ``cargo run --release -p bb-core --example discover -- --keep DIR``).
* **PySINDy**, with the settings its documentation recommends for noisy data: velocities and
  accelerations by its own ``SmoothedFiniteDifference`` (Savitzky-Golay), the sequentially
  thresholded least squares ``STLSQ`` on normalised columns (threshold 0.1, alpha 0.05),
  and a library comparable with ours: the states themselves, the input, a constant, x^2,
  x^3, xd |xd|, tanh(xd / 5 mm/s), sin and cos of 2 pi x / lambda at three wavelengths,
  alpha^3, x ad^2 and x xd (each a column of the control input of ``SINDy.fit``, so that
  PySINDy's own regression picks among exactly these).

Each resulting model is scored by the same metric: windowed prediction over the manifest's
horizon, every window simulated from its own least-squares initial state with the logged
input held between samples (FORMATS.md section 6); the table gives the RMSE of x. For
PySINDy the terms listed are those of the ball's acceleration equation.

    .venv/bin/pip install pysindy scipy
    cargo run --release -p bb-core --example discover -- --keep out/discover
    .venv/bin/python bench/sindy_compare.py out/discover/*/log.toml ../shared/data/daisy/fit.toml
"""
import argparse
import json
import math
import pathlib
import sys
import time
import tomllib

import numpy as np

try:
    import pysindy as ps
    from scipy.optimize import least_squares
except ImportError as e:  # pragma: no cover - a study script
    sys.exit(f"{e}: install them with .venv/bin/pip install pysindy scipy")

V_TANH = 5e-3
WAVELENGTHS = (0.02, 0.04, 0.08)


def load(manifest: pathlib.Path):
    m = tomllib.loads(manifest.read_text())
    csv = manifest.parent / m["data"]["file"]
    names = csv.read_text().splitlines()[0].split(",")
    raw = np.genfromtxt(csv, delimiter=",", skip_header=1)
    col = {n.strip(): raw[:, i] for i, n in enumerate(names)}
    tc = m["data"].get("time_column")
    if tc is not None:
        t = col[tc]
    else:  # no time column: the samples are sample_time apart
        t = np.arange(raw.shape[0]) * float(m["data"]["sample_time"])
    u = col[m["signals"]["input"]]
    outs = m["signals"]["outputs"]
    x = col[outs.get("x", next(iter(outs.values())))]
    alpha = col[outs["alpha"]] if "alpha" in outs else None
    horizon = m.get("fit", {}).get("horizon_s", 1.0)
    return m, t, u, x, alpha, horizon


def features(X, u, beam: bool):
    """The library's extra columns for states X (n x k) and input u (n)."""
    x, xd = X[:, 0], X[:, 1]
    cols = {"1": np.ones_like(x), "u": u, "x^2": x * x, "x^3": x ** 3, "xd|xd|": xd * np.abs(xd),
            "tanh(xd/5mm/s)": np.tanh(xd / V_TANH), "x xd": x * xd}
    for lam in WAVELENGTHS:
        cols[f"sin(2pi x/{lam * 1e3:.0f}mm)"] = np.sin(2 * math.pi * x / lam)
        cols[f"cos(2pi x/{lam * 1e3:.0f}mm)"] = np.cos(2 * math.pi * x / lam)
    theta = X[:, 2] if beam else u
    cols["alpha^3"] = theta ** 3
    if beam:
        ad = X[:, 3]
        cols["x ad^2"] = x * ad * ad
    return list(cols), np.column_stack(list(cols.values()))


def sindy(t, u, x, alpha):
    beam = alpha is not None
    sfd = ps.SmoothedFiniteDifference()
    xd = sfd._differentiate(x, t)
    states = [x, xd]
    names = ["x", "xd"]
    if beam:
        ad = sfd._differentiate(alpha, t)
        states += [alpha, ad]
        names += ["alpha", "ad"]
    X = np.column_stack(states)
    fnames, F = features(X, u, beam)
    model = ps.SINDy(optimizer=ps.STLSQ(threshold=0.1, alpha=0.05, normalize_columns=True),
                     feature_library=ps.IdentityLibrary(),
                     differentiation_method=ps.SmoothedFiniteDifference())
    model.fit(X, t=t, u=F, feature_names=names + fnames)
    xi = model.coefficients()  # (n_states, n_states + n_features)
    return model, xi, names, fnames, beam


def sindy_rhs(xi, beam):
    def f(X, uk):
        _, F = features(X[None, :], np.array([uk]), beam)
        z = np.concatenate([X, F[0]])
        return xi @ z
    return f


def simulate_window(f, x0, u, ts, substeps=2):
    n = len(u)
    out = np.empty((n, len(x0)))
    X = np.array(x0, dtype=float)
    h = ts / substeps
    for k in range(n):
        out[k] = X
        for _ in range(substeps):
            k1 = f(X, u[k])
            k2 = f(X + 0.5 * h * k1, u[k])
            k3 = f(X + 0.5 * h * k2, u[k])
            k4 = f(X + h * k3, u[k])
            X = X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if not np.all(np.isfinite(X)) or np.max(np.abs(X)) > 1e3:
                out[k:] = np.nan
                return out
    return out


def windowed_rmse_x(f, t, u, x, alpha, horizon, X0):
    ts = t[1] - t[0]
    per = int(round(horizon / ts))
    errs = []
    for k0 in range(0, len(t) - per + 1, per):
        uw = u[k0:k0 + per]
        meas = [x[k0:k0 + per]] + ([alpha[k0:k0 + per]] if alpha is not None else [])
        pos_idx = [0] + ([2] if alpha is not None else [])
        scale = [np.std(x) or 1.0] + ([np.std(alpha) or 1.0] if alpha is not None else [])

        def resid(p):
            sim = simulate_window(f, p, uw, ts)
            r = [(sim[:, i] - m) / s for i, m, s in zip(pos_idx, meas, scale)]
            r = np.concatenate(r)
            return np.where(np.isfinite(r), r, 1e3)

        fit = least_squares(resid, X0[k0], method="lm", max_nfev=80)
        sim = simulate_window(f, fit.x, uw, ts)
        e = sim[:, 0] - x[k0:k0 + per]
        errs.append(np.where(np.isfinite(e), e, 1.0))
    e = np.concatenate(errs)
    return float(np.sqrt(np.mean(e * e)))


def ours(manifest: pathlib.Path):
    rep = manifest.parent / "report.json"
    if rep.exists():
        return json.loads(rep.read_text()), 0.0
    import bbcore
    t0 = time.perf_counter()
    r = bbcore.fit(str(manifest), discover=True)
    return dict(r), time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("manifests", nargs="+", type=pathlib.Path)
    a = ap.parse_args()
    print("| log | bbsim: terms found (catalogue effects) | bbsim RMSE x (mm) | PySINDy: terms of xdd | PySINDy RMSE x (mm) | PySINDy s |")
    print("| --- | --- | --- | --- | --- | --- |")
    for man in a.manifests:
        _, t, u, x, alpha, horizon = load(man)
        rep, _ = ours(man)
        d = rep.get("discovery") or {}
        terms = ", ".join(f"{f['term']} {f['value']:.4g}" for f in d.get("found", [])) or "none"
        cat = ", ".join(e["kind"] for e in rep["effects"] if e["kind"] != "force_terms")
        ours_rmse = rep["after"]["x"]["rmse"] * 1e3
        t0 = time.perf_counter()
        model, xi, names, fnames, beam = sindy(t, u, x, alpha)
        allnames = names + fnames
        row = xi[1]  # d(xd)/dt
        found = [f"{n} {c:.4g}" for n, c in zip(allnames, row) if c != 0.0]
        X0 = np.column_stack([x, ps.SmoothedFiniteDifference()._differentiate(x, t)]
                             + ([alpha, ps.SmoothedFiniteDifference()._differentiate(alpha, t)]
                                if beam else []))
        rmse = windowed_rmse_x(sindy_rhs(xi, beam), t, u, x, alpha, horizon, X0) * 1e3
        dt = time.perf_counter() - t0
        label = man.parent.name
        print(f"| {label} | {terms} ({cat or 'none'}) | {ours_rmse:.3f} | {', '.join(found) or 'none'} | {rmse:.3f} | {dt:.0f} |",
              flush=True)


if __name__ == "__main__":
    main()
