"""Capture decisions of the a1/a2 square-wave runs: bbcore and the SciPy peer baseline, both
at rtol 1e-8, against bbcore at rtol 1e-12 (the reference), on the same random samples.

    .venv/bin/pip install scipy && .venv/bin/python bench/accuracy.py [--samples 200]

Both sides use the linear He Zhen model of the shipped scenario and judge each half period
on alpha sampled at the controller's sample instants.
"""
import argparse
import pathlib
import sys

import numpy as np

import bbcore

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT.parent / "shared" / "bench"))
import scipy_baseline  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    base = bbcore.Scenario.load(ROOT / "scenarios" / "he2007_kd1_deadzone_square.toml").with_overrides({"sim.log_dt": 0.05})
    params = {"effect.0.a2": (0.006, 0.0072), "effect.0.a1": (0.0065, 0.0075)}
    ref = bbcore.sweep(base.with_overrides({"sim.rtol": 1e-12, "sim.atol": 1e-14}), params, samples=a.samples, seed=a.seed)
    ours = bbcore.sweep(base.with_overrides({"sim.rtol": 1e-8, "sim.atol": 1e-10}), params, samples=a.samples, seed=a.seed)
    sc = scipy_baseline.SCENARIOS["kd1_square_dz"]
    wrong_scipy = 0
    for i in range(a.samples):
        sc["effect"]["a2"] = float(ref["effect.0.a2"][i])
        sc["effect"]["a1"] = float(ref["effect.0.a1"][i])
        r = scipy_baseline.simulate("kd1_square_dz", rtol=1e-8, atol=1e-10, equations="linear")
        pattern = [1 if s["outcome"] == "settled" else 0 for s in r["segments"]]
        wrong_scipy += int(pattern != list(ref["segment_outcomes"][i]))
    wrong_ours = int(np.sum(np.any(ours["segment_outcomes"] != ref["segment_outcomes"], axis=1)))
    print(f"{a.samples} random (a1, a2) samples, square wave +-0.1 m, 80 s; reference: bbcore rtol 1e-12")
    print(f"  bbcore rtol 1e-8 : {wrong_ours} misclassified ({100.0 * wrong_ours / a.samples:.1f} %)")
    print(f"  SciPy  rtol 1e-8 : {wrong_scipy} misclassified ({100.0 * wrong_scipy / a.samples:.1f} %)")


if __name__ == "__main__":
    main()
