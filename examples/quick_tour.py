"""A tour of bbcore: load a scenario, simulate, look at the run as a DataFrame, map the
limit cycle over the band width, predict it with the describing function, identify an
effect from a log held in a DataFrame, and hand the linear model to python-control.

    python examples/quick_tour.py [OUTPUT_FOLDER]

Figures (PNG) go to OUTPUT_FOLDER (default: ./tour). Needs bbcore with its extras:
``pip install ".[all]"`` from the repository.
"""
import pathlib
import sys

import numpy as np

import bbcore

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "tour")
OUT.mkdir(parents=True, exist_ok=True)

# 1. He Zhen et al. 2007: K_d1 with a backlash of 0.007 rad self-oscillates (Fig. 6).
sc = bbcore.Scenario.load(ROOT / "scenarios" / "he2007_kd1_backlash.toml")
run = bbcore.simulate(sc)
lc = run.summary["limit_cycle"]
print(f"limit cycle of alpha: {lc['frequency_rad_s']:.4f} rad/s, {lc['peak_to_peak']:.5f} rad peak to peak")
df = run.to_pandas()
print(df[["t", "x", "alpha", "theta", "mode"]].tail(3).to_string(index=False))
print("time in each band mode (s):", (df.groupby("mode", observed=True).size() * (df.t[1] - df.t[0])).round(2).to_dict())
bbcore.plot.trajectory(run).savefig(OUT / "kd1_limit_cycle.png", dpi=100)

# 2. The describing function predicts it: -G(jw) meets -1/N(A).
dfa = bbcore.describing_function(sc)
for it in dfa["intersections"]:
    print(f"describing function: {it['omega_rad_s']:.3f} rad/s, A = {it['amplitude']:.4f} rad, stable = {it['stable']}")
bbcore.plot.nyquist(dfa).savefig(OUT / "kd1_nyquist.png", dpi=100)

# 3. A Monte-Carlo map: the amplitude of the cycle as the play a1 grows.
sweep = bbcore.sweep(sc.with_overrides({"sim.t_end": 80.0, "analysis.limit_cycle.window": [30.0, 80.0]}),
                     {"effect.0.a1": bbcore.Uniform(0.002, 0.012)}, samples=24, seed=1, lhs=True)
print(f"cycle peak-to-peak from {np.nanmin(sweep['lc_peak_to_peak']):.4f} to {np.nanmax(sweep['lc_peak_to_peak']):.4f} rad")
bbcore.plot.sweep_map(sweep, "effect.0.a1", "lc_peak_to_peak").savefig(OUT / "a1_map.png", dpi=100)

# 4. Identification from a log in memory: a rig with viscous ball friction the model lacks.
plant = {"model": "he2007", "equations": "linear", "m": 0.27, "r": 0.02, "Ib": 4.32e-5, "Iw": 0.1402,
         "g": 9.8, "J": 0.1402, "input_gain": 0.49}
truth = bbcore.Scenario.from_dict({
    "plant": plant,
    "effect": [{"kind": "backlash", "a1": 0.007}, {"kind": "viscous_ball", "c": 0.15}],
    "controller": {"kind": "state_feedback", "sample_time": 0.05, "K": [25.0418, 26.9373, 56.1205, 6.1019]},
    "reference": {"kind": "square", "amplitude": 0.1, "period": 20.0},
    "sim": {"t_end": 60.0, "log_dt": 0.05},
})
rig = bbcore.simulate(truth).to_pandas()
rng = np.random.default_rng(0)
log = rig[["t", "u_cmd", "x_ref"]].rename(columns={"u_cmd": "u"})
log["x"] = rig["x"] + rng.normal(0, 2e-4, len(rig))
log["alpha"] = rig["alpha"] + rng.normal(0, 1e-4, len(rig))
manifest = {
    "data": {"time_column": "t", "sample_time": 0.05},
    "signals": {"input": "u", "reference": "x_ref", "outputs": {"x": "x", "alpha": "alpha"}},
    "plant": plant,
    "effect": [{"kind": "backlash", "a1": 0.007}],
    "sensors": {"x_noise_std": 2e-4, "alpha_noise_std": 1e-4},
    "fit": {"horizon_s": 1.0, "candidates": ["viscous_ball", "angle_offset", "input_delay"]},
}
rep = bbcore.fit(manifest, data=log, progress=lambda done, total, msg: None)
for e in rep["effects"]:
    print(f"found {e['kind']}: {e['params']} (95 % interval {e['ci95']})")
print(f"fit of x: {rep['before']['x']['fit_percent']:.1f} % -> {rep['after']['x']['fit_percent']:.1f} %")
bbcore.plot.compare(rep).savefig(OUT / "fit_compare.png", dpi=100)
bbcore.plot.resid(rep).savefig(OUT / "fit_resid.png", dpi=100)
print(rep.to_pandas().head(3).to_string(index=False))

# 5. python-control: the sampled closed loop, its poles in the s-plane.
import control  # noqa: E402

cl = bbcore.to_control(sc, closed_loop=True)
print("closed-loop poles (s-plane):", np.round(np.sort_complex(np.log(control.poles(cl).astype(complex)) / cl.dt), 4))
print("written:", ", ".join(sorted(p.name for p in OUT.glob("*.png"))))
