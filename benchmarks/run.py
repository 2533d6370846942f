"""Speed of the time integration on the Table 1 case (``make bench``): measured, printed, compared with the goals.

Everything is measured in this run, side by side on the same machine. Per-step costs
come from the progress callback of :func:`railvib.interaction.simulate` (time between
its first and last call), so they exclude the set-up and include the recording. They
are CPU time of the (single) computing thread, the best of a few repeats: the machine
is shared, and wall time counts the other users' slices too. Whole runs are wall time.
Runs that need a fresh interpreter (cold numba cache, memory) are subprocesses of
this script (``--child``).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np
import scipy.linalg as sla

import railvib
from railvib import contact, estimate, interaction, irregularity, kernels, newmark, numba_backend, track, vehicle
from railvib.config import Case

CASE1 = Path(__file__).resolve().parents[1] / "src" / "railvib" / "examples" / "case1.toml"
REPEATS = 3


def variant(case: Case, sleepers: int | None = None, **simulation) -> Case:
    """Case 1 with other [simulation] values (and another number of sleepers)."""
    sim = case.simulation.model_copy(update=simulation)
    update = {"simulation": sim}
    if sleepers is not None:
        update["sleeper"] = case.sleeper.model_copy(update={"count": sleepers})
    return case.model_copy(update=update)


def steps_case(case: Case, steps: int, **simulation) -> Case:
    """The case shortened (or lengthened) to ``steps`` time steps from its start position."""
    c = variant(case, **simulation)
    sim = c.simulation
    return variant(c, end_position=sim.start_position + steps * sim.speed * sim.time_step)


def variant_output(case: Case, every: int) -> Case:
    """The case recorded every ``every`` steps."""
    return case.model_copy(update={"output": case.output.model_copy(update={"every": every})})


def cosine_cost(case: Case) -> float:
    """CPU seconds per cosine of the rail profile per wheel per step of the irregularity tables (best of 3)."""
    ve = vehicle.build(case)
    steps = interaction.plan(case, track.assemble(case), ve).steps
    cosines = sum(c.coefficients.size for c in irregularity.rail_profile(case).combs)
    times = []
    for _ in range(3):
        t = time.thread_time()
        interaction.contact_irregularity(case, ve, steps)
        times.append(time.thread_time() - t)
    return min(times) / (cosines * ve.nwheels * (steps + 1))


def timed_run(case: Case) -> dict:
    """One simulate() call: wall time, seconds per step between the first and last progress calls, attributes."""
    marks: list[tuple[int, float, float]] = []
    start, cpu = time.perf_counter(), time.thread_time()
    ds = interaction.simulate(case, progress=lambda done, total: marks.append((done, time.thread_time(), time.perf_counter())))
    wall, cpu = time.perf_counter() - start, time.thread_time() - cpu
    (n0, c0, w0), (n1, c1, w1) = marks[0], marks[-1]
    per_step, per_step_wall = ((c1 - c0) / (n1 - n0), (w1 - w0) / (n1 - n0)) if n1 > n0 else (float("nan"), float("nan"))
    return {"wall": wall, "cpu": cpu, "per_step": per_step, "per_step_wall": per_step_wall, "steps": int(ds.attrs["steps"]), "mean_iterations": ds.attrs["mean_iterations"],
            "mean_inner_iterations": ds.attrs["mean_inner_iterations"], "column_solves": ds.attrs["column_solves"]}


def best(case: Case, repeats: int = REPEATS) -> dict:
    runs = [timed_run(case) for _ in range(repeats)]
    return {**min(runs, key=lambda r: r["per_step"]), "wall": min(r["wall"] for r in runs), "cpu": min(r["cpu"] for r in runs)}


def effective_matrix(case: Case, dt: float):
    tr = track.assemble(case)
    s = newmark.Scheme.named("average-acceleration", dt)
    return tr, newmark.effective_matrix(tr.K, tr.M, tr.C, s).tocsc()


@numba.njit
def _through_memory(first, start, values, dinv, short, padded, b, repeats):
    """kernels.repeated_solves with the sweeps as they were before they carried their last values in locals: each
    row's neighbours read back from x (the same products in the same order, so the same result), for (a)'s ratio."""
    width = padded.shape[1]
    x = b.copy()
    for _ in range(repeats):
        x[:] = b
        for i in range(x.shape[0]):
            s = x[i]
            if short[i]:
                for k in range(width):
                    s -= padded[i, k] * x[i - width + k]
            else:
                for j in range(first[i], i):
                    s -= values[start[i] - first[i] + j] * x[j]
            x[i] = s * dinv[i]
        for i in range(x.shape[0] - 1, -1, -1):
            y = x[i] * dinv[i]
            x[i] = y
            if short[i]:
                for k in range(width):
                    x[i - width + k] -= padded[i, k] * y
            else:
                for j in range(first[i], i):
                    x[j] -= values[start[i] - first[i] + j] * y
    return x


@numba.njit
def _columns(f, reach, dofs, repeats):
    """kernels._column of each of ``dofs``, ``repeats`` times, as the influence-column cache solves them."""
    g, window = np.zeros(f.first.shape[0]), np.zeros(2, dtype=np.int64)
    for _ in range(repeats):
        for d in dofs:
            kernels._column(f, reach, d, g, window)
    return g


def floors(case: Case) -> dict:
    """One back-substitution of the factored track: SciPy banded, skyline from Python, skyline inside numba, and inside
    numba over every row's envelope (the short rows not at their padded width), the sweeps through memory (before the
    locals), and an influence column both ways."""
    _, A = effective_matrix(case, case.simulation.time_step)
    banded = newmark.BandedCholesky.of(A)
    skyline = numba_backend.SkylineCholesky.from_banded(banded)
    b = np.random.default_rng(0).standard_normal(A.shape[0])
    envelope = replace(skyline, short=np.zeros(A.shape[0], dtype=bool))
    kernels.repeated_solves(skyline.arrays, b, 1)
    skyline.solve(b)
    assert _through_memory(*skyline.arrays, b, 1).tobytes() == kernels.repeated_solves(skyline.arrays, b, 1).tobytes()
    reach, dofs = int(np.max(np.arange(A.shape[0]) - skyline.first)), np.arange(A.shape[0] // 4, 3 * A.shape[0] // 4, 7)
    for d in dofs[::16]:  # the two ways give the same column and window
        columns = [(np.zeros(A.shape[0]), np.zeros(2, dtype=np.int64)) for _ in range(2)]
        for f, (g, window) in zip((skyline, envelope), columns):
            kernels._column(f.arrays, reach, int(d), g, window)
        assert all(a.tobytes() == b.tobytes() for a, b in zip(*columns))

    def per_call(f, calls):
        times = []
        for _ in range(5):
            t = time.thread_time()
            f(calls)
            times.append((time.thread_time() - t) / calls)
        return min(times)

    def scipy_solves(k):
        for _ in range(k):
            sla.cho_solve_banded((banded.factor, True), b, check_finite=False)

    def python_skyline(k):
        for _ in range(k):
            skyline.solve(b)

    return {
        "ndof": A.shape[0], "band_entries": banded.factor.size, "skyline_entries": len(skyline.values) + A.shape[0],
        "scipy": per_call(scipy_solves, 2000),
        "skyline_python": per_call(python_skyline, 2000),
        "skyline": per_call(lambda k: kernels.repeated_solves(skyline.arrays, b, k), 5000),
        "skyline_envelope": per_call(lambda k: kernels.repeated_solves(envelope.arrays, b, k), 5000),
        "skyline_memory": per_call(lambda k: _through_memory(*skyline.arrays, b, k), 5000),
        "column": per_call(lambda k: _columns(skyline.arrays, reach, dofs, k), 20) / len(dofs),
        "column_envelope": per_call(lambda k: _columns(envelope.arrays, reach, dofs, k), 20) / len(dofs),
        "short_rows": float(skyline.short.mean()),
    }


def fixed_point_radius(case: Case, dt: float) -> tuple[float, float]:
    """Spectral radius of the paper's fixed point linearised at the static state: with C_h, and with C_h = 0.

    One iteration maps a change dR of the forces on the frozen track to the change of the
    forces after the vehicle Newton: (I + K_e H_w) dR' = -(K_e G_r + C_h V G_s) dR with
    K_e = dR/d delta + a1 dR/d delta_dot, H_w the wheels' compliance in the vehicle's
    K_eff, G_r and G_s the rail's displacement and slope compliances under the wheels.
    It diverges when the radius exceeds 1.
    """
    tr, A = effective_matrix(case, dt)
    ve = vehicle.build(case)
    s = newmark.Scheme.named("average-acceleration", dt)
    factor = numba_backend.SkylineCholesky.from_banded(newmark.BandedCholesky.of(A))
    dofs, N, dN = tr.rail_shapes(case.simulation.start_position - ve.wheel_offset)
    columns = np.stack([factor.solve(np.eye(1, tr.ndof, d)[0]) for d in dofs.ravel()], axis=1)
    inverse = columns[dofs.ravel()].reshape(*dofs.shape, *dofs.shape)
    Gr, Gs = (np.einsum("ja,jakb,kb->jk", shape, inverse, N) for shape in (N, dN))
    Hw = np.linalg.inv(ve.K + s.a0 * ve.M + s.a1 * ve.C)[np.ix_(ve.wheel_dof, ve.wheel_dof)]
    delta = contact.static_compression(ve.static_load, case.contact.hertz_coefficient)

    def radius(damping):
        _, hd, hv = contact.hertz(delta, np.zeros_like(delta), case.contact.hertz_coefficient, damping)
        Ke, Cv = np.diag(hd + s.a1 * hv), np.diag(hv) * case.simulation.speed
        J = np.linalg.solve(np.eye(len(delta)) + Ke @ Hw, -(Ke @ Gr + Cv @ Gs))
        return float(np.max(np.abs(np.linalg.eigvals(J))))

    return radius(case.contact.damping), radius(0.0)


def peak_memory_mb() -> float:
    """Peak resident memory of this process image [MB].

    /proc's VmHWM, not ru_maxrss: Linux carries ru_maxrss over fork and exec, so a child
    of this (large) benchmark would report at least the parent's size.
    """
    try:
        status = Path("/proc/self/status").read_text()
        return next(int(line.split()[1]) for line in status.splitlines() if line.startswith("VmHWM:")) / 1024
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def child(job: dict) -> None:
    """Run one measurement in this fresh interpreter and print it as JSON."""
    started = time.perf_counter()
    baseline = peak_memory_mb()
    case = railvib.load_config(CASE1)
    if job.get("sleepers"):
        case = steps_case(case, job["steps"], **job.get("simulation", {}))
        case = variant(case, sleepers=job["sleepers"])
        case = case.model_copy(update={"output": case.output.model_copy(update={"every": job.get("every", 1)})})
    result = timed_run(case)
    result["since_start"] = time.perf_counter() - started
    if job.get("repeats", 1) > 1:
        result["per_step"] = min(result["per_step"], best(case, job["repeats"] - 1)["per_step"])
    result["ndof"] = track.assemble(case).ndof if job.get("sleepers") else None
    result["max_rss_mb"] = peak_memory_mb()
    result["imports_rss_mb"] = baseline
    print(json.dumps(result))


def in_child(job: dict, env: dict | None = None) -> dict:
    start = time.perf_counter()
    out = subprocess.run([sys.executable, __file__, "--child", json.dumps(job)], capture_output=True, text=True, check=True,
                         env={**os.environ, **(env or {})})
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["process"] = time.perf_counter() - start
    return result


CLI_RUN = ["run", "--example", "case1"]
"""The command of the goal: the Table 1 preset as a user runs it."""


def cli_process(repeats: int = 5) -> dict:
    """``railvib run --example case1`` as whole processes, numba's and Python's bytecode caches warm: wall times [s],
    and from the last run's report line the seconds of simulate() and of writing the file; an import-only process beside.

    A first run fills both caches, as any second invocation has them: the bytecode cache with
    PYTHONDONTWRITEBYTECODE unset for it (set here, it would leave railvib's own modules to be
    compiled in every process, 0.15 s).
    """
    import re
    import statistics

    def wall(argv: list[str], env: dict | None = None) -> tuple[float, str]:
        start = time.perf_counter()
        done = subprocess.run([sys.executable, *argv], capture_output=True, text=True, check=True, env=env)
        return time.perf_counter() - start, done.stdout

    with tempfile.TemporaryDirectory() as folder:
        argv = ["-m", "railvib", *CLI_RUN, "--out", str(Path(folder) / "case1.nc")]
        wall(argv, env={k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"})
        runs = [wall(argv) for _ in range(repeats)]
    imports = [wall(["-c", "import railvib.cli"])[0] for _ in range(repeats)]
    found = re.search(r"steps of \S+ s in ([\d.]+) s .*\(([\d.]+) MB in ([\d.]+) s\)", runs[-1][1])
    times = [t for t, _ in runs]
    return {"median": statistics.median(times), "min": min(times), "max": max(times), "imports": statistics.median(imports),
            "simulate": float(found[1]) if found else float("nan"), "write": float(found[3]) if found else float("nan"), "repeats": repeats}


def us(seconds: float) -> str:
    return f"{seconds * 1e6:8.1f} us"


def verdict(ok: bool) -> str:
    return "MET" if ok else "NOT MET"


def main() -> None:
    case1 = railvib.load_config(CASE1)
    dt = case1.simulation.time_step
    small_dt = 5e-6
    print(f"railvib {railvib.__version__} speed benchmark, Table 1 case ({CASE1.name}), "
          f"{os.cpu_count()} CPUs, best of {REPEATS} unless said; load average {os.getloadavg()[0]:.2f} (other users)")

    print("\n(a) Floor: one back-substitution of the factored track K_eff (same process)")
    f = floors(case1)
    print(f"    {f['ndof']} DOFs; banded factor {f['band_entries']} entries, skyline (row envelope) {f['skyline_entries']}")
    print(f"    scipy cho_solve_banded        {us(f['scipy'])} per solve (from Python)")
    print(f"    skyline, numba, from Python   {us(f['skyline_python'])} per solve (call overhead included)")
    print(f"    skyline, numba, inside numba  {us(f['skyline'])} per solve  <- the floor")
    print(f"    the same over every row's envelope {us(f['skyline_envelope'])} per solve: the {100 * f['short_rows']:.0f} % short rows "
          f"at their padded width take {f['skyline'] / f['skyline_envelope']:.2f} of its time")
    print(f"    the sweeps through memory     {us(f['skyline_memory'])} per solve: carried in locals, a row's neighbours take "
          f"{f['skyline'] / f['skyline_memory']:.2f} of its time (the same result, to the bit)")
    print(f"    an influence column K_eff^-1 e_d {us(f['column'])} (kernels._column, the padded rows in locals); over every row's "
          f"envelope {us(f['column_envelope'])}: {f['column'] / f['column_envelope']:.2f} of its time (the same column, to the bit)")
    floor = f["skyline"]

    print(f"\n(b) Cost per step on the Table 1 mesh (dt = {dt:g} s, average acceleration after the switch)")
    timed_run(steps_case(case1, 200))  # loads (or compiles) the kernels
    rows = {
        "fast, numba (whole run)": best(case1),
        "fast, numpy": best(steps_case(case1, 800, backend="numpy")),
        "paper aitken, numba (skyline solves)": best(steps_case(case1, 300, solver="paper", relaxation="aitken")),
        "paper aitken, numpy": best(steps_case(case1, 300, solver="paper", relaxation="aitken", backend="numpy"), 2),
    }
    try:
        interaction.simulate(steps_case(case1, 5, solver="paper", relaxation="none"))
        plain = "converged (unexpected)"
    except newmark.SolverError as err:
        plain = str(err)
    _report(rows, dt, floor)
    radius, undamped = fixed_point_radius(case1, dt)
    print(f"    paper, plain fixed point (relaxation 'none'): {plain}")
    print(f"      linearised fixed point: spectral radius {radius:.2f} (> 1 diverges); with C_h = 0 it would be {undamped:.2f}:")
    print("      the contact damper (a1 C_h and C_h V N', ~10x the Hertz stiffness at this dt) makes it diverge")

    fast, paper = rows["fast, numba (whole run)"], rows["paper aitken, numba (skyline solves)"]
    ratio_floor = fast["per_step"] / floor
    ratio_paper = paper["per_step"] / fast["per_step"]
    bound = paper["mean_iterations"] * floor / fast["per_step"]
    print(f"    fast / floor (skyline) = {ratio_floor:.2f}   fast / floor (scipy) = {fast['per_step'] / f['scipy']:.2f}")
    print(f"    paper / fast = {ratio_paper:.1f} (same skyline factor); paper's own floor, {paper['mean_iterations']:.2f} "
          f"back-substitutions per step, / fast = {bound:.1f}")
    print(f"    fast numba / fast numpy = 1 / {rows['fast, numpy']['per_step'] / fast['per_step']:.1f}")

    steps_small = 3 * (numba_backend.BLOCK_VALUES // 4)
    small = {
        "fast, numba": best(steps_case(case1, steps_small, time_step=small_dt), 2),
        "paper plain, numba (skyline solves)": best(steps_case(case1, 300, time_step=small_dt, solver="paper", relaxation="none"), 2),
        "paper aitken, numba (skyline solves)": best(steps_case(case1, 300, time_step=small_dt, solver="paper", relaxation="aitken"), 2),
    }
    radius_small, _ = fixed_point_radius(case1, small_dt)
    print(f"\n    at dt = {small_dt:g} s, where the plain fixed point converges (spectral radius {radius_small:.2f}):")
    _report(small, small_dt, floor)
    for name in ("paper plain, numba (skyline solves)", "paper aitken, numba (skyline solves)"):
        print(f"    {name} / fast = {small[name]['per_step'] / small['fast, numba']['per_step']:.1f}")

    print("\n(c) The whole Table 1 run: the car from 21 m to 62 m at 90 km/h, dt = 6e-5 s "
          f"({fast['steps']} steps, simulate() from the case to the Dataset)")
    print(f"    in this process, numba compile excluded (kernels already loaded): {fast['wall']:.2f} s wall, {fast['cpu']:.2f} s CPU "
          f"(best of {REPEATS})")
    cached = in_child({})
    print(f"    fresh interpreter, kernels loaded from numba's cache:           {cached['since_start']:.2f} s "
          f"(simulate() {cached['wall']:.2f} s; whole process with imports {cached['process']:.2f} s)")
    with tempfile.TemporaryDirectory() as cache_dir:
        cold = in_child({}, env={"NUMBA_CACHE_DIR": cache_dir})
    print(f"    fresh interpreter, empty numba cache (compile included):      {cold['since_start']:.2f} s "
          f"(whole process {cold['process']:.2f} s)")
    cli = cli_process()
    print(f"    'railvib {' '.join(CLI_RUN)}', whole process, caches warm:       {cli['median']:.2f} s median of {cli['repeats']} "
          f"({cli['min']:.2f}-{cli['max']:.2f}); of the last: simulate() {cli['simulate']:.2f} s, writing the file {cli['write']:.2f} s; "
          f"a process that only imports railvib.cli {cli['imports']:.2f} s")

    print("\n(d) Cost per step against the length of the track, modelled whole (fast, numba; output.every = 10; a fresh process "
          "each; window 'off': 1600 sleepers would run on the travelling window by default, benchmarks/window.py)")
    scale = {}
    for n in (100, 400, 1600):
        scale[n] = in_child({"sleepers": n, "steps": 2 * (numba_backend.BLOCK_VALUES // 4) + 1, "every": 10, "repeats": 3,
                             "simulation": {"window": "off"}})
        r = scale[n]
        print(f"    {n:5d} sleepers, {r['ndof']:6d} DOFs: {us(r['per_step'])} per step, {r['per_step'] / r['ndof'] * 1e9:6.2f} ns per DOF, "
              f"peak memory {r['max_rss_mb']:6.0f} MB ({r['imports_rss_mb']:.0f} MB after the imports)")
    growth = (scale[1600]["per_step"] / scale[100]["per_step"]) / (scale[1600]["ndof"] / scale[100]["ndof"])
    exponent = np.polyfit(np.log([r["ndof"] for r in scale.values()]), np.log([r["per_step"] for r in scale.values()]), 1)[0]
    print(f"    cost ~ DOFs^{exponent:.2f} (least squares over the three)")

    print("\n(e) Every track form at the cost per DOF of the paper's ballasted track (same car, same dt; best of 3)")
    forms = track_forms()
    reference = forms["case1"]
    for name, r in forms.items():
        ratios = "  ".join(f"{k} {r[k] / r['ndof'] / (reference[k] / reference['ndof']):.2f}" for k in ("fast numba", "fast numpy", "paper numba"))
        print(f"    {name:14s} {r['ndof']:5d} DOFs, half band {r['band']:3d}: fast numba {us(r['fast numba'])}, fast numpy {us(r['fast numpy'])}, "
              f"paper numba {us(r['paper numba'])} per step; per DOF against case1: {ratios}")

    print("\n(f) Recording every step or every 10th (fast, numba, Table 1): the solver hands every step to the sink, which")
    print("    keeps each interval's end and extremes (results.Decimation)")
    tenth = best(variant_output(case1, 10))
    print(f"    every = 1  {us(fast['per_step'])} per step, simulate() {fast['wall']:.2f} s wall")
    print(f"    every = 10 {us(tenth['per_step'])} per step, simulate() {tenth['wall']:.2f} s wall "
          f"({tenth['per_step'] / fast['per_step']:.2f} x every = 1)")

    print("\n(g) The estimate's constants (estimate.COST_PER_DOF_STEP, COST_PER_COSINE) against this run")
    ndof, guess = f["ndof"], interaction.estimate_case(case1)
    for (solver, backend), row in (("fast", "numba"), "fast, numba (whole run)"), (("fast", "numpy"), "fast, numpy"), \
            (("paper", "numba"), "paper aitken, numba (skyline solves)"), (("paper", "numpy"), "paper aitken, numpy"):
        per_dof, per_wheel = estimate.COST_PER_DOF_STEP[(solver, backend)], estimate.COST_PER_WHEEL_STEP.get((solver, backend), 0.0)
        print(f"    {solver:5s} {backend:5s}: measured {rows[row]['per_step'] * 1e6:7.1f} us per step, the constants give "
              f"{(per_dof * ndof + per_wheel * guess.wheels) * 1e6:7.1f} ({per_dof * 1e9:.1f} ns per DOF, {per_wheel * 1e6:.1f} us per wheel)")
    print(f"    rail profile under the wheels: measured {cosine_cost(case1) * 1e9:.2f} ns per cosine, constant {estimate.COST_PER_COSINE * 1e9:.2f}")
    print(f"    Table 1 estimated {guess.seconds:.2f} s; simulate() took {fast['wall']:.2f} s in this process, "
          f"{cached['since_start']:.2f} s in a fresh one")

    print(f"\n    load average now {os.getloadavg()[0]:.2f}")
    print("\nGoals")
    print(f"    fast within 2x of the floor:          {ratio_floor:.2f}x                    {verdict(ratio_floor <= 2)}")
    print(f"    fast at least 3x faster than paper:   {ratio_paper:.1f}x (paper's floor {bound:.1f}x)  {verdict(ratio_paper >= 3 and bound >= 3)}")
    print(f"    whole Table 1 run under 3 s:          {fast['wall']:.2f} s (fresh, cached {cached['since_start']:.2f} s)  "
          f"{verdict(fast['wall'] < 3 and cached['since_start'] < 3)}")
    print(f"    whole Table 1 CLI run under 3 s:      {cli['median']:.2f} s median of {cli['repeats']} ('railvib {' '.join(CLI_RUN)}' process)  "
          f"{verdict(cli['median'] < 3)}")
    print(f"    cost per step at most linear:         per DOF x{growth:.2f} from 100 to 1600 sleepers, exponent {exponent:.2f}  "
          f"{verdict(growth <= 1.1)} (10 % allowed for timing noise)")
    print(f"    1600 sleepers under 2 GB:             {scale[1600]['max_rss_mb']:.0f} MB                 "
          f"{verdict(scale[1600]['max_rss_mb'] < 2048)}")


def track_forms() -> dict:
    """Per-step cost of each track form's preset: fast (numba, numpy) and paper (numba), with its DOFs and half bandwidth."""
    from railvib import presets

    found = {}
    for name in ("case1", "usp", "slab", "floating-slab"):
        case = presets.load(name)
        model = track.assemble(case)
        found[name] = {
            "ndof": model.ndof, "band": track.bandwidth(model.K),
            "fast numba": best(steps_case(case, 2 * (numba_backend.BLOCK_VALUES // 4) + 1))["per_step"],
            "fast numpy": best(steps_case(case, 300, backend="numpy"))["per_step"],
            "paper numba": best(steps_case(case, 150, solver="paper", relaxation="aitken"))["per_step"],
        }
    return found


def _report(rows: dict, dt: float, floor: float) -> None:
    for name, r in rows.items():
        its = f", {r['mean_iterations']:.2f} iterations/step" if r["mean_iterations"] else ""
        inner = f" ({r['mean_inner_iterations']:.1f} vehicle Newton)" if r["mean_inner_iterations"] else ""
        print(f"    {name:38s} {us(r['per_step'])} per step (wall {us(r['per_step_wall']).strip()})  {r['per_step'] / dt:7.2f} s per simulated s  "
              f"{r['per_step'] / floor:5.1f} floors{its}{inner}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(json.loads(args.child))
    else:
        main()
