"""The GIL is released while Rust simulates: other Python threads run meanwhile, and runs in
several threads give the results of one thread."""

import signal
import subprocess
import sys
import threading
import time

import evdevs


def test_other_threads_run_during_a_sweep():
    study = {"topology": "models/bev_bolt.ron", "cycles": ["udds"],
             "parameters": [{"path": "wheels.road_load.mass_kg",
                             "values": {"Linspace": {"start": 1400, "end": 2000, "count": 300}}}]}
    span = {}

    def work():
        span["in"] = time.perf_counter()
        span["table"] = evdevs.sweep(study, jobs=1)
        span["out"] = time.perf_counter()

    t = threading.Thread(target=work)
    ticks = 0
    t.start()
    inside = 0
    while t.is_alive():
        now = time.perf_counter()
        ticks += 1
        if "in" in span and now > span["in"] + 0.05 and "out" not in span:
            inside += 1
    t.join()
    assert len(span["table"]) == 300
    assert span["out"] - span["in"] > 0.2
    # Ticks counted while the sweep was inside Rust: none if it held the GIL throughout (the
    # main thread would only run before and after the call).
    assert inside > 1000, (inside, ticks)


def test_runs_in_threads_are_the_runs_of_one_thread():
    m = evdevs.Model.from_file("models/hev_prius.ron")
    one = m.run(cycle="udds").summary["fuel_l_per_100km"]
    out = []
    threads = [threading.Thread(target=lambda: out.append(m.run(cycle="udds").summary["fuel_l_per_100km"]))
               for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert out == [one] * 4


def interrupted(script, within_s):
    """Runs `script` (which prints `started` first) in a child Python, sends it SIGINT a second
    after it started, and checks that it stops within `within_s` with a KeyboardInterrupt,
    before printing `finished`."""
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "started"
        time.sleep(1.0)
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
        assert time.monotonic() - t0 < within_s
        assert p.returncode != 0 and "KeyboardInterrupt" in err, err
        assert "finished" not in out
    finally:
        p.kill()
        p.wait()


def test_ctrl_c_stops_a_sweep():
    """SIGINT during a long sweep raises KeyboardInterrupt within a chunk of points."""
    interrupted(
        "import evdevs, sys\n"
        "print('started', flush=True)\n"
        "evdevs.sweep({'topology': 'models/bev_bolt.ron', 'cycles': ['udds'], 'parameters': [\n"
        "  {'path': 'wheels.road_load.mass_kg', 'values': {'Linspace': {'start': 1400, 'end': 2000, 'count': 100000}}}]},\n"
        "  jobs=1)\n"
        "print('finished', flush=True)\n",
        within_s=20,
    )


def test_a_model_may_be_changed_while_it_runs_in_another_thread():
    """Regression: a run kept its borrow of the model while the GIL was released, so `set` in
    another thread failed with "Already borrowed"."""
    m = evdevs.Model.from_file("models/hev_prius.ron")
    base = m.run(cycle="udds", charge_sustaining=True).summary["fuel_l_per_100km"]
    out = []
    t = threading.Thread(target=lambda: out.append(m.run(cycle="udds", charge_sustaining=True)))
    t.start()
    for _ in range(50):
        m.set("wheels.road_load.mass_kg", 1700.0)
    t.join()
    # The run copied the model when it started.
    assert out[0].summary["fuel_l_per_100km"] in (base, m.run(cycle="udds", charge_sustaining=True).summary["fuel_l_per_100km"])


def test_ctrl_c_stops_a_long_run():
    """SIGINT during one long run (a long `until`) raises KeyboardInterrupt within a second."""
    interrupted(
        "import evdevs\n"
        "m = evdevs.Model.from_file('models/series_hybrid.ron')\n"
        "print('started', flush=True)\n"
        "m.run(cycle='udds', until=1.0e7, sample=1000.0)\n"
        "print('finished', flush=True)\n",
        within_s=10,
    )
