"""He Zhen et al. 2007, Figs. 7-8: with a deadzone inside the backlash, the square-wave run
settles or keeps oscillating depending on the deadzone width a2. Find the width at which
the second half period switches, on a Latin hypercube, and draw the map and one run.

    python examples/deadzone_threshold.py [OUTPUT_FOLDER]
"""
import pathlib
import sys

import bbcore

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "deadzone")
OUT.mkdir(parents=True, exist_ok=True)

sc = bbcore.Scenario.load(ROOT / "scenarios" / "he2007_kd1_deadzone_square.toml")
sc = sc.with_overrides({"sim.t_end": 40.0, "sim.log_dt": 0.05})  # the first two half periods
sweep = bbcore.sweep(sc, {"effect.0.a2": bbcore.Uniform(0.0058, 0.0074),
                          "effect.0.a1": bbcore.Normal(0.007, 0.0001)}, samples=48, seed=7, lhs=True)
thr = bbcore.threshold(sweep, "effect.0.a2", segment=2)
settled = int((sweep["segment_outcomes"][:, 1] == bbcore.Outcome.SETTLED).sum())
print(f"second half period settles in {settled} of 48 runs; threshold a2 = {thr:.5f} rad")
bbcore.plot.sweep_map(sweep, "effect.0.a2", "effect.0.a1", segment=2).savefig(OUT / "a2_map.png", dpi=100)
run = bbcore.simulate(sc.with_overrides({"sim.t_end": 80.0, "sim.log_dt": 0.01, "effect.0.a2": 0.0065}))
print("half periods:", "".join("S" if s["outcome"] == "settled" else "O" for s in run.summary["segments"]))
bbcore.plot.trajectory(run).savefig(OUT / "square_a2_0065.png", dpi=100)
