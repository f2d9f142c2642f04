"""Side-by-side timing of one 120 s He Zhen K_d1 run with backlash: bbcore against the SciPy
peer baseline of ../shared/bench (solve_ivp between samples, every mode switch a terminal
event), in one process, same tolerances, median of several runs.

    .venv/bin/pip install scipy && .venv/bin/python bench/compare.py [--rtol 1e-8] [--repeat 5]
"""
import argparse
import pathlib
import statistics
import sys
import time

import bbcore

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT.parent / "shared" / "bench"))
import scipy_baseline  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-10)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    sc = bbcore.Scenario.load(ROOT / "scenarios" / "he2007_kd1_backlash.toml").with_overrides(
        {"sim.rtol": a.rtol, "sim.atol": a.atol, "sim.log_dt": 0.05}
    )
    bbcore.simulate(sc)  # warm-up
    ours, theirs = [], []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        r = bbcore.simulate(sc)
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        # The same model on both sides: the shipped scenario uses the linear equations.
        scipy_baseline.simulate("kd1_backlash", rtol=a.rtol, atol=a.atol, equations="linear")
        theirs.append(time.perf_counter() - t0)
    mo, mt = statistics.median(ours), statistics.median(theirs)
    lc = r.summary["limit_cycle"]
    print(f"K_d1 backlash, 120 s, rtol {a.rtol:g}, atol {a.atol:g}, median of {a.repeat}")
    print(f"  bbcore : {mo * 1e3:9.3f} ms  (limit cycle {lc['frequency_rad_s']:.4f} rad/s, p-p {lc['peak_to_peak']:.5f})")
    print(f"  scipy  : {mt * 1e3:9.3f} ms")
    print(f"  ratio  : {mt / mo:9.1f} x")


if __name__ == "__main__":
    main()
