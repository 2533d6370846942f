"""Long lines and whole trains on the travelling window (``make bench``, issue 13): measured, printed, compared with the goals.

Side by side in one run, on Case 1's track, car and AAR profile (fast solver, numba):

(a) the cost per step of a car on a travelling window ('auto') over a 1600- and a 10 000-sleeper
    line, against the same car on a 100-sleeper line modelled whole;
(b) an 8-car train (32 wheels) on the window against its floor, one back-substitution of the
    window's factored K_eff inside numba, and against eight times the single car per step;
(c) a 2 km line with the 8-car train at 25 m/s, dt = 6e-5 s, recorded to a spool and written to a
    results file, in a fresh process: its peak memory and the wall time per simulated second;
(d) the floating-slab preset's car on the window of a 2000-sleeper line at the auto margin of slab track
    (window.auto_margin, 52 m with absorbing ends) against the 80 m that free ends needed;
(e) the table of exp(i w d) under a train for one block of 512 steps (irregularity._phases, by groups of equally
    spaced offsets) against every exponential computed, for Case 1's 200 and the train preset's 1000 cosines.

Per-step costs are CPU time of the computing thread between the first and last progress calls
(``run.timed_run``), the best of a few repeats; (c) is wall time of one run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import railvib
from railvib import interaction, irregularity, kernels, newmark, numba_backend, presets, resultfile, window
from railvib import vehicle as vehicle_model
from railvib.config import Case
from run import CASE1, best, peak_memory_mb, timed_run, us, verdict

TRAVEL = 12.0
"""Distance the train runs in (a) and (b) [m]: two moves of the window (window.SHIFT sleepers each)."""

LINE_LENGTH = 2000.0
"""The long line of (c) [m]."""


def on_line(case: Case, sleepers: int, cars: int = 1, start: float | None = None, travel: float = TRAVEL, windowed: bool = True) -> Case:
    """Case 1 on a line of ``sleepers`` with a train of ``cars``, its leading wheel from ``start`` [m] for ``travel`` [m]."""
    first = case.simulation.start_position if start is None else start
    return case.replace({"sleeper.count": sleepers, "train.count": cars, "simulation.window": "auto" if windowed else "off",
                         "simulation.start_position": first, "simulation.end_position": first + travel})


def against_floor(case: Case, rounds: int = 3) -> dict:
    """Runs of ``case`` and its floor, one back-substitution of the first window's factored K_eff inside numba [s] (best
    of 5 x 2000), alternated for ``rounds`` so that each round's ratio sees the machine as it was then (on a shared VM
    the speed of both drifts by tens of per cent from minute to minute); the best run, the least floor, the rounds'
    ratios (sorted), their median and the window's DOFs and sleepers."""
    tr, vehicle, p, _, windows = interaction._structures(case)
    factor = numba_backend.SkylineCholesky.from_banded(newmark.BandedCholesky.of(newmark.effective_matrix(tr.K, tr.M, tr.C, p.scheme).tocsc()))
    b = np.random.default_rng(0).standard_normal(tr.ndof)
    kernels.repeated_solves(factor.arrays, b, 1)

    def floor() -> float:
        times = []
        for _ in range(5):
            t = time.thread_time()
            kernels.repeated_solves(factor.arrays, b, 2000)
            times.append((time.thread_time() - t) / 2000)
        return min(times)

    runs, floors = zip(*[(timed_run(case), floor()) for _ in range(rounds)])
    ratios = sorted(r["per_step"] / f for r, f in zip(runs, floors))
    return {**min(runs, key=lambda r: r["per_step"]), "floor": min(floors), "ratios": ratios, "ratio": float(np.median(ratios)),
            "ndof": tr.ndof, "sleepers": windows.n}


def long_line_case(length: float) -> Case:
    """The 8-car train over a line of ``length`` [m] at Case 1's speed and time step: from its last wheel 10 m past the
    line's start to its first 10 m before the end."""
    case = railvib.load_config(CASE1)
    sleepers = int(length / case.sleeper.spacing)
    train = vehicle_model.build(case.replace({"train.count": 8})).wheel_offset[-1]
    return on_line(case, sleepers, 8, start=train + 10.0, travel=sleepers * case.sleeper.spacing - train - 20.0 - case.sleeper.spacing).replace(
        {"title": f"8 cars over {length / 1000:g} km (benchmarks/window.py)"})


def child(length: float) -> None:
    """(c) in this fresh interpreter: run to a spool beside a results file, write it; print what it took as JSON."""
    case = long_line_case(length)
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "line.nc"
        with resultfile.spooling(out) as spool:
            start = time.perf_counter()
            ds = interaction.simulate(case, spool=spool)
            run = time.perf_counter() - start
            written = time.perf_counter()
            resultfile.write(ds, out)
            write = time.perf_counter() - written
            ds.close()
        size = out.stat().st_size
    steps = int(ds.attrs["steps"])
    print(json.dumps({"steps": steps, "simulated": steps * case.simulation.time_step, "run": run, "write": write, "file_mb": size / 1e6,
                      "peak_mb": peak_memory_mb(), "sleepers": case.sleeper.count, "window_sleepers": int(ds.attrs["window_sleepers"]),
                      "shifts": int(ds.attrs["window_shifts"]), "wheels": int(ds.sizes["wheel"])}))


def in_child(length: float) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", str(length)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def slab_margins() -> dict:
    """(d): per step of the floating-slab preset's car on the window at 80 m and at the auto margin (best of 2)."""
    slab = presets.load("floating-slab").replace({"sleeper.count": 2000})
    return {m: best(on_line(slab, 2000, start=400.0).replace({"simulation.window": m}), 2) for m in (80.0, "auto")}


def phase_tables() -> dict:
    """(e): CPU seconds of a 512-step block's exp(i w d) table, by groups and each computed (best of 20), per profile."""
    offsets = 25.0 * 6e-5 * np.arange(numba_backend.BLOCK_VALUES // 32)
    out = {}
    for name in ("case1", "train"):
        w = irregularity.rail_profile(presets.load(name)).combs[0].wavenumbers
        ways = {"grouped": lambda: irregularity._phases(offsets, w), "each": lambda: np.exp(1j * np.multiply.outer(offsets, w))}
        times = {way: [] for way in ways}
        for _ in range(20):
            for way, table in ways.items():
                t = time.thread_time()
                table()
                times[way].append(time.thread_time() - t)
        out[name] = {"cosines": w.size, **{way: min(t) for way, t in times.items()}}
    return out


def main(length: float) -> None:
    case1 = railvib.load_config(CASE1)
    print(f"railvib {railvib.__version__} long-line benchmark (issue 13), Case 1's car, track and profile, {os.cpu_count()} CPUs; "
          f"load average {os.getloadavg()[0]:.2f} (other users)")
    timed_run(on_line(case1, 100, travel=0.5, windowed=False))  # loads the kernels

    print(f"\n(a) A car running {TRAVEL:g} m, per step (best of 3)")
    whole = best(on_line(case1, 100, windowed=False))
    rows = {n: best(on_line(case1, n, start=0.4 * n * case1.sleeper.spacing)) for n in (1600, 10000)}
    print(f"    whole line, 100 sleepers:          {us(whole['per_step'])}")
    for n, r in rows.items():
        print(f"    window on {n:5d} sleepers:         {us(r['per_step'])}  ({r['per_step'] / whole['per_step']:.2f} x the whole 100-sleeper line)")

    print(f"\n(b) Trains running {TRAVEL:g} m on the window of a 3400-sleeper line, per step (best of 3, each run alternated with its floor)")
    car = best(on_line(case1, 3400, 1, start=400.0))
    trains = {}
    for cars in (8, 12):
        train_case = on_line(case1, 3400, cars, start=400.0)
        trains[cars] = train = against_floor(train_case)
        print(f"    {cars:2d} cars, {4 * cars} wheels: window of {train['sleepers']} sleepers, {train['ndof']} DOFs; per step {us(train['per_step'])} "
              f"({train['mean_iterations']:.2f} iterations/step, {train['column_solves'] / train['steps']:.2f} column solves/step), "
              f"per wheel {us(train['per_step'] / (4 * cars)).strip()}; floor (one back-substitution inside numba) {us(train['floor']).strip()}; "
              f"each run over the floor after it {', '.join(f'{r:.2f}' for r in train['ratios'])}: median {train['ratio']:.2f} floors")
    print(f"    one car on the same line {us(car['per_step'])}: per wheel {us(car['per_step'] / 4).strip()}; "
          f"one car on the 100-sleeper whole line: per wheel {us(whole['per_step'] / 4).strip()}")
    train = trains[8]

    print(f"\n(c) The 8-car train over a {length / 1000:g} km line at {case1.simulation.speed:g} m/s, dt = {case1.simulation.time_step:g} s, "
          "spooled and written (a fresh process)")
    line = in_child(length)
    per_second = line["run"] / line["simulated"]
    print(f"    {line['sleepers']} sleepers, window {line['window_sleepers']}, {line['shifts']} moves; {line['steps']} steps "
          f"({line['simulated']:.1f} s simulated) in {line['run']:.0f} s, writing {line['write']:.0f} s ({line['file_mb']:.0f} MB)")
    print(f"    {per_second:.2f} s of wall time per simulated second; peak memory {line['peak_mb']:.0f} MB")

    print(f"\n(d) The floating-slab preset's car running {TRAVEL:g} m on the window of a 2000-sleeper line (best of 2; the window is "
          "assembled again at every move)")
    margins = slab_margins()
    print(f"    80 m margin (free ends needed it):  {us(margins[80.0]['per_step'])}")
    auto = window.auto_margin(presets.load("floating-slab"))
    print(f"    auto, {auto:.0f} m (absorbing ends):   {us(margins['auto']['per_step'])}  "
          f"({margins['auto']['per_step'] / margins[80.0]['per_step']:.2f} x)")

    print(f"\n(e) The rail profile's exp(i w d) for a block of {numba_backend.BLOCK_VALUES // 32} steps under 32 wheels (best of 20, "
          "alternated)")
    for name, t in phase_tables().items():
        print(f"    {name:6s} {t['cosines']:5d} cosines: by groups {us(t['grouped'])}, each computed {us(t['each'])}  "
              f"({t['grouped'] / t['each']:.2f} x)")

    print(f"\n    load average now {os.getloadavg()[0]:.2f}")
    print("\nGoals")
    worst = max(r["per_step"] for r in rows.values()) / whole["per_step"]
    print(f"    window within 1.2x of a 100-sleeper whole line:  {worst:.2f}x            {verdict(worst <= 1.2)}")
    print(f"    8-car train within 2x of its floor:              {train['ratio']:.2f}x            "
          f"{verdict(train['ratio'] <= 2)} (the median of the rounds)")
    for cars, t in trains.items():
        ratio = t["per_step"] / cars / whole["per_step"]
        print(f"    {4 * cars} wheels at the single car's cost per wheel:     {ratio:.2f}x            {verdict(ratio <= 1.2)}")
    print(f"    {length / 1000:g} km, 8 cars under 1 GB:{' ' * (26 - len(f'{length / 1000:g}'))}{line['peak_mb']:.0f} MB           "
          f"{verdict(line['peak_mb'] < 1024)}")
    print(f"    faster than real time (the aim):                 {per_second:.2f} s per s       {verdict(per_second < 1)}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--length", type=float, default=LINE_LENGTH, help="length of the long line of (c) [m]")
    args = parser.parse_args()
    if args.child:
        child(args.child)
    else:
        main(args.length)
