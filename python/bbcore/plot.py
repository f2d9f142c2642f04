"""Figures of bbcore's results (matplotlib, an optional extra: ``pip install bbcore[plot]``).

Every function returns a ``matplotlib.figure.Figure`` (not registered with pyplot, so nothing
pops up and nothing leaks: ``fig.savefig("cycle.png")``; in Jupyter it displays itself).
Every axis carries its unit, titles say what is shown, legends sit outside the data.

- :func:`compare`: measured, declared-model and fitted-model predictions of a fit report or a
  prediction, the fit % of each in the legend (as MATLAB's ``compare``).
- :func:`resid`: autocorrelation of the residual and its cross-correlation with the input,
  stems over lags -25..25 with the 99 % band (as MATLAB's ``resid``).
- :func:`trajectory`: a simulation (ball, beam and seen angle, input, mode), with the
  settled/oscillating outcome of every half period of a square-wave reference.
- :func:`sweep_map`: a sweep's samples over two axes, coloured by outcome.
- :func:`nyquist`: the describing-function picture, -G(jw) and -1/N(A) with direction,
  frequency and amplitude marks and the predicted limit cycles.
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

try:
    from matplotlib.figure import Figure
    from matplotlib.ticker import ScalarFormatter
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError("bbcore.plot needs matplotlib (pip install matplotlib, or bbcore[plot])") from e

from ._enums import Mode

__all__ = ["compare", "resid", "trajectory", "sweep_map", "nyquist", "unit_of"]

#: Units of the signals and parameters the figures label, by name (the last part of a path).
UNITS = {
    "x": "m", "r": "m", "q1": "m", "xd": "m/s", "rd": "m/s", "q1d": "m/s",
    "alpha": "rad", "q2": "rad", "theta": "rad", "ad": "rad/s", "q2d": "rad/s",
    "x_ref": "m", "t": "s",
    "a1": "rad", "a2": "rad", "dalpha": "rad", "dalphadot": "rad/s", "alpha0": "rad",
    "c": "N s/m", "b": "N m s", "f": "N", "tc": "N m", "delay": "s", "tau": "s",
    "ratio": "1", "scale": "1", "offset": "m", "m": "kg", "g": "m/s^2", "J": "kg m^2",
    "lc_frequency_rad_s": "rad/s", "lc_peak_to_peak": "rad", "final_error": "m",
    "sample_time": "s", "value": "m", "amplitude": "m", "period": "s",
}

_NAMES = {
    "x": "ball position x", "r": "ball position r", "q1": "ball position q1",
    "alpha": "beam angle alpha", "q2": "beam angle q2",
}


def unit_of(name: str) -> str:
    """The unit of a signal or a parameter path (``"effect.0.a2"`` -> ``"rad"``), or ``"?"``."""
    key = name.rsplit(".", 1)[-1]
    if key.isdigit() and "." in name:
        key = name.rsplit(".", 2)[-2]
    return UNITS.get(key, "?")


def _label(name: str) -> str:
    return f"{_NAMES.get(name, name)} ({unit_of(name)})"


def _tidy(ax: Any) -> None:
    """Plain tick labels (no '-0.0', an offset text instead of crowded decimals)."""
    for axis in (ax.xaxis, ax.yaxis):
        fmt = ScalarFormatter(useOffset=True)
        fmt.set_powerlimits((-3, 4))
        axis.set_major_formatter(fmt)
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.margins(x=0.01)


def _figure(rows: int, width: float = 9.0, height: float = 2.4, sharex: bool = True) -> tuple[Any, list[Any]]:
    fig = Figure(figsize=(width, 0.8 + height * rows), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    return fig, list(axes)


def _windowed(t: np.ndarray, v: np.ndarray, window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """NaN between windows, so a restarted prediction is not joined to the previous one."""
    brk = np.flatnonzero(np.diff(window) != 0) + 1
    return np.insert(t.astype(float), brk, np.nan), np.insert(v.astype(float), brk, np.nan)


def _source(report: Mapping[str, Any]) -> str:
    m = str(report.get("manifest", ""))
    return "the log in memory" if m in ("", "<manifest>") else m


def _outputs(report: Mapping[str, Any]) -> list[str]:
    return [k for k, v in report["series"].items() if isinstance(v, dict)]


def compare(report: Mapping[str, Any], ax: Any = None, *, output: str | None = None, title: str | None = None) -> Any:
    """Measured output against the declared and the fitted model's windowed predictions.

    report: what :func:`bbcore.fit` or :func:`bbcore.predict` returns. The legend gives each
    model's fit % (100 (1 - |y - yhat| / |y - mean y|), as MATLAB's ``compare``). With
    ``ax``, one output (``output``, default the first) is drawn into it.
    """
    s = report["series"]
    outs = [output] if output is not None else _outputs(report)
    if ax is not None:
        fig, axes = ax.figure, [ax]
        outs = outs[:1]
        err_axes: list[Any] = [None]
    else:
        fig, both = _figure(2 * len(outs))
        axes, err_axes = both[0::2], both[1::2]
    t, w = np.asarray(s["t"]), np.asarray(s["window"])
    for a, ea, o in zip(axes, err_axes, outs):
        blk = s[o]
        fb = report.get("before", {}).get(o, {}).get("fit_percent")
        fa = report.get("after", {}).get(o, {}).get("fit_percent")
        a.plot(*_windowed(t, np.asarray(blk["measured"]), w), color="black", lw=1.6, label="measured", zorder=3)
        a.plot(*_windowed(t, np.asarray(blk["declared"]), w), color="tab:orange", lw=1.2, ls="--",
               label=f"declared model: {fb:.1f} %" if fb is not None else "declared model", zorder=2)
        a.plot(*_windowed(t, np.asarray(blk["fitted"]), w), color="tab:blue", lw=1.2,
               label=f"fitted model: {fa:.1f} %" if fa is not None else "fitted model", zorder=4)
        a.set_ylabel(_label(o))
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", title="fit %", title_fontsize="small")
        _tidy(a)
        if ea is not None:
            y = np.asarray(blk["measured"])
            ea.plot(*_windowed(t, y - np.asarray(blk["declared"]), w), color="tab:orange", lw=1.0, ls="--",
                    label="measured - declared")
            ea.plot(*_windowed(t, np.asarray(blk["residual"]), w), color="tab:blue", lw=1.0,
                    label="measured - fitted")
            ea.axhline(0, color="black", lw=0.5)
            ea.set_ylabel(f"error of {o} ({unit_of(o)})")
            ea.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
            _tidy(ea)
    (err_axes[-1] if err_axes[-1] is not None else axes[-1]).set_xlabel("time (s)")
    if title is None:
        title = f"Windowed prediction ({report.get('horizon_s', '?')} s windows): {_source(report)}"
    if ax is None:
        fig.suptitle(title)
    else:
        ax.set_title(title, fontsize="medium")
    return fig


def _xcorr(a: np.ndarray, b: np.ndarray, lags: np.ndarray) -> np.ndarray:
    a = a - a.mean()
    b = b - b.mean()
    den = np.sqrt((a * a).sum() * (b * b).sum())
    n = len(a)
    out = np.empty(len(lags))
    for i, k in enumerate(lags):
        # r(k) = sum a[t + k] b[t] / den
        out[i] = (a[k:] * b[: n - k]).sum() / den if k >= 0 else (a[: n + k] * b[-k:]).sum() / den
    return out


def resid(report: Mapping[str, Any], ax: Any = None, *, output: str | None = None, max_lag: int = 25,
          title: str | None = None) -> Any:
    """Residual analysis of the fitted model (as MATLAB's ``resid``): the residual's
    autocorrelation and its cross-correlation with the input, stems over lags
    -max_lag..max_lag with the 99 % band +-2.58 / sqrt(N) of a white residual.

    ``ax``: a sequence of two axes to draw into.
    """
    s = report["series"]
    o = output if output is not None else _outputs(report)[0]
    e = np.asarray(s[o]["residual"], dtype=float)
    u = np.asarray(s["u"], dtype=float)
    n = len(e)
    lags = np.arange(-max_lag, max_lag + 1)
    band = 2.576 / np.sqrt(n)
    if ax is None:
        fig, axes = _figure(2, sharex=True)
    else:
        axes = list(ax)
        fig = axes[0].figure
    panels = [
        (_xcorr(e, e, lags), f"autocorrelation of the residual of {o} (1)"),
        (_xcorr(e, u, lags), f"cross-correlation, residual of {o} and input (1)"),
    ]
    for a, (r, lab) in zip(axes, panels):
        out = np.abs(r) > band
        if lab.startswith("auto"):
            out[lags == 0] = False
        ml, sl, bl = a.stem(lags, r, basefmt=" ")
        ml.set_markersize(4)
        a.plot(lags[out], r[out], "o", color="tab:red", ms=5, label="outside the band", zorder=5)
        a.fill_between([lags[0] - 0.5, lags[-1] + 0.5], -band, band, color="tab:blue", alpha=0.15,
                       label=f"99 % band (+-{band:.3f})")
        a.axhline(0, color="black", lw=0.5)
        a.set_ylabel(lab, fontsize="small")
        n_out = int(out.sum())
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small",
                 title=f"{n_out} of {len(lags) - (1 if lab.startswith('auto') else 0)} lags outside", title_fontsize="small")
        _tidy(a)
        a.set_xlim(lags[0] - 0.5, lags[-1] + 0.5)
    axes[-1].set_xlabel("lag (samples)")
    if title is None:
        title = f"Residual of {o} after the fit: {_source(report)}"
    fig.suptitle(title)
    return fig


def residual_force(report: Mapping[str, Any], *, title: str | None = None) -> Any:
    """What the model lacks, as a force: the discovery stage's residual force on the ball
    per window (the constant force that best explains each window's residual, with its
    initial state), with +-2 standard errors, against time and against the window's mean
    ball position; the terms found are named in the legend.

    report: what :func:`bbcore.fit` returns when the discovery stage ran (``"discovery"``).
    """
    d = report.get("discovery")
    if not d:
        raise ValueError("the report has no \"discovery\": fit with discover=True")
    rf = d["residual_force"]
    t = np.asarray(rf["t"], dtype=float)
    f = np.asarray(rf["ball_force"], dtype=float)
    sd = np.asarray(rf["ball_force_std"], dtype=float)
    xm = np.asarray(rf["x_mean"], dtype=float)
    fig = Figure(figsize=(9.0, 4.2), layout="constrained")
    a1, a2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [2, 1]})
    found = d.get("found") or []
    label = "terms found: " + ", ".join(f"{x['term']} = {x['value']:.3g} {x['unit']}" for x in found) if found \
        else "nothing found beyond the catalogue"
    for a, xs, xl in ((a1, t, "time (s)"), (a2, xm * 1e3, "mean ball position of the window (mm)")):
        a.errorbar(xs, f * 1e3, yerr=2 * sd * 1e3, fmt="o", ms=3, lw=0.8, capsize=2, color="tab:blue",
                   label="residual force, +-2 s.e.")
        a.axhline(0, color="black", lw=0.5)
        a.set_xlabel(xl)
        _tidy(a)
    a1.set_ylabel("force on the ball (mN)")
    a1.legend(loc="upper left", fontsize="small", title=label, title_fontsize="small")
    if title is None:
        title = f"Residual force on the ball per window: {_source(report)}"
    fig.suptitle(title)
    return fig


def trajectory(result: Any, *, title: str | None = None) -> Any:
    """A simulation: ball position with its reference, beam angle and the angle the ball
    sees, the input, and the mode; for a square-wave reference every half period is marked
    S (settled) or O (oscillating) as in the run summary."""
    names = list(result.state_names)
    t = np.asarray(result.time)
    st = np.asarray(result.states)
    summ = result.summary
    has_beam = len(names) >= 4
    fig, axes = _figure(4 if has_beam else 3)
    a = axes[0]
    a.plot(t, st[0], color="tab:blue", lw=1.2, label=names[0])
    a.plot(t, np.asarray(result.x_ref), color="black", lw=0.9, ls="--", label="reference")
    a.set_ylabel(_label(names[0]))
    a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    i = 1
    if has_beam:
        a = axes[1]
        a.plot(t, st[2], color="tab:green", lw=1.2, label=f"{names[2]} (beam)")
        a.plot(t, np.asarray(result.theta), color="tab:purple", lw=0.9, ls="--", label="theta (seen by the ball)")
        a.set_ylabel(_label(names[2]))
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
        segs = summ.get("segments") or []
        for sg in segs:
            t0, t1 = sg.get("t0"), sg.get("t1")
            if t0 is None or t1 is None:
                continue
            mark = "S" if sg.get("outcome") == "settled" else "O"
            a.axvline(t0, color="gray", lw=0.5, ls=":")
            a.text(0.5 * (t0 + t1), 1.0, mark, transform=a.get_xaxis_transform(), ha="center", va="bottom",
                   fontsize="small", fontweight="bold", color="tab:green" if mark == "S" else "tab:red")
        i = 2
    a = axes[i]
    a.step(t, np.asarray(result.applied), where="post", color="tab:orange", lw=1.0, label="applied")
    a.set_ylabel("input u (plant units)")
    a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    a = axes[i + 1]
    modes = np.asarray(result.modes).astype(int)
    used = sorted(set(modes.tolist()))
    a.step(t, modes, where="post", color="tab:gray", lw=1.0)
    a.set_ylabel("mode")
    for ax_ in axes:
        _tidy(ax_)
    axes[-1].set_yticks(used, [Mode(m).name.lower() for m in used], fontsize="small")
    axes[-1].set_xlabel("time (s)")
    if title is None:
        title = f"Simulation: {summ.get('scenario', '')}"
        lc = summ.get("limit_cycle") or {}
        if lc.get("detected"):
            title += (f"; limit cycle {lc['frequency_rad_s']:.3f} rad/s, {lc['period_s']:.2f} s, "
                      f"{lc['peak_to_peak']:.4g} {unit_of(lc.get('signal', 'alpha'))} peak to peak")
        if segs_str := "".join("S" if sg.get("outcome") == "settled" else "O" for sg in (summ.get("segments") or [])):
            title += f"; half periods {segs_str}"
    fig.suptitle(title)
    return fig


def sweep_map(sweep: Mapping[str, Any], x: str, y: str, *, color: str | None = None, segment: int | None = None,
              title: str | None = None) -> Any:
    """A sweep's samples over two of its columns (parameters or metrics), coloured by the
    outcome of half period ``segment`` (1-based) when given, else by ``color`` (a column),
    else by whether a limit cycle was detected. Failed samples are crosses."""
    fig, (a,) = _figure(1, width=8.0, height=5.0)
    xv = np.asarray(sweep[x], dtype=float)
    yv = np.asarray(sweep[y], dtype=float)
    err = np.array([e is not None for e in sweep.get("error", [None] * len(xv))], dtype=bool)
    if segment is not None:
        seg = np.asarray(sweep["segment_outcomes"])[:, segment - 1] == 1
        groups = [(seg & ~err, "tab:green", f"half period {segment} settled"),
                  (~seg & ~err, "tab:red", f"half period {segment} oscillating")]
    elif color is not None:
        sc = a.scatter(xv[~err], yv[~err], c=np.asarray(sweep[color], dtype=float)[~err], s=14, cmap="viridis")
        fig.colorbar(sc, ax=a, label=_label(color))
        groups = []
    else:
        lc = np.asarray(sweep["lc_detected"], dtype=bool)
        groups = [(lc & ~err, "tab:red", "limit cycle"), (~lc & ~err, "tab:green", "no limit cycle")]
    for mask, col, lab in groups:
        a.scatter(xv[mask], yv[mask], s=14, color=col, label=f"{lab} ({int(mask.sum())})")
    if err.any():
        a.scatter(xv[err], yv[err], s=20, marker="x", color="black", label=f"failed ({int(err.sum())})")
    a.set_xlabel(_label(x))
    a.set_ylabel(_label(y))
    if groups or err.any():
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    _tidy(a)
    fig.suptitle(title or f"Sweep of {len(xv)} samples: {y} against {x}")
    return fig


def _interp_curve(omega: np.ndarray, z: np.ndarray, at: float) -> complex | None:
    if not (omega.min() <= at <= omega.max()):
        return None
    order = np.argsort(omega)
    return complex(np.interp(at, omega[order], z.real[order]), np.interp(at, omega[order], z.imag[order]))


def _nice(v: float) -> float:
    """``v`` rounded to two significant digits."""
    if v <= 0 or not np.isfinite(v):
        return v
    e = np.floor(np.log10(v)) - 1
    return float(np.round(v / 10**e) * 10**e)


def nyquist(df: Mapping[str, Any], *, title: str | None = None, marks: Sequence[float] | None = None,
            span: float = 2.5) -> Any:
    """The describing-function picture of :func:`bbcore.describing_function`: the loop's
    -G(jw) (arrows toward increasing frequency, dots at frequency ``marks`` in rad/s, by
    default five across the view) and the band's -1/N(A) (arrows toward increasing
    amplitude), with every predicted limit cycle (frequency, amplitude, stability). The view
    is centred on the intersections, ``span`` times their distance from the origin wide."""
    fig, (a,) = _figure(1, width=8.5, height=6.0)
    om = np.asarray(df["nyquist_omega"], dtype=float)
    g = np.asarray(df["nyquist_minus_g"], dtype=complex)
    amp = np.asarray(df["locus_amplitude"], dtype=float)
    n = np.asarray(df["locus_minus_inv_n"], dtype=complex)
    cross = [(it, _interp_curve(om, g, it["omega_rad_s"])) for it in df.get("intersections", [])]
    cross = [(it, p) for it, p in cross if p is not None]
    if cross:
        c = np.mean([p for _, p in cross])
        r = span * max(max(abs(p) for _, p in cross), 1e-12)
    else:
        # No intersection: the region where the two curves come closest.
        d = np.abs(g[:, None] - n[None, :]) if len(g) and len(n) else np.zeros((1, 1))
        i, j = np.unravel_index(np.argmin(d), d.shape)
        c = 0.5 * (g[i] + n[j]) if len(g) and len(n) else 0j
        r = max(2.0 * abs(c), 1e-12)
    box = (c.real - r, c.real + r, c.imag - r, c.imag + r)

    def inside(z: np.ndarray) -> np.ndarray:
        return (z.real >= box[0]) & (z.real <= box[1]) & (z.imag >= box[2]) & (z.imag <= box[3])

    a.plot(g.real, g.imag, color="tab:blue", lw=1.4, label="-G(jw) of the loop (arrows: w increasing)")
    a.plot(n.real, n.imag, color="tab:red", lw=1.4, label="-1/N(A) of the band (arrows: A increasing)")
    for z, col in ((g, "tab:blue"), (n, "tab:red")):
        idx = np.flatnonzero(inside(z[:-1]) & inside(z[1:]))
        for f in (0.25, 0.6, 0.9):
            if len(idx) < 2:
                break
            k = idx[int(f * (len(idx) - 1))]
            a.annotate("", xy=(z[k + 1].real, z[k + 1].imag), xytext=(z[k].real, z[k].imag),
                       arrowprops=dict(arrowstyle="-|>", color=col, lw=1.2, mutation_scale=16))
    def spread(z: np.ndarray, par: np.ndarray, k: int) -> list[float]:
        """``k`` parameter values spread evenly along the visible arc of a curve."""
        idx = np.flatnonzero(inside(z))
        if len(idx) < 2:
            return []
        seg = np.abs(np.diff(z[idx]))
        seg[np.diff(idx) != 1] = 0.0
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        if cum[-1] <= 0:
            return []
        picks = [par[idx[int(np.searchsorted(cum, f * cum[-1]).clip(0, len(idx) - 1))]] for f in np.linspace(0.1, 0.9, k)]
        return sorted({_nice(float(v)) for v in picks if v > 0})

    if marks is None:
        marks = spread(g, om, 5)
    for m in marks:
        p = _interp_curve(om, g, m)
        if p is not None:
            a.plot(p.real, p.imag, "o", color="tab:blue", ms=4)
            a.annotate(f"{m:g} rad/s", (p.real, p.imag), textcoords="offset points", xytext=(6, -10),
                       fontsize="x-small", color="tab:blue")
    for A in spread(n, amp, 4):
        order = np.argsort(amp)
        p = complex(np.interp(A, amp[order], n.real[order]), np.interp(A, amp[order], n.imag[order]))
        a.plot(p.real, p.imag, "s", color="tab:red", ms=3)
        a.annotate(f"A = {A:g} rad", (p.real, p.imag), textcoords="offset points", xytext=(-8, 2), ha="right",
                   fontsize="x-small", color="tab:red")
    for it, p in cross:
        w, A = it["omega_rad_s"], it["amplitude"]
        a.plot(p.real, p.imag, "*", ms=13, color="black", zorder=5,
               label=f"limit cycle: {w:.3f} rad/s, A = {A:.4g} rad ({'stable' if it.get('stable') else 'unstable'})")
    nl = df.get("nonlinearity", {})
    a.set_xlim(box[0], box[1])
    a.set_ylim(box[2], box[3])
    a.set_aspect("equal", adjustable="box")
    a.set_xlabel("real part (1)")
    a.set_ylabel("imaginary part (1)")
    a.axhline(0, color="black", lw=0.5)
    a.axvline(0, color="black", lw=0.5)
    a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    _tidy(a)
    if title is None:
        desc = ", ".join(f"{k} = {v:g} rad" for k, v in nl.items() if isinstance(v, (int, float)))
        title = f"Describing function of the {nl.get('kind', 'band')} ({desc}):\n-G(jw) of the loop against -1/N(A)"
    fig.suptitle(title)
    return fig
