"""Results from Python are the CLI's, bit for bit: the summary (every key but the wall time)
and every series column, for every bundled model on both bundled cycles, with overrides, an
event script, a charge-sustaining run and a Cycle built from arrays."""

import csv
import json
import math

import numpy as np
import pytest

import evdevs
from conftest import MODELS, ROOT


def cli_run(cli, tmp_path, model, *args):
    s, o = tmp_path / "s.json", tmp_path / "o.csv"
    cli("run", model, "--summary", s, "--out", o, *args)
    summary = json.loads(s.read_text())
    with open(o, newline="") as f:
        rows = list(csv.reader(f))
    series = {c: np.array([float(r[j]) for r in rows[1:]]) for j, c in enumerate(rows[0])}
    return summary, series, rows[0]


def assert_same(py, summary, series, header):
    a, b = dict(py.summary), dict(summary)
    a.pop("wall_s")
    b.pop("wall_s")
    assert a == b
    assert py.columns == header
    for c in header:
        np.testing.assert_array_equal(py.series[c], series[c], err_msg=c)


@pytest.mark.parametrize("cycle", ["udds", "hwfet"])
@pytest.mark.parametrize("model", MODELS, ids=lambda p: p.stem)
def test_every_bundled_model_matches_the_cli(cli, tmp_path, model, cycle):
    rel = model.relative_to(ROOT)
    summary, series, header = cli_run(cli, tmp_path, rel, "--cycle", cycle)
    py = evdevs.Model.from_file(rel).run(cycle=cycle)
    assert_same(py, summary, series, header)


def test_overrides_events_until_and_sample_match_the_cli(cli, tmp_path):
    m = "models/series_hybrid.ron"
    args = ["--cycle", "udds", "--events", "models/events/example.ron", "--until", "700", "--sample", "0.5",
            "--set", "battery.initial_soc=0.7", "--set", "wheels.road_load.mass_kg=1900"]
    summary, series, header = cli_run(cli, tmp_path, m, *args)
    py = (evdevs.Model.from_file(m).set("battery.initial_soc", 0.7).set("wheels.road_load.mass_kg", 1900)
          .run(cycle="udds", events="models/events/example.ron", until=700, sample=0.5))
    assert_same(py, summary, series, header)
    assert py.series["time_s"][-1] == 700.0


def test_a_charge_sustaining_run_matches_the_cli(cli, tmp_path):
    summary, series, header = cli_run(cli, tmp_path, "models/hev_prius.ron", "--cycle", "udds", "--charge-sustaining")
    py = evdevs.Model.from_file("models/hev_prius.ron").run(cycle="udds", charge_sustaining=True)
    assert_same(py, summary, series, header)
    assert py.summary["charge_sustaining"]["converged"]


def test_a_cycle_from_arrays_runs_as_its_csv(tmp_path):
    udds = evdevs.Cycle.bundled("udds")
    t, v = udds.time_s, udds.speed_mps
    grade = 0.01 * np.sin(t / 100.0)
    p = tmp_path / "mine.csv"
    with open(p, "w") as f:
        f.write("time_s,speed_mps,grade\n")
        for row in zip(t, v, grade):
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    m = evdevs.Model.from_file("models/bev_bolt.ron")
    a = m.run(cycle=evdevs.Cycle.from_arrays(t, v, grade, name="mine"))
    b = m.run(cycle=evdevs.Cycle.from_csv(p))
    c = m.run(cycle=str(p))
    for r in (b, c):
        assert {k: x for k, x in a.summary.items() if k != "wall_s"} == {
            k: x for k, x in r.summary.items() if k != "wall_s"
        }
        np.testing.assert_array_equal(a.series["soc"], r.series["soc"])


def test_model_from_str_runs_as_its_file():
    text = (ROOT / "models/bev_bolt.ron").read_text()
    a = evdevs.Model.from_str(text, path="models/bev_bolt.ron").run(cycle="udds")
    b = evdevs.Model.from_file("models/bev_bolt.ron").run(cycle="udds")
    assert a.summary["battery_wh_per_km"] == b.summary["battery_wh_per_km"]


def test_an_edited_cycle_file_is_read_again(tmp_path):
    """Regression: cycles resolved by name or path are cached; a changed file must not be."""
    p = tmp_path / "c.csv"
    p.write_text("time_s,speed_mps\n0,0\n100,10\n200,0\n")
    m = evdevs.Model.from_file("models/bev_bolt.ron")
    first = m.run(cycle=str(p)).summary["distance_km"]
    # The same length, at once (the same modification time, likely): the bytes differ.
    p.write_text("time_s,speed_mps\n0,0\n100,20\n200,0\n")
    second = m.run(cycle=str(p)).summary["distance_km"]
    assert math.isclose(first, 1.0, rel_tol=0.02) and math.isclose(second, 2.0, rel_tol=0.02)


def test_perf_and_label_match_the_cli(cli_json):
    for m in ["models/bev_bolt.ron", "models/conv_fusion.ron"]:
        assert evdevs.perf(m) == cli_json("perf", m, "--json")
        assert evdevs.label(evdevs.Model.from_file(m)) == cli_json("label", m, "--json")


def test_optimum_matches_the_cli(cli_json):
    args = ["--soc-points", "41", "--controls", "11"]
    c = cli_json("optimum", "models/hev_prius.ron", "--cycle", "udds", *args, "--json")
    o = evdevs.optimum("models/hev_prius.ron", "udds", soc_points=41, controls=11)
    # Every key of `evdevs optimum --json` but the DP's wall time and the comparisons.
    keys = set(c) - {"seconds", "compare"}
    assert keys <= set(o)
    assert {k: o[k] for k in keys} == {k: c[k] for k in keys}
    assert o["replay"]["fuel_l_per_100km"] == c["replayed_fuel_l_per_100km"]
    traj = o["trajectory"]
    assert len(traj["time_s"]) == len(evdevs.Cycle.bundled("udds")) - 1
    assert set(traj) == {"time_s", "speed_mps", "demand_w", "soc", "engine_w", "motor_w", "brake_w",
                         "battery_w", "fuel_w"}
    bare = evdevs.optimum("models/hev_prius.ron", "udds", soc_points=41, controls=11, replay=False)
    assert bare["fuel_l_per_100km"] == c["fuel_l_per_100km"] and bare["replayed_fuel_l_per_100km"] is None
    assert "replay" not in bare


def test_check_lists_the_blocks_as_the_cli(cli):
    lines = cli("check", "models/bev_awd.ron").stdout.splitlines()
    expected = [tuple(l.strip()[:-1].split(" [")) for l in lines if l.startswith("  ") and not l.startswith("    ")]
    assert evdevs.Model.from_file("models/bev_awd.ron").check() == expected
    assert len(expected) > 5


def test_a_copy_is_independent():
    m = evdevs.Model.from_file("models/bev_bolt.ron")
    before = m.run(cycle="udds").summary["battery_wh_per_km"]
    c = m.copy().set("wheels.road_load.mass_kg", 2200.0)
    assert m.run(cycle="udds").summary["battery_wh_per_km"] == before
    assert c.run(cycle="udds").summary["battery_wh_per_km"] > before + 5


def test_allow_slow_accepts_a_tiny_step():
    text = (ROOT / "models/bev_bolt.ron").read_text()
    slow = evdevs.Model.from_file("models/bev_bolt.ron").set("wheels.h_max_s", 1e-5)
    with pytest.raises(evdevs.ModelError, match=r"h_max_s"):
        slow.check()
    fine = evdevs.Model.from_file("models/bev_bolt.ron", allow_slow=True).set("wheels.h_max_s", 1e-5)
    assert fine.check()
    assert evdevs.Model.from_str(text, path="models/bev_bolt.ron", allow_slow=True).set("wheels.h_max_s", 1e-5).check()


def test_pickled_models_and_cycles_run_the_same():
    import pickle

    m = evdevs.Model.from_file("models/hev_prius.ron").set("wheels.road_load.mass_kg", 1600.0)
    c = evdevs.Cycle.from_arrays([0, 50, 100, 200], [0, 12, 12, 0], [0, 0.02, 0.02, 0], name="hill")
    m2, c2 = pickle.loads(pickle.dumps(m)), pickle.loads(pickle.dumps(c))
    assert c2 == c and c2.name == "hill" and m2.path == m.path
    a, b = m.run(cycle=c), m2.run(cycle=c2)
    assert {k: v for k, v in a.summary.items() if k != "wall_s"} == {
        k: v for k, v in b.summary.items() if k != "wall_s"
    }
