"""Sweeps from Python: a study file or a dict, the CLI's table (same columns, same cells),
the same whatever the thread count; a failed point's cells are missing, not NaN."""

import csv

import numpy as np
import pytest

import evdevs

STUDY = {
    "topology": "models/bev_bolt.ron",
    "cycles": ["udds", "hwfet"],
    "parameters": [
        {"path": "wheels.road_load.mass_kg", "values": {"Linspace": {"start": 1400, "end": 2000, "count": 4}}},
        {"path": "wheels.road_load.drag_coef", "values": {"List": [0.25, 0.31]}},
    ],
}


def write_study(tmp_path):
    p = tmp_path / "s.ron"
    p.write_text(
        '(topology: "%s", cycles: ["udds", "hwfet"], parameters: [\n'
        ' (path: "wheels.road_load.mass_kg", values: Linspace(start: 1400, end: 2000, count: 4)),\n'
        ' (path: "wheels.road_load.drag_coef", values: List([0.25, 0.31])),\n])\n'
        % (tmp_path.cwd() / "models/bev_bolt.ron")
    )
    return p


def test_a_dict_study_is_the_file_study_and_the_cli_table(cli, tmp_path):
    p = write_study(tmp_path)
    a = evdevs.sweep(STUDY, jobs=2)
    b = evdevs.sweep(p, jobs=1)
    out = tmp_path / "t.csv"
    cli("sweep", p, "--out", out, "--jobs", "2")
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    assert a.columns == b.columns == rows[0]
    assert len(a) == len(b) == len(rows) - 1 == 16
    for j, c in enumerate(rows[0]):
        cells = [r[j] for r in rows[1:]]
        for t in (a, b):
            col = t[c]
            if col.dtype.kind in "fi":
                expected = np.array([float(x) for x in cells])
                np.testing.assert_array_equal(np.asarray(col, dtype=float), expected, err_msg=c)
            else:
                assert list(col) == cells, c


def test_the_table_is_the_same_whatever_the_threads():
    a, b = evdevs.sweep(STUDY, jobs=1), evdevs.sweep(STUDY, jobs=3)
    for c in a.columns:
        np.testing.assert_array_equal(a[c], b[c], err_msg=c)


def test_a_failed_point_is_missing_not_nan():
    pd = pytest.importorskip("pandas")
    study = {"topology": "models/bev_bolt.ron", "cycles": ["udds"],
             "parameters": [{"path": "battery.initial_soc", "values": {"List": [0.9, 1.5]}}]}
    t = evdevs.sweep(study)
    status = list(t["status"])
    assert status[0] == "ok" and status[1] != "ok"
    wh = t["battery_wh_per_km"]
    assert isinstance(wh, np.ma.MaskedArray) and wh.mask.tolist() == [False, True]
    df = t.to_pandas()
    assert list(df.columns) == t.columns
    assert str(df["battery_wh_per_km"].dtype) == "Float64" and df["battery_wh_per_km"].isna().tolist() == [False, True]
    assert df["point"].tolist() == [0, 1]


def test_to_polars_of_a_table():
    pl = pytest.importorskip("polars")
    t = evdevs.sweep({"topology": "models/bev_bolt.ron", "cycles": ["udds"]})
    df = t.to_polars()
    assert df.columns == t.columns and df.height == 1


def test_a_latin_hypercube_and_metrics_from_a_dict():
    t = evdevs.sweep({
        "topology": "models/bev_bolt.ron", "cycles": ["udds"],
        "parameters": [{"path": "wheels.road_load.mass_kg", "values": {"Range": {"min": 1500, "max": 1900}}}],
        "sampling": {"LatinHypercube": {"points": 3, "seed": 7}},
        "metrics": ["Summary", "Perf"],
    })
    assert len(t) == 3 and "perf.t_0_60_mph_s" in t.columns
    m = t["wheels.road_load.mass_kg"]
    assert ((m >= 1500) & (m <= 1900)).all()


def test_to_polars_of_a_failed_point_is_null():
    pl = pytest.importorskip("polars")
    study = {"topology": "models/bev_bolt.ron", "cycles": ["udds"],
             "parameters": [{"path": "battery.initial_soc", "values": {"List": [0.9, 1.5]}}]}
    df = evdevs.sweep(study).to_polars()
    assert df["battery_wh_per_km"].null_count() == 1 and df["battery_wh_per_km"][0] > 50
    assert df["point"].to_list() == [0, 1]
