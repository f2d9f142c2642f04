"""The measured-data loop on logs made by code other than the engine
(`python/independent/independent_log.py`: SciPy, written from the paper and FORMATS.md, sharing
no code with bbsim). The study over more of them is in README ("Logs made by other code");
this is its CI slice: one stick-slip log with a play, and the null log."""
import json
import pathlib
import sys

import numpy as np
import pytest

import bbcore
from conftest import ROOT

sys.path.insert(0, str(ROOT / "python" / "independent"))
import independent_log as gen  # noqa: E402


def _fit(tmp_path, effects, seed, ref="square"):
    manifest = gen.write(tmp_path, effects, seed, 120.0, ref)
    rep = bbcore.fit(manifest)
    return {f["kind"]: f["params"] for f in rep["effects"]}, rep


def test_the_generator_sticks_the_beam_and_writes_the_declared_model(tmp_path):
    stuck = []
    gen.simulate({"coulomb_beam": {"tc": 0.02}}, 3, 20.0, states=stuck)
    stuck = np.array(stuck)
    # Dry friction in the drive holds the beam still (mode 0, at rest) for a good share of
    # the samples, and it moves again.
    at_rest = stuck[:, 5] == 0
    assert 0.2 < at_rest.mean() < 0.95
    assert np.all(stuck[at_rest, 3] == 0.0)
    free = []
    gen.simulate({}, 3, 20.0, states=free)
    assert np.all(np.array(free)[1:, 3] != 0.0)
    manifest = gen.write(tmp_path, {}, 3, 5.0)
    text = pathlib.Path(manifest).read_text()
    assert "[[effect]]" not in text and 'file = "log.csv"' in text
    assert json.loads((tmp_path / "truth.json").read_text())["effects"] == {}
    with pytest.raises(ValueError, match="unknown key 'tau'"):
        gen.parse_effect("coulomb_beam:tau=0.1")


def test_null_log_of_other_code_gets_no_effect(tmp_path):
    found, rep = _fit(tmp_path, {}, 11)
    assert found == {}, rep["effects"]


def test_stick_slip_and_play_in_a_log_of_other_code_are_found(tmp_path):
    truth = {"coulomb_beam": {"tc": 0.015}, "backlash": {"a1": 0.004}}
    found, rep = _fit(tmp_path, truth, 16)
    assert set(found) == set(truth), rep["effects"]
    for kind, params in truth.items():
        for key, value in params.items():
            assert found[kind][key] == pytest.approx(value, rel=0.1), (kind, key, found)


def test_dry_friction_on_a_sagging_track_of_other_code_is_found_beyond_the_catalogue(tmp_path):
    # Dry ball friction on a track sagging in the middle (slope 0.1 rad per metre of travel,
    # outside the catalogue), with steps. Round 1's best catalogue effect is a deadzone band
    # 0.019 rad wide (a plausible value), ahead of the friction; the friction completed by
    # the terms its residual proposes (the sag's slope) beats the band completed by its own,
    # and the fit ends with both effects at their truth (session 23's code ended with the
    # band, three terms, a small friction and an angle offset).
    manifest = gen.write(
        tmp_path, {"coulomb_ball": {"f": 0.02}, "bowed_track": {"kappa": 0.1}}, 39, 120.0, "steps"
    )
    rep = bbcore.fit(manifest, discover=True)
    found = {f["kind"]: f["params"] for f in rep["effects"]}
    assert set(found) == {"coulomb_ball", "force_terms"}, rep["effects"]
    assert found["coulomb_ball"]["f"] == pytest.approx(0.02, rel=0.1), found
    # A slope of -kappa per metre is a force of -kappa m g per metre on the ball.
    assert found["force_terms"] == pytest.approx({"x": -0.1 * 0.27 * 9.81}, rel=0.1), found
    assert "in place of backlash_deadzone" in rep["effects"][0]["evidence"], rep["effects"][0]
