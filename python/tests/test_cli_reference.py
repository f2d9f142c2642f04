"""The `bb` command line against the numbers reproduced independently in shared/reference
(a different code base: SciPy's DOP853 with terminal events)."""
import json

import pytest


def summary(bb, tmp_path, scenario, *sets):
    out = tmp_path / "summary.json"
    args = ["run", scenario, "--summary", out]
    for s in sets:
        args += ["--set", s]
    bb(*args)
    return json.loads(out.read_text())


def rel(a, b):
    return abs(a - b) / abs(b)


def test_kd1_limit_cycle_matches_reference(bb, tmp_path, scenarios, reference):
    item = reference["he2007"]["c_hybrid_simulation"]["Kd1_backlash_limit_cycle"]
    want = item["reproduced"]
    lc = summary(bb, tmp_path, scenarios / "he2007_kd1_backlash.toml")["limit_cycle"]
    assert lc["detected"]
    assert rel(lc["frequency_rad_s"], want["freq_rad_s"]) < 1e-3
    assert rel(lc["period_s"], want["period_s"]) < 1e-3
    assert rel(lc["peak_to_peak"], want["pp_rad"]) < 1e-3
    # and the paper's simulation row within its stated 1 %
    paper = item["paper"]
    assert rel(lc["frequency_rad_s"], paper["freq_rad_s"]) < 0.01
    assert rel(lc["peak_to_peak"], paper["pp_rad"]) < 0.01


def test_kd2_limit_cycle_matches_reference(bb, tmp_path, scenarios, reference):
    want = reference["he2007"]["c_hybrid_simulation"]["Kd2_backlash_limit_cycle"]["reproduced"]
    s = summary(bb, tmp_path, scenarios / "he2007_kd2_backlash.toml")
    lc = s["limit_cycle"]
    assert rel(lc["frequency_rad_s"], want["freq_rad_s"]) < 2e-3
    assert rel(lc["peak_to_peak"], want["pp_rad"]) < 2e-3
    paper_k = reference["he2007"]["a_Kd2_pole_placement"]["paper"]
    for got, exp in zip(s["controller"]["K"], paper_k):
        assert rel(got, exp) < 1e-4


@pytest.mark.parametrize(
    "scenario,key",
    [
        ("he2007_kd1_deadzone_square.toml", "Kd1_a2=0.0065_ref=error"),
        ("he2007_kd2_deadzone_square.toml", "Kd2_a2=0.0065_ref=error"),
        ("he2007_kd1_deadzone_square.toml", "Kd1_a2=0.0064_ref=error"),
    ],
)
def test_square_wave_patterns_match_reference(bb, tmp_path, scenarios, reference, scenario, key):
    run = reference["he2007"]["c_hybrid_simulation"]["square_wave_deadzone_runs"]["runs"][key]
    a2 = key.split("a2=")[1].split("_")[0]
    s = summary(bb, tmp_path, scenarios / scenario, f"effect.0.a2={a2}")
    pattern = "".join("S" if seg["outcome"] == "settled" else "O" for seg in s["segments"])
    assert pattern == run["pattern"]


def test_reference_trace_at_sample_instants(bb, tmp_path, scenarios):
    """Sampled states of the reference's K_d1 square-wave run with the deadzone."""
    from conftest import SHARED

    trace = SHARED / "reference" / "traces" / "he2007_Kd1_deadzone_a2=0.0065_square40s.csv"
    rows = [list(map(float, l.split(","))) for l in trace.read_text().splitlines() if l and not l.startswith("#")]
    out = tmp_path / "traj.csv"
    bb("run", scenarios / "he2007_kd1_deadzone_square.toml", "--out", out, "--set", "sim.log_dt=0.05")
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    ia = header.index("alpha")
    ours = {round(float(l.split(",")[0]), 6): float(l.split(",")[ia]) for l in lines[1:]}
    worst = 0.0
    for r in rows:
        t = round(r[0], 6)
        if t > 20.0:  # first half period: before the capture decision chaos sets in
            break
        worst = max(worst, abs(ours[t] - r[4]))
    assert worst < 1e-6, worst
