"""Bhargava 2004 and Umberger 2010 against OpenSim 4.6's probes, term by term (issue #11).

The fixture (tests/fixtures/opensim_metabolics.json, made by tests/fixtures/opensim_metabolics.py
with OpenSim) holds, for a sweep of muscle states, what OpenSim's muscles report and what each
probe gives with one term on at a time, for every option. Our kernels get the same muscle
quantities and must give the same rates to 1e-6 relative. Where OpenSim is importable the same
comparison runs live on a smaller sweep.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from myotendon import energy
from myotendon.params import MuscleParams, MuscleSet

FIXTURES = Path(__file__).resolve().parent / "fixtures"
FIXTURE = FIXTURES / "opensim_metabolics.json"
REL = 1e-6
ABS = 1e-9
"""W: where OpenSim's value is 0 up to rounding (a total clamped to 0 is 1e-14 W there)."""


def _ours(data: dict):
    ms = MuscleSet(MuscleParams(m["name"], m["f_max"], m["l_opt"], data["l_slack"], m["v_max"])
                   for m in data["muscles"])
    muscles = data["muscles"]
    consts = np.array([m["constants"] for m in muscles])
    mp = energy.MetabolicParams.for_muscles(
        ms, slow_twitch=[m["slow_twitch"] for m in muscles],
        specific_tension=[m["specific_tension"] for m in muscles], density=[m["density"] for m in muscles],
        mass={m["name"]: m["mass"] for m in muscles if m["mass"] is not None},
        activation_slow=consts[:, 0], activation_fast=consts[:, 1],
        maintenance_slow=consts[:, 2], maintenance_fast=consts[:, 3])
    return ms, mp


def compare(data: dict) -> dict[str, float]:
    """Every probe of ``data`` against our kernels; returns the worst relative error per model
    and asserts each point within REL (or ABS near zero)."""
    ms, mp = _ours(data)
    inp = {k: np.array(v) for k, v in data["inputs"].items()}
    np.testing.assert_allclose(mp.mass, inp["mass"], rtol=1e-12, err_msg="muscle masses differ from OpenSim's")
    worst: dict[str, float] = {}
    assert data["probes"], "the fixture holds no probes"
    for rec in data["probes"]:
        model = energy.model(rec["model"], **rec["options"])
        where = f"{rec['model']} {rec['variant']} {rec['term']}"
        if rec["term"] == "basal":
            ours = np.array([energy.basal_rate(model, data["body_mass"])])
            theirs = np.array([rec["basal"]])
        else:
            assert rec["basal"] == 0.0, where
            r = energy.rates(model, ms, mp, u=inp["u"], a=inp["a"], l_ce=inp["l_ce"], v_ce=inp["v_ce"],
                             f_active=inp["f_active"], f_passive=inp["f_passive"], f_l=inp["f_l"])
            ours, theirs = r[rec["term"]], np.array(rec["values"])
        err = np.abs(ours - theirs)
        bad = err > REL * np.abs(theirs) + ABS
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            state = {k: float(v[j]) for k, v in inp.items()} if rec["term"] != "basal" else {}
            pytest.fail(f"{where}: {bad.sum()} of {bad.size} points differ; first: ours {ours[j]!r} W, "
                        f"OpenSim {theirs[j]!r} W at {state}")
        rel = err / np.maximum(np.abs(theirs), ABS / REL)
        worst[rec["model"]] = max(worst.get(rec["model"], 0.0), float(rel.max()))
    return worst


def test_fixture_covers_the_sweep():
    data = json.loads(FIXTURE.read_text())
    inp = {k: np.array(v) for k, v in data["inputs"].items()}
    l_norm = inp["l_ce"] / np.array([m["l_opt"] for m in data["muscles"]])
    v = inp["v_ce"]
    assert (v < 0).any() and (v > 0).any() and (v == 0).any(), "shortening, lengthening and isometric"
    assert inp["a"].min() == 0.0 and inp["a"].max() == 1.0
    assert inp["u"].min() == 0.0 and inp["u"].max() == 1.0
    # Millard's muscle keeps its fibre at 0.4441 l_opt or longer (its minimum fibre length); the
    # maintenance curve is flat below 0.5, so the sweep still spans every segment of it
    assert l_norm.min() < 0.45 and l_norm.max() >= 1.6 - 1e-12
    variants = {(p["model"], p["variant"]) for p in data["probes"]}
    assert len(variants) == 16, "every option of both probes"
    # the floors and clamps are exercised: totals at the 1 W/kg floor and clamped to 0
    totals = [p for p in data["probes"] if p["term"] == "total" and p["variant"] == "default"]
    for p in totals:
        vals = np.array(p["values"])
        assert np.isclose(vals, inp["mass"], rtol=1e-12).any(), f"{p['model']}: no total at the heat floor"
        assert (np.abs(vals) < 1e-9).any(), f"{p['model']}: no total clamped to 0"


def test_rates_match_opensim_fixture():
    data = json.loads(FIXTURE.read_text())
    worst = compare(data)
    assert set(worst) == {"bhargava2004", "umberger2010"}


def test_rates_match_opensim_live():
    if importlib.util.find_spec("opensim") is None:
        pytest.skip("OpenSim is not installed (the 'bench' extra: pip install -e '.[bench]'); "
                    "the stored fixture was compared instead")
    spec = importlib.util.spec_from_file_location("opensim_metabolics", FIXTURES / "opensim_metabolics.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    points = mod.sweep((0.0, 0.3, 1.0), (0.0, 0.5, 1.0), (0.4, 1.0, 1.6), (-1.2, -0.2, 0.0, 0.4))
    worst = compare(mod.evaluate(points))
    assert set(worst) == {"bhargava2004", "umberger2010"}
