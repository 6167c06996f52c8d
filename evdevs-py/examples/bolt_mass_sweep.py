"""The Bolt's mass against its energy use, and one run beside FASTSim's.

    python evdevs-py/examples/bolt_mass_sweep.py [--out DIR] [--points N]

1. Sweeps the Bolt EV's test mass (models/bev_bolt.ron) over UDDS and HWFET on every core
   (`evdevs.sweep` with a study dict) and prints the table's main columns.
2. Plots Wh/km against the mass, one line per cycle, with matplotlib: DIR/bolt_mass_sweep.png.
3. Runs the Bolt once on UDDS and, when FASTSim 3.1.0 is installed (`pip install
   fastsim==3.1.0`), FASTSim's own Bolt ("2020 Chevrolet Bolt EV thrml") on the same cycle:
   prints both results side by side and plots both SOC traces: DIR/bolt_vs_fastsim.png.
"""

import argparse
import os
import time
from pathlib import Path

import numpy as np

import evdevs

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "models" / "bev_bolt.ron"


def sweep(points):
    study = {
        "topology": str(MODEL),
        "cycles": ["udds", "hwfet"],
        "parameters": [
            {"path": "wheels.road_load.mass_kg",
             "values": {"Linspace": {"start": 1500.0, "end": 2300.0, "count": points}}},
        ],
    }
    t0 = time.perf_counter()
    table = evdevs.sweep(study)
    print(f"swept {len(table)} runs in {time.perf_counter() - t0:.2f} s")
    df = table.to_pandas() if _has("pandas") else None
    if df is not None:
        cols = ["cycle", "wheels.road_load.mass_kg", "status", "battery_wh_per_km", "soc_final"]
        print(df[cols].to_string(index=False, max_rows=12))
    return table


def plot_sweep(table, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mass, wh, cycle = table["wheels.road_load.mass_kg"], table["battery_wh_per_km"], table["cycle"]
    fig, ax = plt.subplots(figsize=(6, 4))
    for c in dict.fromkeys(cycle):
        sel = cycle == c
        ax.plot(mass[sel], wh[sel], marker="o", ms=3, label=c.upper())
    _finish(fig, ax, out, "test mass [kg]", "battery DC energy [Wh/km]",
            "Chevrolet Bolt EV: energy use against mass (evdevs)")


def fastsim_bolt_udds():
    """FASTSim's Bolt on UDDS: (Wh/km, km, final SOC, time [s], SOC trace, ms per run)."""
    os.environ.pop("RUST_BACKTRACE", None)  # FASTSim runs ~10x slower with it set
    import fastsim

    v = fastsim.Vehicle.from_resource("2020 Chevrolet Bolt EV thrml.yaml")
    c = fastsim.Cycle.from_resource("udds.csv")
    t0 = time.perf_counter()
    sd = fastsim.SimDrive(v, c)
    sd.run()
    ms = (time.perf_counter() - t0) * 1e3
    d = sd.to_dict()["veh"]
    res = d["pt_type"]["BEV"]["res"]
    km = d["state"]["dist_meters"] / 1e3
    wh_per_km = res["state"]["energy_out_electrical_joules"] / 3600.0 / km
    soc = np.asarray(res["history"]["soc"])
    return wh_per_km, km, soc[-1], np.asarray(d["history"]["time_seconds"]), soc, ms


def compare(out):
    model = evdevs.Model.from_file(MODEL)
    t0 = time.perf_counter()
    r = model.run(cycle="udds")
    ms = (time.perf_counter() - t0) * 1e3
    s = r.summary
    if not _has("fastsim"):
        print(f"evdevs: {s['battery_wh_per_km']:.3f} Wh/km over {s['distance_km']:.3f} km "
              f"(FASTSim not installed: pip install fastsim==3.1.0 for the comparison)")
        return
    f_wh, f_km, f_soc, f_t, f_soc_trace, f_ms = fastsim_bolt_udds()
    rows = [
        ("battery DC energy [Wh/km]", s["battery_wh_per_km"], f_wh),
        ("distance [km]", s["distance_km"], f_km),
        ("final SOC [-]", s["soc_final"], f_soc),
        ("one run, build included [ms]", ms, f_ms),
    ]
    print(f"{'Bolt EV on UDDS':<30} {'evdevs':>12} {'FASTSim 3.1':>12} {'diff':>8}")
    for name, a, b in rows:
        print(f"{name:<30} {a:>12.4f} {b:>12.4f} {100 * (a / b - 1):>+7.2f}%")
    if not _has("matplotlib"):
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(r.series["time_s"], r.series["soc"], label="evdevs")
    ax.plot(f_t, f_soc_trace, "--", label="FASTSim 3.1.0")
    _finish(fig, ax, out, "time [s]", "SOC [-]", "Bolt EV on UDDS")


def _finish(fig, ax, out, xlabel, ylabel, title):
    """Labels, grid and legend, then the PNG."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


def _has(module):
    import importlib.util

    return importlib.util.find_spec(module) is not None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("."), help="directory of the PNGs (default: .)")
    ap.add_argument("--points", type=int, default=17, help="masses swept (default 17)")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    table = sweep(a.points)
    if _has("matplotlib"):
        plot_sweep(table, a.out / "bolt_mass_sweep.png")
    else:
        print("matplotlib not installed: pip install matplotlib for the plots")
    compare(a.out / "bolt_vs_fastsim.png")


if __name__ == "__main__":
    main()
