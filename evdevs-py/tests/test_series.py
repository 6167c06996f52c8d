"""The series: lengths from the duration and the sample period, units of every column of every
bundled model, finite values, and the pandas / polars frames' columns."""

import numpy as np
import pytest

import evdevs
from conftest import MODELS, ROOT

UNITS = {"time_s": "s", "target_mps": "m/s", "speed_mps": "m/s", "position_m": "m", "soc": "1",
         "battery_power_w": "W", "motor_power_w": "W", "engine_power_w": "W", "fuel_l": "L"}


@pytest.mark.parametrize("sample", [1.0, 0.5, 7.0, 0.3])
def test_lengths_follow_the_duration_and_the_sample(sample):
    cycle = evdevs.Cycle.bundled("udds")
    r = evdevs.Model.from_file("models/bev_bolt.ron").run(cycle=cycle, sample=sample)
    # Every multiple of the period, and the end of the cycle when it falls between two.
    expected = np.arange(0.0, cycle.duration_s + 1e-9, sample)
    if expected[-1] < cycle.duration_s:
        expected = np.append(expected, cycle.duration_s)
    t = r.series["time_s"]
    assert len(r) == len(t) == len(expected)
    assert all(len(v) == len(t) for v in r.series.values())
    np.testing.assert_allclose(t, expected, rtol=0, atol=1e-9)


def test_until_stops_the_series():
    r = evdevs.Model.from_file("models/bev_bolt.ron").run(cycle="udds", until=100.5, sample=1.0)
    assert r.series["time_s"][-1] <= 100.5 and len(r) in (101, 102)
    assert r.summary["duration_s"] == 100.5


@pytest.mark.parametrize("model", MODELS, ids=lambda p: p.stem)
def test_every_column_has_a_unit_and_finite_values(model):
    r = evdevs.Model.from_file(model.relative_to(ROOT)).run(cycle="udds", sample=10.0)
    assert r.columns[: len(UNITS)] == list(UNITS)
    units = r.units
    for c, u in UNITS.items():
        assert units[c] == u, c
    missing = [c for c, u in units.items() if u is None]
    assert not missing, missing
    for c, v in r.series.items():
        # Finite, but for an unbounded quantity (an unlimited tank's remaining fuel): +inf
        # throughout.
        assert v.dtype == np.float64 and not np.isnan(v).any(), c
        assert np.isfinite(v).all() or (v == np.inf).all(), c


def test_the_standard_columns_carry_the_summary():
    r = evdevs.Model.from_file("models/conv_fusion.ron").run(cycle="hwfet")
    s = r.series
    assert s["fuel_l"][-1] == pytest.approx(r.summary["fuel_l"], rel=1e-9)
    assert s["position_m"][-1] / 1000 == pytest.approx(r.summary["distance_km"], rel=1e-6)


def test_the_ledger_and_components():
    r = evdevs.Model.from_file("models/bev_bolt.ron").run(cycle="udds")
    led, sides = r.ledger, r.ledger_sides
    assert led["aero"] / 3.6e6 == pytest.approx(r.summary["energy_kwh"]["aero"], rel=1e-12)
    src = sum(j for k, j in led.items() if sides[k] == "source")
    snk = sum(j for k, j in led.items() if sides[k] == "sink")
    assert abs(src - snk) <= 1e-6 * max(src, snk)
    comps = r.components
    assert "bev_bolt.battery" in comps and comps["bev_bolt.battery"]["kind"] == "Battery"
    for k in led:
        assert sum(c["ledger"][k] for c in comps.values()) == pytest.approx(led[k], rel=1e-9, abs=1e-6)


def test_to_pandas_has_the_series_columns():
    pd = pytest.importorskip("pandas")
    r = evdevs.Model.from_file("models/hev_prius.ron").run(cycle="udds")
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == r.columns
    assert len(df) == len(r)
    assert all(str(t) == "float64" for t in df.dtypes)
    np.testing.assert_array_equal(df["soc"].to_numpy(), r.series["soc"])
    assert df.attrs["units"]["speed_mps"] == "m/s"


def test_to_polars_has_the_series_columns():
    pl = pytest.importorskip("polars")
    r = evdevs.Model.from_file("models/bev_bolt.ron").run(cycle="udds")
    df = r.to_polars()
    assert df.columns == r.columns and df.height == len(r)


def test_cycles_expose_their_points():
    assert evdevs.cycles() == ["udds", "hwfet"]
    c = evdevs.Cycle("udds")
    assert c == evdevs.Cycle.bundled("UDDS") and c.name == "udds"
    assert len(c) == len(c.time_s) == len(c.speed_mps) == len(c.grade) == 1370
    assert c.duration_s == 1369.0 and c.distance_m == pytest.approx(11_990, rel=0.01)
    flat = evdevs.Cycle.from_arrays(np.array([0.0, 10.0]), [0.0, 5.0])
    assert list(flat.grade) == [0.0, 0.0]
