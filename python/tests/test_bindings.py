"""The Python module bbcore: arrays, errors, GIL release, the measured-data loop."""
import json
import pathlib
import threading
import time

import numpy as np
import pytest

bbcore = pytest.importorskip("bbcore")

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCEN = ROOT / "scenarios"
SHARED = ROOT.parent / "shared"


def test_simulate_arrays_dtypes_shapes_contiguity():
    sc = bbcore.Scenario.load(SCEN / "he2007_kd1_backlash.toml")
    r = bbcore.simulate(sc)
    nt = r.time.shape[0]
    assert r.time.dtype == np.float64 and r.time.ndim == 1
    assert r.states.dtype == np.float64 and r.states.shape == (4, nt)
    assert r.inputs.shape == (nt,) and r.theta.shape == (nt,)
    assert r.modes.dtype == np.uint8 and r.modes.shape == (nt,)
    for a in (r.time, r.states, r.inputs, r.theta, r.modes):
        assert a.flags["C_CONTIGUOUS"]
    assert r.state_names == ["x", "xd", "alpha", "ad"]
    assert abs(r.summary["limit_cycle"]["frequency_rad_s"] - 0.9751) < 1e-3
    assert r.events and {"t", "guard", "from", "to"} <= set(r.events[0])
    # theta stays within the play of alpha
    assert np.all(np.abs(r.theta - r.states[2]) <= 0.007 + 1e-12)


def test_scenario_round_trip_and_overrides():
    sc = bbcore.Scenario.load(SCEN / "he2007_kd1_deadzone_square.toml")
    again = bbcore.Scenario.from_toml(sc.to_toml())
    assert again.to_toml() == sc.to_toml()
    low = bbcore.simulate(sc.with_overrides({"effect.0.a2": 0.0063})).summary["segments"]
    high = bbcore.simulate(sc.with_overrides({"effect.0.a2": 0.0070})).summary["segments"]
    assert low[1]["outcome"] == "oscillating" and high[1]["outcome"] == "settled"


def test_scenario_from_dict():
    import tomllib

    d = tomllib.loads((SCEN / "he2007_kd1_backlash.toml").read_text())
    d["sim"]["t_end"] = 10.0
    del d["analysis"]
    r = bbcore.simulate(bbcore.Scenario.from_dict(d))
    assert r.time[-1] == pytest.approx(10.0)


@pytest.mark.parametrize(
    "patch,cls,match",
    [
        (("m = 0.27", "m = -0.27"), bbcore.ScenarioError, r"plant\.m: must be > 0, got -0\.27"),
        (("a1 = 0.007", "a1 = nan"), bbcore.ScenarioError, r"effect\.0\.a1"),
        (("g = 9.8", "g = 9.8\ngravity = 1"), bbcore.ScenarioError, "gravity"),
        (("sample_time = 0.05", "sample_time = 0"), bbcore.ScenarioError, "controller.sample_time"),
    ],
)
def test_error_hierarchy(patch, cls, match):
    text = (SCEN / "he2007_kd1_backlash.toml").read_text().replace(*patch)
    with pytest.raises(cls, match=match) as info:
        bbcore.Scenario.from_toml(text)
    assert isinstance(info.value, bbcore.BbError) and isinstance(info.value, ValueError)


def test_errors_carry_structured_attributes():
    text = (SCEN / "he2007_kd1_backlash.toml").read_text().replace("a1 = 0.007", "a1 = -0.5")
    with pytest.raises(bbcore.ScenarioError) as info:
        bbcore.Scenario.from_toml(text)
    e = info.value
    assert e.path == "effect.0.a1" and e.value == -0.5 and e.t is None
    assert e.message == "must be > 0, got -0.5"
    text = (SCEN / "he2007_kd1_backlash.toml").read_text().replace(
        "K = [25.0418, 26.9373, 56.1205, 6.1019]", "K = [-25.0, -26.9, 56.1, 6.1]"
    )
    with pytest.raises(bbcore.IntegrationError) as info:
        bbcore.simulate(bbcore.Scenario.from_toml(text))
    e = info.value
    assert e.t is not None and e.t > 0 and f"t = {e.t:.6f} s" in str(e)
    assert abs(e.value) == pytest.approx(0.4)


def test_integration_error_is_not_a_value_error():
    text = (SCEN / "he2007_kd1_backlash.toml").read_text().replace(
        "K = [25.0418, 26.9373, 56.1205, 6.1019]", "K = [-25.0, -26.9, 56.1, 6.1]"
    )
    with pytest.raises(bbcore.IntegrationError, match="the ball left the beam at t = ") as info:
        bbcore.simulate(bbcore.Scenario.from_toml(text))
    assert not isinstance(info.value, ValueError)


def test_simulate_releases_the_gil():
    text = (SCEN / "he2007_kd1_backlash.toml").read_text()
    text = text.replace("t_end = 120.0", "t_end = 1500.0").replace('integrator = "dopri5"', 'integrator = "rk4"\ndt = 0.0005')
    text = text.replace("rtol = 1e-10\n", "").replace("atol = 1e-12\n", "").replace("log_dt = 0.002", "log_dt = 0.05")
    text = text.replace("window = [40.0, 120.0]", "window = [40.0, 1500.0]")
    sc = bbcore.Scenario.from_toml(text)
    done = threading.Event()

    def work():
        bbcore.simulate(sc)
        done.set()

    th = threading.Thread(target=work)
    count = 0
    th.start()
    while not done.is_set():
        count += 1
        time.sleep(0)
    th.join()
    # Had the GIL been held for the whole run, this loop could not have run meanwhile.
    assert count > 100, count


def test_fit_progress_callback_that_raises_stops_the_fit():
    class Stop(Exception):
        pass

    def cb(done, total, line):
        raise Stop(line)

    with pytest.raises(Stop, match="declared model"):
        bbcore.fit(SHARED / "data" / "synthetic" / "null" / "fit.toml", progress=cb)


def test_fit_returns_the_report_and_predict_evaluates_it(tmp_path):
    calls = []
    null = SHARED / "data" / "synthetic" / "null"
    rep = bbcore.fit(null / "fit.toml", validate=null / "val.toml",
                     progress=lambda done, total, line: calls.append((done, total, line)))
    assert rep["effects"] == []
    # Every step is reported: the declared model, each candidate with its round, count and
    # time left, and the round's ranking with its cross-validation. The counts never go
    # back, and the last line has done == total.
    lines = [c[2] for c in calls]
    assert lines[0].startswith("declared model"), lines[:2]
    assert all(a[0] <= b[0] for a, b in zip(calls, calls[1:])), calls
    assert all(d <= t for d, t, _ in calls[1:]), calls
    assert calls[-1][0] == calls[-1][1] == 13 + 1, calls[-3:]
    assert any("[round 1, 13/13," in l and "tried" in l for l in lines), lines
    assert any("cross-validated" in l for l in lines), lines
    for r in rep["rejected"]:
        assert {"cv_delta", "ci95", "excludes_neutral", "reason"} <= set(r), r
    assert set(rep) >= {"manifest", "horizon_s", "before", "effects", "after", "rejected", "residual_tests", "model"}
    assert rep["before"]["x"]["fit_percent"] > 95
    # The search's work: 13 candidates fitted over every window, each simulation many steps.
    work = rep["work"]
    assert work["window_simulations"] > 13 * 10, work
    assert work["rhs_evaluations"] > 6 * work["window_simulations"], work
    json.dumps({k: v for k, v in rep.items() if k != "series"})  # plain data; series are numpy arrays
    # The fitted model pastes into a scenario and simulates.
    import tomllib

    manifest = tomllib.loads((SHARED / "data" / "synthetic" / "null" / "fit.toml").read_text())
    scen = {
        "plant": rep["model"]["plant"],
        "effect": rep["model"]["effect"] + [{"kind": "backlash", "a1": 0.004}],
        "controller": manifest["controller"],
        "reference": {"kind": "square", "amplitude": 0.1, "period": 20.0},
        "sim": {"t_end": 5.0},
    }
    run = bbcore.simulate(bbcore.Scenario.from_dict(scen))
    assert run.states.shape[0] == 4 and abs(run.states[0, -1]) < 0.4
    pred = bbcore.predict(SHARED / "data" / "synthetic" / "null" / "val.toml", rep)
    assert set(pred) >= {"horizon_s", "before", "after"}
    assert pred["after"]["x"]["fit_percent"] == pytest.approx(pred["before"]["x"]["fit_percent"])
    # validate=: the one step (the declared model) on the validation log is what predict gives.
    (step,) = rep["validation"]["steps"]
    assert step["label"] == "declared" and step["effects"] == []
    for out in ("x", "alpha"):
        assert step["metrics"][out]["rmse"] == pytest.approx(pred["before"][out]["rmse"], rel=1e-12)
    assert step["weighted_cost"] > 0


def test_fit_bad_manifest_is_a_data_error(tmp_path):
    m = (SHARED / "data" / "synthetic" / "null" / "fit.toml").read_text().replace("m = 0.27", "m = 0")
    (tmp_path / "fit.csv").write_text((SHARED / "data" / "synthetic" / "null" / "fit.csv").read_text())
    (tmp_path / "fit.toml").write_text(m)
    with pytest.raises(bbcore.DataError, match=r"plant\.m: must be > 0"):
        bbcore.fit(tmp_path / "fit.toml")


def test_describing_function_kd1():
    rep = bbcore.describing_function(bbcore.Scenario.load(SCEN / "he2007_kd1_backlash.toml"))
    assert rep["nonlinearity"] == {"kind": "backlash", "a1": 0.007}
    (i,) = rep["intersections"]
    assert i["omega_rad_s"] == pytest.approx(1.192, rel=0.01)
    assert i["amplitude_ratio"] == pytest.approx(1.326, rel=0.01)
    assert i["stable"] is True
    assert rep["nyquist_minus_g"].dtype == np.complex128
    assert rep["nyquist_omega"].shape == rep["nyquist_minus_g"].shape
    assert rep["locus_minus_inv_n"].dtype == np.complex128


def test_sweep_dict_of_arrays_deterministic_across_threads():
    sc = bbcore.Scenario.load(SCEN / "he2007_kd1_deadzone_square.toml").with_overrides({"sim.t_end": 40.0, "sim.log_dt": 0.05})
    params = {"effect.0.a2": (0.006, 0.0072)}
    a = bbcore.sweep(sc, params, samples=64, seed=3, threads=1)
    b = bbcore.sweep(sc, params, samples=64, seed=3, threads=2)
    for k in ("effect.0.a2", "lc_peak_to_peak", "final_error"):
        assert a[k].dtype == np.float64 and a[k].shape == (64,)
        np.testing.assert_array_equal(a[k], b[k])
    assert a["segment_outcomes"].dtype == np.uint8 and a["segment_outcomes"].shape == (64, 2)
    assert a["lc_detected"].dtype == np.bool_
    second = a["segment_outcomes"][:, 1] == 1
    a2 = a["effect.0.a2"]
    assert a2[second].min() > a2[~second].max()  # a clean switch
    assert 0.0063 < a2[second].min() < 0.0070


def test_sweep_grid_of_values():
    sc = bbcore.Scenario.load(SCEN / "he2007_kd1_deadzone_square.toml").with_overrides({"sim.t_end": 40.0})
    g = bbcore.sweep(sc, {"effect.0.a2": [0.0063, 0.0070], "effect.0.a1": np.array([0.0069, 0.0071])})
    assert g["effect.0.a2"].tolist() == [0.0063, 0.0063, 0.0070, 0.0070]
    assert g["segment_outcomes"][:, 1].tolist() == [0, 0, 1, 1]


def test_linearize_he2007():
    A, B, C, D = bbcore.linearize(bbcore.Scenario.load(SCEN / "he2007_kd1_backlash.toml"))
    assert A.shape == (4, 4) and B.shape == (4, 1) and C.shape == (2, 4) and D.shape == (2, 1)
    # xdd = m g / (m + Ib/r^2) theta = 7.0 theta (g = 9.8); add = m g / J x; b / J = 0.49 / 0.1402
    assert A[1, 2] == pytest.approx(7.0, rel=1e-12)
    assert A[3, 0] == pytest.approx(0.27 * 9.8 / 0.1402, rel=1e-12)
    assert B[3, 0] == pytest.approx(0.49 / 0.1402, rel=1e-12)
    assert C[0, 0] == 1.0 and C[1, 2] == 1.0
    # open-loop unstable: s^4 = 7 * m g / J
    assert np.max(np.linalg.eigvals(A).real) == pytest.approx((7.0 * 0.27 * 9.8 / 0.1402) ** 0.25, rel=1e-9)


def test_fit_honours_ctrl_c():
    import _thread
    import signal

    # A suite started in the background (`cmd &` in a script) inherits SIGINT ignored, and
    # then interrupt_main does nothing: install Python's own handler for the test.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt):
            bbcore.fit(SHARED / "data" / "synthetic" / "null" / "fit.toml")
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    # Stopped at the next candidate, well before the whole fit (about 7 s) is done.
    assert time.perf_counter() - t0 < 5.0


def test_sweep_as_dataframe():
    pd = pytest.importorskip("pandas")
    sc = bbcore.Scenario.load(SCEN / "he2007_kd1_deadzone_square.toml").with_overrides({"sim.t_end": 40.0, "sim.log_dt": 0.05})
    df = bbcore.sweep(sc, {"effect.0.a2": (0.006, 0.0072)}, samples=16, seed=2, as_frame=True)
    assert isinstance(df, pd.DataFrame) and len(df) == 16
    assert {"effect.0.a2", "lc_detected", "segment_1", "segment_2", "final_error"} <= set(df.columns)
    d = bbcore.sweep(sc, {"effect.0.a2": (0.006, 0.0072)}, samples=16, seed=2)
    np.testing.assert_array_equal(df["segment_2"].to_numpy(), d["segment_outcomes"][:, 1])


def test_ida_pbc_energy_along_the_run_and_the_domain_error():
    sc = bbcore.Scenario.load(SCEN / "gordillo2002_idapbc_case2.toml")
    r = bbcore.simulate(sc)
    assert r.state_names == ["q1", "q1d", "q2", "q2d"]
    hd = r.law_signals["Hd"]
    assert hd.shape == r.time.shape
    assert abs(hd[0] - 0.0928) < 5e-5
    assert np.all(np.diff(hd) <= 1e-12)
    assert r.summary["law"]["Hd0_below_bound"] is True
    ii = bbcore.Scenario.load(SCEN / "gordillo2002_ii_approx.toml").with_overrides(
        {"plant.equations": "full"})
    with pytest.raises(bbcore.IntegrationError, match="arcsin"):
        bbcore.simulate(ii)


def test_sweep_keeps_trajectories_only_when_asked():
    sc = bbcore.Scenario.load(SCEN / "he2007_kd1_deadzone_square_sweep.toml").with_overrides(
        {"sim.t_end": 10.0})
    lean = bbcore.sweep(sc, {"effect.0.a2": (0.006, 0.007)}, samples=3, seed=1)
    assert "trajectories" not in lean
    full = bbcore.sweep(sc, {"effect.0.a2": (0.006, 0.007)}, samples=3, seed=1,
                        keep_trajectories=True)
    assert len(full["trajectories"]) == 3
    one = bbcore.simulate(sc.with_overrides({"effect.0.a2": float(full["effect.0.a2"][0])}))
    tr = full["trajectories"][0]
    assert tr["states"].shape == one.states.shape
    assert np.array_equal(tr["states"], one.states) and np.array_equal(tr["time"], one.time)
    assert np.array_equal(lean["lc_peak_to_peak"], full["lc_peak_to_peak"])


def test_fit_discover_kwarg_runs_the_stage_and_plots_it():
    null = SHARED / "data" / "synthetic" / "null" / "fit.toml"
    off = bbcore.fit(null, discover=False)
    assert "discovery" not in off
    on = bbcore.fit(null, discover=True)
    d = on["discovery"]
    # A null log: nothing is kept beyond the catalogue, and the report says why.
    assert d["accepted"] is False and d["found"] == [], d
    assert d["reason"], d
    assert d["ran_because"] == "asked for"
    rf = d["residual_force"]
    assert len(rf["t"]) == len(rf["ball_force"]) == len(rf["ball_force_std"]) > 0
    pytest.importorskip("matplotlib")
    from bbcore import plot
    fig = plot.residual_force(on)
    assert len(fig.axes) == 2
    with pytest.raises(ValueError, match="discovery"):
        plot.residual_force(off)
