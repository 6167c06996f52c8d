"""The GIL is released while Rust simulates: other Python threads run meanwhile, and runs in
several threads give the results of one thread."""

import threading

import evdevs


def test_other_threads_run_during_a_sweep():
    study = {"topology": "models/bev_bolt.ron", "cycles": ["udds"],
             "parameters": [{"path": "wheels.road_load.mass_kg",
                             "values": {"Linspace": {"start": 1400, "end": 2000, "count": 40}}}]}
    done = []
    t = threading.Thread(target=lambda: done.append(evdevs.sweep(study, jobs=1)))
    ticks = 0
    t.start()
    while t.is_alive():
        ticks += 1
    t.join()
    assert len(done[0]) == 40
    # With the GIL held for the whole sweep (~0.1-1 s) this loop could not have run at all.
    assert ticks > 1000, ticks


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
