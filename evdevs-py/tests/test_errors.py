"""Malformed inputs raise evdevs exceptions (never a panic, never a result) whose message is
the CLI's: it names the file and line:column, or the model path, or the option."""

import re

import numpy as np
import pytest

import evdevs

BOLT = "models/bev_bolt.ron"
PRIUS = "models/hev_prius.ron"


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def bolt():
    return evdevs.Model.from_file(BOLT)


def bolt_text():
    with open(BOLT) as f:
        return f.read()


# (id, callable taking tmp_path, exception class, regex the message must match)
CASES = [
    ("missing file", lambda t: evdevs.Model.from_file(t / "nope.ron"), evdevs.ModelError, r"nope\.ron: cannot read"),
    ("ron syntax", lambda t: evdevs.Model.from_file(write(t, "bad.ron", "(name: \"x\",\n components: [\n")),
     evdevs.ModelError, r"bad\.ron:\d+:\d+: "),
    ("unknown block type", lambda t: evdevs.Model.from_file(
        write(t, "u.ron", '(name: "x", components: [\n  ("a", Bogus(())),\n])')),
     evdevs.ModelError, r"u\.ron:2:\d+: unknown block type `Bogus`"),
    ("unknown field", lambda t: evdevs.Model.from_file(
        write(t, "f.ron", bolt_text().replace("mass_kg", "mass_kgg", 1))),
     evdevs.ModelError, r"f\.ron:\d+:\d+: .*mass_kgg"),
    ("from_str syntax", lambda t: evdevs.Model.from_str("(name: ", path="mine.ron"), evdevs.ModelError,
     r"mine\.ron:1:\d+: "),
    ("wrong wiring", lambda t: evdevs.Model.from_file(
        write(t, "w.ron", bolt_text().replace('"motor.shaft_w"', '"motor.shaft_ww"', 1))).run(cycle="udds"),
     evdevs.ModelError, r"w\.ron.*shaft_ww"),
    ("set unknown field", lambda t: bolt().set("wheels.road_load.mas_kg", 1.0), evdevs.ModelError,
     r"models/bev_bolt\.ron: set wheels\.road_load\.mas_kg=1\.0: .*did you mean \"mass_kg\""),
    ("set unknown component", lambda t: bolt().set("wheel.road_load.mass_kg", 1.0), evdevs.ModelError,
     r"models/bev_bolt\.ron: set wheel\.road_load\.mass_kg"),
    ("set out of range", lambda t: bolt().set("wheels.road_load.mass_kg", -5.0), evdevs.ModelError,
     r"mass_kg = -5: must be finite and > 0"),
    ("set wrong type", lambda t: bolt().set("wheels.road_load.mass_kg", "Some(3)"), evdevs.ModelError,
     r"set wheels\.road_load\.mass_kg=Some\(3\)"),
    ("set a dict", lambda t: bolt().set("wheels.road_load.mass_kg", {"a": 1}), TypeError, r"cannot set a parameter to a dict"),
    ("unknown cycle", lambda t: bolt().run(cycle="udd"), evdevs.CycleError, r'unknown drive cycle "udd" \(did you mean "udds"\?\)'),
    ("cycle not a number", lambda t: bolt().run(cycle=write(t, "c.csv", "time_s,speed_mps\n0,0\n1,x\n")),
     evdevs.CycleError, r"c\.csv:3: speed_mps `x` is not a number"),
    ("cycle time decreasing", lambda t: evdevs.Cycle.from_csv(write(t, "d.csv", "time_s,speed_mps\n0,0\n5,1\n4,1\n")),
     evdevs.CycleError, r"d\.csv:4: time_s 4 does not increase"),
    ("arrays lengths", lambda t: evdevs.Cycle.from_arrays([0, 1, 2], [0, 1]), evdevs.CycleError,
     r"arrays: the columns differ in length: time_s has 3 points, speed_mps 2"),
    ("arrays negative speed", lambda t: evdevs.Cycle.from_arrays([0, 1], [0, -1], name="mine"), evdevs.CycleError,
     r"mine:2: speed_mps -1 is negative"),
    ("arrays NaN", lambda t: evdevs.Cycle.from_arrays([0, 1], [0, np.nan]), evdevs.CycleError, r"arrays:2: speed_mps is NaN"),
    ("arrays 2-D", lambda t: evdevs.Cycle.from_arrays([[0, 1]], [[0, 1]]), ValueError, r"must be 1-D"),
    ("cycle wrong type", lambda t: bolt().run(cycle=3), TypeError, r"cycle: expected an evdevs\.Cycle"),
    ("no end", lambda t: bolt().run(), evdevs.Error, r"drive cycle"),
    ("sample zero", lambda t: bolt().run(cycle="udds", sample=0), evdevs.RunError,
     r"running models/bev_bolt\.ron: --sample: 0 s is not a positive number"),
    ("until negative", lambda t: bolt().run(cycle="udds", until=-1), evdevs.RunError, r"running models/bev_bolt\.ron: "),
    ("until infinite", lambda t: bolt().run(cycle="udds", until=float("inf")), evdevs.RunError, r"--until inf s"),
    ("events syntax", lambda t: bolt().run(cycle="udds", events=write(t, "e.ron", "Events([\n (at: Time(1.0), target: )\n])")),
     evdevs.ModelError, r"e\.ron:2:\d+: "),
    ("events unknown target", lambda t: bolt().run(
        cycle="udds", events=write(t, "e.ron", 'Events([(at: Time(1.0), target: "nobody.pedal", value: Value(0.5))])')),
     evdevs.ModelError, r"nobody"),
    ("strict with a warning", lambda t: evdevs.Model.from_file(PRIUS).run(cycle="hwfet", strict=True),
     evdevs.RunError, r"models/hev_prius\.ron: strict: the run has 2 warnings: a battery reached its SOC floor"),
    ("study syntax", lambda t: evdevs.sweep(write(t, "s.ron", '(topology: "x.ron",\n cycles: [udds])')),
     evdevs.StudyError, r"s\.ron:2:\d+: "),
    ("study dict unknown field", lambda t: evdevs.sweep({"topology": BOLT, "cycle": ["udds"]}), evdevs.StudyError,
     r"<study dict>:\d+:\d+: unknown field `cycle`"),
    ("study unknown parameter", lambda t: evdevs.sweep({"topology": BOLT, "cycles": ["udds"], "parameters": [
        {"path": "wheels.road_load.mas_kg", "values": {"List": [1500]}}]}), evdevs.StudyError, r"mas_kg"),
    ("study jobs 0", lambda t: evdevs.sweep({"topology": BOLT, "cycles": ["udds"]}, jobs=0), ValueError, r"jobs=0"),
    ("perf hold", lambda t: evdevs.perf(BOLT, hold=5), ValueError, r"hold=5"),
    ("optimum of a BEV", lambda t: evdevs.optimum(BOLT, "udds", soc_points=11, controls=5), evdevs.StudyError, r"."),
    ("optimum grid", lambda t: evdevs.optimum("models/hev_prius.ron", "udds", soc_points=1), evdevs.StudyError, r"soc_points"),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_malformed_input_raises_with_the_position(tmp_path, case):
    _, call, kind, pattern = case
    with pytest.raises(kind) as e:
        call(tmp_path)
    assert re.search(pattern, str(e.value)), str(e.value)
    assert "panicked" not in str(e.value)


def test_the_exceptions_are_one_hierarchy():
    for k in (evdevs.ModelError, evdevs.CycleError, evdevs.RunError, evdevs.StudyError):
        assert issubclass(k, evdevs.Error) and issubclass(k, Exception)
    assert evdevs.ModelError.__module__ == "evdevs"


def test_a_refused_set_leaves_the_model_unchanged():
    m = bolt()
    before = m.to_ron()
    with pytest.raises(evdevs.ModelError):
        m.update({"wheels.road_load.mass_kg": 1700.0, "battery.initial_soc": 3.0})
    assert m.to_ron() == before
    m.update({"wheels.road_load.mass_kg": 1700.0})
    assert m.to_ron() != before


def test_warnings_are_run_warnings():
    with pytest.warns(evdevs.RunWarning, match=r"models/hev_prius\.ron: a battery reached its SOC floor"):
        r = evdevs.Model.from_file(PRIUS).run(cycle="hwfet")
    assert r.warnings and r.summary["warnings"]
    assert [w["message"] for w in r.summary["warnings"]] == r.warnings
