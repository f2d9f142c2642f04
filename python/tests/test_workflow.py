"""The system-identification workflow from Python (FORMATS.md section 11, "Added for the
system-identification workflow"): data in memory, series, compare/resid figures,
python-control, sweep specs, enums."""
import pathlib
import tomllib

import numpy as np
import pandas as pd
import pytest

import bbcore
from conftest import ROOT, SHARED

import control  # the test requirements install python-control and matplotlib

SCEN = ROOT / "scenarios"
DAISY = SHARED / "data" / "daisy"


def _daisy():
    manifest = tomllib.loads((DAISY / "fit.toml").read_text())
    del manifest["data"]["file"]
    return manifest, pd.read_csv(DAISY / "fit.csv")


@pytest.fixture(scope="module")
def daisy_report():
    manifest, frame = _daisy()
    calls = []
    rep = bbcore.fit(manifest, data=frame, progress=lambda d, t, m: calls.append((d, t, m)))
    return rep, calls


def test_fit_from_a_dataframe_equals_the_fit_from_the_file(daisy_report):
    rep, calls = daisy_report
    assert isinstance(rep, bbcore.FitReport)
    on_disk = bbcore.fit(DAISY / "fit.toml")
    assert [e["kind"] for e in rep["effects"]] == [e["kind"] for e in on_disk["effects"]]
    for a, b in zip(rep["effects"], on_disk["effects"]):
        for k, v in a["params"].items():
            assert v == pytest.approx(b["params"][k], rel=1e-12)
    assert rep["after"]["x"]["rmse"] == pytest.approx(on_disk["after"]["x"]["rmse"], rel=1e-12)
    assert calls and calls[-1][0] <= calls[-1][1]
    # The series behind the numbers: the fit % recomputed from them is the report's.
    s = rep["series"]["x"]
    y = s["measured"]
    for key, block in (("fitted", "after"), ("declared", "before")):
        e = y - s[key]
        fit = 100 * (1 - np.linalg.norm(e) / np.linalg.norm(y - y.mean()))
        assert fit == pytest.approx(rep[block]["x"]["fit_percent"], abs=1e-9)
    np.testing.assert_allclose(s["residual"], y - s["fitted"])
    df = rep.to_pandas()
    assert list(df.columns) == ["t", "window", "u", "x_measured", "x_declared", "x_fitted", "x_residual"]
    assert len(df) == 600 and df["window"].nunique() == 60


def test_compare_and_resid_figures(daisy_report, tmp_path):
    rep, _ = daisy_report
    fig = bbcore.plot.compare(rep)
    path = tmp_path / "compare.png"
    fig.savefig(path, dpi=80)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ax = fig.axes[0]
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert labels[0] == "measured"
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend[1] == f"declared model: {rep['before']['x']['fit_percent']:.1f} %"
    assert legend[2] == f"fitted model: {rep['after']['x']['fit_percent']:.1f} %"
    # Three distinguishable traces: different colours or line styles.
    styles = {(ln.get_color(), ln.get_linestyle()) for ln in ax.get_lines()[:3]}
    assert len(styles) == 3
    assert ax.get_ylabel().endswith("(m)") and fig.axes[-1].get_xlabel() == "time (s)"
    # Every plotted measured sample is the log's (NaN only between windows).
    xs = ax.get_lines()[0].get_ydata()
    assert np.count_nonzero(~np.isnan(xs)) == 600

    fig = bbcore.plot.resid(rep)
    path = tmp_path / "resid.png"
    fig.savefig(path, dpi=80)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    auto, cross = fig.axes[:2]
    stems = [c for c in auto.containers if type(c).__name__ == "StemContainer"]
    assert len(stems) == 1
    lags = stems[0].markerline.get_xdata()
    assert lags[0] == -25 and lags[-1] == 25 and len(lags) == 51
    r = stems[0].markerline.get_ydata()
    assert r[25] == pytest.approx(1.0)  # lag 0 of an autocorrelation
    assert np.allclose(r, r[::-1])  # symmetric
    assert "99 %" in " ".join(t.get_text() for t in auto.get_legend().get_texts())
    assert [c for c in cross.containers if type(c).__name__ == "StemContainer"]


def test_predict_on_arrays_gives_the_series(daisy_report):
    rep, _ = daisy_report
    manifest, frame = _daisy()
    data = {c: frame[c].to_numpy() for c in frame.columns}
    p = bbcore.predict(manifest, rep, data=data)
    assert p["after"]["x"]["rmse"] == pytest.approx(rep["after"]["x"]["rmse"], rel=1e-9)
    # The window initial states are refitted: to 1e-9 of each window's cost (the RMSE above),
    # which along a window's flat directions (the ball sensor's offset is undetermined on
    # this log) leaves the series up to about 50 nm apart, against an x error of about 1 mm.
    np.testing.assert_allclose(p["series"]["x"]["fitted"], rep["series"]["x"]["fitted"], rtol=0, atol=1e-6)


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda d: d.drop(columns=["y"]), r'column "y".*missing column'),
        (lambda d: d.assign(y=np.where(d.index == 7, np.nan, d["y"])), r"row 7.*not a finite number"),
    ],
)
def test_bad_data_in_memory_names_the_column_and_row(change, match):
    manifest, frame = _daisy()
    with pytest.raises(bbcore.DataError, match=match):
        bbcore.fit(manifest, data=change(frame))


def test_columns_of_different_lengths_and_a_missing_file():
    manifest, frame = _daisy()
    data = {"u": frame["u"].to_numpy(), "y": frame["y"].to_numpy()[:-1]}
    with pytest.raises(bbcore.DataError, match=r"599 samples, but column \"u\" has 600"):
        bbcore.fit(manifest, data=data)
    with pytest.raises(bbcore.DataError, match=r"data.file: missing"):
        bbcore.fit(manifest)


# The README's closed-loop poles (He Zhen et al. 2007): K_d1 and K_d2.
POLES = {
    "he2007_kd1_poles_backlash.toml": [-1, -5, -15, -15],
    "he2007_kd2_backlash.toml": [-0.8, -4, -12.3382 + 19.6387j, -12.3382 - 19.6387j],
}


@pytest.mark.parametrize("name", sorted(POLES))
def test_to_control_closed_loop_poles_are_the_design_poles(name):
    sc = bbcore.Scenario.load(SCEN / name)
    sys = bbcore.to_control(sc, closed_loop=True)
    assert sys.dt == 0.05
    assert sys.state_labels == ["x", "xd", "alpha", "ad"]
    assert sys.input_labels == ["x_ref"] and sys.output_labels == ["x_meas", "alpha_meas"]
    s = np.log(control.poles(sys).astype(complex)) / sys.dt
    want = np.array(POLES[name], dtype=complex)
    # Each design pole matched by one of the closed loop's, to 1e-6 relative (a double pole
    # of a 4x4 matrix is only defined to about sqrt(eps) by any eigenvalue solver).
    for p in want:
        k = np.argmin(np.abs(s - p))
        assert abs(s[k] - p) <= 1e-6 * abs(p), (s, want)
        s = np.delete(s, k)
    # Its DC gain is where the equilibrium holds the ball: without gravity feedforward the
    # beam needs a torque m g x / b, so the ball rests beyond the reference (x* / r > 1).
    lin = bbcore.linearize(sc)
    assert lin.reference == 0.1 and lin.state[0] > 0.1
    assert control.dcgain(sys)[0] == pytest.approx(lin.state[0] / lin.reference, rel=1e-9)
    plant = bbcore.to_control(sc)
    assert plant.dt == 0 and plant.input_labels == ["tau"]


def test_yu2009_linearised_at_its_equilibrium_for_r_star_0_3():
    sc = bbcore.Scenario.load(SCEN / "yu2009_pd_parallel.toml")
    lin = bbcore.linearize(sc, at=0.3)
    A, B, C, D = lin
    assert lin.reference == 0.3 and lin.residual < 1e-12
    # The uncompensated beam weight offsets the ball by 7.85 cm (reference REPORT.md, claim B);
    # the run settles there.
    assert lin.state[0] == pytest.approx(0.3 + 0.0785, abs=2e-4)
    final = bbcore.simulate(sc).states[:, -1]
    assert lin.state[0] == pytest.approx(final[0], abs=1e-6)
    assert lin.state_names == ["r", "rd", "alpha", "ad"] and lin.input_name == "U"
    # Wen Yu (11): the ball's acceleration in alpha at the equilibrium is -(5/7) g cos(alpha*).
    assert A[1, 2] == pytest.approx(-5.0 / 7.0 * 9.8 * np.cos(lin.state[2]), rel=1e-9)
    # The closed loop is stable there, and the summary's poles are its spectrum.
    poles = np.linalg.eigvals(lin.closed_loop["A"])
    assert poles.real.max() < 0
    summ = np.array([complex(*p) for p in bbcore.simulate(sc.with_overrides({"sim.t_end": 1.0})).summary["controller"]["closed_loop_poles_s"]])
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(summ), rtol=1e-6)
    # The simplified model rests at the set point itself.
    simp = bbcore.linearize(sc.with_overrides({"plant.equations": "simplified"}), at=0.3)
    assert simp.state[0] == pytest.approx(0.3, abs=1e-9)
    # An explicit point, and a bad one.
    pt = bbcore.linearize(sc, at={"state": [0.3, 0, 0, 0], "input": 0.0})
    assert pt.reference is None and pt.residual > 0
    with pytest.raises(bbcore.ScenarioError, match=r"at.state: has 2 values"):
        bbcore.linearize(sc, at={"state": [0.3, 0], "input": 0.0})


def test_sweep_specs_are_explicit():
    sc = bbcore.Scenario.load(SCEN / "he2007_kd1_deadzone_square.toml").with_overrides({"sim.t_end": 40.0, "sim.log_dt": 0.05})
    a = bbcore.sweep(sc, {"effect.0.a2": bbcore.Uniform(0.006, 0.0072)}, samples=8, seed=1)
    b = bbcore.sweep(sc, {"effect.0.a2": (0.006, 0.0072)}, samples=8, seed=1)
    np.testing.assert_array_equal(a["effect.0.a2"], b["effect.0.a2"])
    assert len(set(a["effect.0.a2"].tolist())) == 8
    v = bbcore.sweep(sc, {"effect.0.a2": bbcore.Values([0.006, 0.0072])}, samples=8, seed=1)
    assert set(v["effect.0.a2"].tolist()) <= {0.006, 0.0072}
    with pytest.raises(ValueError, match="ambiguous"):
        bbcore.sweep(sc, {"effect.0.a2": [0.006, 0.0072]}, samples=8)
    g = bbcore.sweep(sc, {"effect.0.a2": bbcore.Grid(0.006, 0.0072, 4)})
    np.testing.assert_allclose(g["effect.0.a2"], np.linspace(0.006, 0.0072, 4))
    n = bbcore.sweep(sc, {"effect.0.a2": bbcore.Normal(0.0066, 0.0002)}, samples=16, lhs=True, seed=2)
    assert abs(np.mean(n["effect.0.a2"]) - 0.0066) < 1e-4
    # Latin hypercube: one sample in each of 16 equal-probability strata.
    u = bbcore.sweep(sc, {"effect.0.a2": bbcore.Uniform(0.006, 0.0072)}, samples=16, lhs=True, seed=2)
    strata = np.floor((u["effect.0.a2"] - 0.006) / 0.0012 * 16).astype(int)
    assert sorted(strata.tolist()) == list(range(16))
    calls = []
    bbcore.sweep(sc, {"effect.0.a2": bbcore.Uniform(0.006, 0.0072)}, samples=300, progress=lambda d, t: calls.append((d, t)))
    assert calls[-1] == (300, 300) and len(calls) == 2  # chunks of 256

    def stop(d, t):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        bbcore.sweep(sc, {"effect.0.a2": bbcore.Uniform(0.006, 0.0072)}, samples=300, progress=stop)
    thr = bbcore.threshold(u, "effect.0.a2", segment=2)
    assert 0.0063 < thr < 0.0070
    with pytest.raises(ValueError, match="segment 5"):
        bbcore.threshold(u, "effect.0.a2", segment=5)


def test_sim_result_frame_and_enums(tmp_path):
    sc = bbcore.Scenario.load(SCEN / "he2007_kd1_deadzone_square.toml").with_overrides({"sim.t_end": 40.0})
    r = bbcore.simulate(sc)
    df = r.to_pandas()
    assert list(df.columns[:10]) == ["t", "x", "xd", "alpha", "ad", "x_ref", "u", "u_cmd", "theta", "mode"]
    assert isinstance(df["mode"].dtype, pd.CategoricalDtype)
    assert set(df["mode"].unique()) <= {m.name for m in bbcore.Mode}
    assert "OMEGA" in set(df["mode"])  # the deadzone is visited
    np.testing.assert_array_equal(df["x_ref"].to_numpy(), r.x_ref)
    for e in r.events:
        assert bbcore.Mode(e["from"]).band in (bbcore.Mode.HOLD, bbcore.Mode.CONTACT_PLUS, bbcore.Mode.CONTACT_MINUS, bbcore.Mode.OMEGA)
    outcomes = [s["outcome"] for s in r.summary["segments"]]
    sw = bbcore.sweep(sc, {"effect.0.a2": bbcore.Values([0.0065])})
    got = [bbcore.Outcome(o).name.lower() for o in sw["segment_outcomes"][0]]
    assert got == outcomes
    fig = bbcore.plot.trajectory(r)
    fig.savefig(tmp_path / "run.png", dpi=60)
    marks = [t.get_text() for t in fig.axes[1].texts]
    assert marks == ["S" if o == "settled" else "O" for o in outcomes]
    assert all(ax.get_ylabel() for ax in fig.axes)


def test_nyquist_and_sweep_map_figures(tmp_path):
    sc = bbcore.Scenario.load(SCEN / "he2007_kd1_backlash.toml")
    df = bbcore.describing_function(sc)
    fig = bbcore.plot.nyquist(df)
    fig.savefig(tmp_path / "nyquist.png", dpi=60)
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.texts]
    assert any(t.endswith("rad/s") for t in texts) and any(t.startswith("A = ") for t in texts)
    assert any("limit cycle" in t.get_text() for t in ax.get_legend().get_texts())
    arrows = [c for c in ax.get_children() if type(c).__name__ == "Annotation" and c.arrow_patch is not None]
    assert len(arrows) >= 2
    sq = bbcore.Scenario.load(SCEN / "he2007_kd1_deadzone_square.toml").with_overrides({"sim.t_end": 40.0, "sim.log_dt": 0.05})
    sw = bbcore.sweep(sq, {"effect.0.a2": bbcore.Uniform(0.006, 0.0072), "effect.0.a1": bbcore.Uniform(0.0065, 0.0075)}, samples=12)
    fig = bbcore.plot.sweep_map(sw, "effect.0.a2", "effect.0.a1", segment=2)
    fig.savefig(tmp_path / "map.png", dpi=60)
    assert fig.axes[0].get_xlabel().endswith("(rad)")


def test_every_public_name_is_documented():
    import inspect

    import bbcore.distributed

    missing = []
    for name in bbcore.__all__:
        obj = getattr(bbcore, name)
        if name.startswith("__"):
            continue
        if not (getattr(obj, "__doc__", None) or "").strip():
            missing.append(name)
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr, member in vars(obj).items():
                if attr.startswith("_") or isinstance(member, (int, str)):
                    continue
                if not (getattr(member, "__doc__", None) or "").strip():
                    missing.append(f"{name}.{attr}")
    for mod in (bbcore.plot, bbcore.distributed):
        for name in getattr(mod, "__all__", [n for n in dir(mod) if not n.startswith("_")]):
            obj = getattr(mod, name)
            if callable(obj) and not (obj.__doc__ or "").strip():
                missing.append(f"{mod.__name__}.{name}")
    assert not missing, missing
    assert (ROOT / "docs" / "FORMATS.md").read_text().count("## 11. Python API") == 1
