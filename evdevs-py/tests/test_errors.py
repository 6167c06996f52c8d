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
    ("no cycle", lambda t: bolt().run(), evdevs.ModelError,
     r'models/bev_bolt\.ron: component "bev_bolt\.driver" is a Driver: give a drive cycle'),
    ("no cycle, charge-sustaining", lambda t: evdevs.Model.from_file(PRIUS).run(charge_sustaining=True),
     evdevs.ModelError, r'^models/hev_prius\.ron: component "hev_prius\.driver" is a Driver'),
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
    ("perf hold", lambda t: evdevs.perf(BOLT, hold=5), evdevs.StudyError,
     r"models/bev_bolt\.ron: hold time 5 s: must be between 10 and 300 s"),
    ("optimum of a BEV", lambda t: evdevs.optimum(BOLT, "udds", soc_points=11, controls=5), evdevs.StudyError,
     r"models/bev_bolt\.ron: the DP optimum needs a hybrid with wheels, an engine, a battery pack and a fuel: no Engine"),
    ("optimum negative grid", lambda t: evdevs.optimum(PRIUS, "udds", soc_points=-1), ValueError, r"soc_points=-1"),
    ("study jobs negative", lambda t: evdevs.sweep({"topology": BOLT, "cycles": ["udds"]}, jobs=-1), ValueError, r"jobs=-1"),
    ("study dict NaN", lambda t: evdevs.sweep({"topology": BOLT, "cycles": ["udds"], "parameters": [
        {"path": "wheels.road_load.mass_kg", "values": {"List": [1500, float("nan")]}}]}), evdevs.StudyError,
     r"<study dict>: parameters\[0\]\.values\.List\[1\]: nan is not a finite number"),
    ("study dict object", lambda t: evdevs.sweep({"topology": BOLT, "cycles": [object()]}), evdevs.StudyError,
     r"<study dict>: cycles\[0\]: a object cannot be written in a study"),
    ("study dict unknown variant", lambda t: evdevs.sweep({"topology": BOLT, "cycles": ["udds"], "parameters": [
        {"path": "wheels.road_load.mass_kg", "values": {"Linspce": {"start": 1}}}]}), evdevs.StudyError,
     r"<study dict>:\d+:\d+: parameters\[0\]\.values: unknown variant `Linspce`"),
    ("set a numpy bool on a number", lambda t: bolt().set("wheels.road_load.mass_kg", np.bool_(True)),
     evdevs.ModelError, r"set wheels\.road_load\.mass_kg=true"),
    ("study dict nested unknown field", lambda t: evdevs.sweep({"topology": BOLT, "cycles": ["udds"], "parameters": [
        {"path": "wheels.road_load.mass_kg", "valuez": {"List": [1500]}}]}), evdevs.StudyError,
     r"<study dict>:\d+:\d+: parameters\[0\]: unknown field `valuez`"),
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


# Files the CLI reads the same way: its message (after "error: ") holds the exception's.
CLI_CASES = [
    ("syntax", "bad.ron", "(name: \"x\",\n components: [\n", ["run", "{f}", "--cycle", "udds"],
     lambda f: evdevs.Model.from_file(f)),
    ("block type", "u.ron", '(name: "x", components: [\n  ("a", Bogus(())),\n])', ["run", "{f}", "--cycle", "udds"],
     lambda f: evdevs.Model.from_file(f)),
    ("cycle", "c.csv", "time_s,speed_mps\n0,0\n1,x\n", ["run", BOLT, "--cycle", "{f}"],
     lambda f: bolt().run(cycle=f)),
    ("events", "e.ron", "Events([\n (at: Time(1.0), target: )\n])", ["run", BOLT, "--cycle", "udds", "--events", "{f}"],
     lambda f: bolt().run(cycle="udds", events=f)),
    ("study", "s.ron", '(topology: "x.ron",\n cycles: [udds])', ["sweep", "{f}", "--out", "{f}.csv"],
     lambda f: evdevs.sweep(f)),
]


@pytest.mark.parametrize("case", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_file_errors_carry_the_cli_message(cli, tmp_path, case):
    _, name, text, args, call = case
    f = write(tmp_path, name, text)
    p = cli(*[a.replace("{f}", str(f)) for a in args], check=False)
    assert p.returncode != 0
    with pytest.raises(evdevs.Error) as e:
        call(f)
    assert str(e.value) in p.stderr, (str(e.value), p.stderr)


def test_a_numpy_value_sets_as_its_python_value():
    m = bolt().set("wheels.road_load.mass_kg", np.float64(1800.0)).set("battery.initial_soc", np.float32(0.5))
    assert "mass_kg: 1800.0" in m.to_ron()


def test_a_list_that_holds_itself_is_refused():
    """Regression: a recursive or deeply nested list overflowed the stack (a segfault)."""
    l = []
    l.append(l)
    with pytest.raises(ValueError, match="nested more than"):
        bolt().set("wheels.road_load.mass_kg", l)
    v = []
    for _ in range(10000):
        v = [v]
    with pytest.raises(ValueError, match="nested more than"):
        bolt().update({"wheels.road_load.mass_kg": v})


def test_long_values_are_cut_in_messages():
    with pytest.raises(evdevs.ModelError) as e:
        bolt().set("wheels.road_load.mass_kg", "(" * 100000)
    assert str(e.value).startswith("models/bev_bolt.ron: set wheels.road_load.mass_kg=" + "(" * 80 + "…: ")


def test_array_arguments_are_checked():
    with pytest.raises(TypeError, match="real numbers"):
        evdevs.Cycle.from_arrays([0, 1], np.array([0, 1j]))
    with pytest.raises(ValueError, match="masked"):
        evdevs.Cycle.from_arrays([0, 1], np.ma.masked_array([0.0, 1.0], mask=[False, True]))
    with pytest.raises(TypeError):
        evdevs.optimum(PRIUS, "udds", soc_points=20.9)
    t = evdevs.sweep({"topology": BOLT, "cycles": ["udds"], "parameters": [
        {"path": "wheels.road_load.mass_kg", "values": {"List": np.array([1500.0, 1600.0], dtype=np.float32)}}]})
    assert list(t["wheels.road_load.mass_kg"]) == [1500.0, 1600.0]


def test_a_fifo_or_a_device_is_refused_as_a_cycle(tmp_path):
    """Regression: the cycle cache read the file itself, so a FIFO blocked forever and
    /dev/zero was read until memory ran out; it reads as the library does."""
    import os

    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    for path in (str(fifo), "/dev/zero"):
        with pytest.raises(evdevs.CycleError, match=r"not a regular file"):
            bolt().run(cycle=path)
