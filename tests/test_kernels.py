"""The compiled backend against the NumPy/SciPy reference: same factor, same solution, same failures."""

import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from _cases import case, moving_forces_on_sleepers, short_case1

from railvib import interaction, kernels, newmark, numba_backend, results, solvers, track, vehicle
from railvib.outputs import Observation, Observed

# omega_max comes from a Lanczos run with a random start vector; config_toml names the backend; the date is the clock's.
_RUN_DEPENDENT = {"config_toml", "omega_max", "linear_acceleration_critical_step", "column_solves", "date_created", "history"}


def rough_car(**simulation) -> dict:
    """Table 1's car and track (ballast blocks, lumped mass) on a rough rail, every other step recorded."""
    d = short_case1(**{"end_position": 19.08, **simulation})
    d["irregularity"] = {"model": "aar", "grade": 1, "functions": 50, "omega_lower": 12.0, "omega_upper": 1560.0, "seed": 5}
    d["output"] = {"every": 2, "points": [19.2]}
    return d


def recording(c, tr, ve, steps: int) -> results.Recording:
    """An in-memory sink for ``steps`` steps of every output of the case."""
    return results.Recording(Observation.of(Observed(tr, ve, interaction.observation_points(c))), steps + 1)


def both(d: dict):
    return [interaction.simulate(case(d, simulation={"backend": b})) for b in ("numba", "numpy")]


# the pitch angles were stored with the vertical displacements (one variable) before they had their own: compared on that scale
_SCALE_OF = {"vehicle_pitch": "vehicle_displacement", "vehicle_pitch_acceleration": "vehicle_acceleration"}


def assert_same_results(fast, reference, rtol=1e-9):
    assert set(fast.data_vars) == set(reference.data_vars) and set(fast.coords) == set(reference.coords)
    for name, ref in reference.data_vars.items():
        assert fast[name].dims == ref.dims and fast[name].attrs == ref.attrs
        base = name.removesuffix("_max").removesuffix("_min")  # a decimated run's extremes: on the scale of their history
        scale = max(float(np.abs(ref.values).max(initial=0.0)), float(np.abs(reference[_SCALE_OF.get(base, base)].values).max(initial=0.0)))
        np.testing.assert_allclose(fast[name].values, ref.values, rtol=0, atol=rtol * scale, err_msg=name)
    for name, ref in reference.coords.items():
        np.testing.assert_array_equal(fast[name].values, ref.values)
    assert fast.attrs.keys() == reference.attrs.keys()
    assert {k: v for k, v in fast.attrs.items() if k not in _RUN_DEPENDENT} == {
        k: v for k, v in reference.attrs.items() if k not in _RUN_DEPENDENT}


@pytest.mark.parametrize("make", [rough_car, moving_forces_on_sleepers], ids=["car-on-ballast-blocks", "moving-forces-no-blocks"])
def test_numba_backend_reproduces_the_numpy_fast_solver(make):
    """The compiled whole-run kernel solves the same implicit steps: every recorded quantity agrees to 1e-9."""
    fast, reference = both(make())
    assert_same_results(fast, reference)
    assert fast.attrs["column_solves"] <= reference.attrs["column_solves"]


def test_moving_forces_closing_a_hanging_sleepers_gap_are_the_same_in_both_backends():
    """Prescribed forces: only the support contact is solved (a sleeper hanging 0.3 mm over a ballast spring on the
    ground, no block); its gap closes as the first force nears, and every recorded quantity agrees to 1e-9."""
    fast, reference = (interaction.simulate(case(moving_forces_on_sleepers(), zone=[{"first_sleeper": 11, "last_sleeper": 11, "gap": 3e-4}],
                                                 simulation={"backend": b})) for b in ("numba", "numpy"))
    force = reference.support_force.values[:, 0]
    assert force[0] == 0.0 and force.max() > 1e4
    assert reference.attrs["max_iterations"] > 1
    assert_same_results(fast, reference)


def test_a_wheel_flying_off_a_drop_and_landing_is_the_same_in_both_backends():
    """Over a 2 mm drop the leading wheel loses contact and lands again (the semi-smooth Newton's hard case): same forces."""
    c = case(short_case1(time_step=5e-5))
    tr, ve = track.assemble(c), vehicle.build(c)
    V, dt, x0 = c.simulation.speed, c.simulation.time_step, c.simulation.start_position

    def drop(steps):
        s = np.clip((x0 + V * steps[:, None] * dt - ve.wheel_offset - 19.3) / 0.05, 0.0, 1.0)
        return -2e-3 * s**2 * (3 - 2 * s), -2e-3 * 6 * s * (1 - s) * V / 0.05

    problem = newmark.Coupled(tr, ve, c.contact.hertz_coefficient, c.contact.damping, V, x0, drop)
    scheme, steps = newmark.Scheme.named("average-acceleration", dt), 900
    reference = solvers.integrator(problem, scheme, newmark.static_state(problem))
    forces = [reference.state.R.copy()]
    for _ in range(steps):
        reference.step()
        forces.append(reference.state.R.copy())
    solver = solvers.integrator(problem, scheme, newmark.static_state(problem), backend="numba")
    recorder = recording(c, tr, ve, steps)
    solver.record(recorder)
    solver.run(steps, 1, recorder)
    lead = recorder.history("contact_force")[:, 0]
    assert np.sum(lead == 0.0) > 5 and lead.max() > lead[0]  # airborne, then the landing impact
    np.testing.assert_allclose(recorder.history("contact_force"), np.array(forces), rtol=0, atol=1e-9 * lead[0])
    assert solver.stats.iterations == reference.stats.iterations


def test_paper_solver_on_the_skyline_factor_is_the_same_scheme():
    """The paper's scheme with its track solves on the skyline factor: same iterations, same forces."""
    fast, reference = both(rough_car(solver="paper", relaxation="aitken", end_position=19.03))
    assert_same_results(fast, reference, rtol=1e-8)
    assert fast.attrs["mean_iterations"] == reference.attrs["mean_iterations"] > 1


@pytest.mark.parametrize("make", [rough_car, moving_forces_on_sleepers])
def test_skyline_solve_equals_the_banded_solve(make):
    """Row-envelope storage of the banded Cholesky factor: same K_eff^-1 b to rounding, on fewer than half the entries."""
    c = case(make())
    tr = track.assemble(c)
    s = newmark.Scheme.named("average-acceleration", c.simulation.time_step)
    A = newmark.effective_matrix(tr.K, tr.M, tr.C, s).tocsc()
    banded = newmark.BandedCholesky.of(A)
    skyline = numba_backend.SkylineCholesky.from_banded(banded)
    b = np.random.default_rng(0).standard_normal((3, tr.ndof))
    unpadded = replace(skyline, short=np.zeros(tr.ndof, dtype=bool))
    for rhs in (*b, np.eye(tr.ndof)[tr.ndof // 2]):
        x = skyline.solve(rhs)
        np.testing.assert_allclose(x, banded.solve(rhs), rtol=0, atol=1e-12 * np.abs(x).max())
        np.testing.assert_allclose(A @ x, rhs, rtol=0, atol=1e-9 * np.abs(rhs).max())
        np.testing.assert_array_equal(x, unpadded.solve(rhs))
    assert len(skyline.values) < 0.5 * banded.factor.size
    assert skyline.short.mean() > 0.8  # most rows reach back one rail node: the padded sweep is the common one


def _random_envelope(rng, n, reach, coupling=1.0):
    """An SPD K whose rows reach back 0 to ``reach`` columns at random (off-diagonal entries up to ``coupling`` / (reach + 1)
    of a diagonal of reach + 2), its banded factor and that factor's skyline."""
    K = np.eye(n) * (reach + 2.0)
    for i in range(n):
        lo = max(0, i - int(rng.integers(0, reach + 1)))
        K[i, lo:i] = K[lo:i, i] = coupling * rng.uniform(-1.0, 1.0, i - lo) / (reach + 1)
    banded = newmark.BandedCholesky.of(sp.csc_matrix(K))
    return K, banded, numba_backend.SkylineCholesky.from_banded(banded)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40), reach=st.integers(0, 12))
def test_short_rows_padded_to_a_fixed_width_give_the_envelope_solve_bit_for_bit(seed, n, reach):
    """A factor whose rows reach back 0 to ``reach`` columns, at random (some shorter than PADDED, some longer, the
    first rows too short to pad): the sweeps with the short rows at their padded width solve K x = b as the sweeps
    over each row's envelope, to the last bit, and the padding holds L's entries where they are and zeros in front."""
    rng = np.random.default_rng(seed)
    K, banded, skyline = _random_envelope(rng, n, reach)
    ab, width = banded.factor, kernels.PADDED  # LAPACK's lower band: ab[i - j, j] = L[i, j]
    # numba does not check bounds: a short row before PADDED would read and write below b[0] unseen
    assert not skyline.short[:width].any() and np.all((np.arange(n) - skyline.first)[skyline.short] <= width)
    for i in np.flatnonzero(skyline.short):
        j = np.arange(i - width, i)
        np.testing.assert_array_equal(skyline.padded[i], np.where(j >= skyline.first[i], ab[np.minimum(i - j, ab.shape[0] - 1), j], 0.0))
    b = rng.standard_normal(n)
    x = skyline.solve(b)
    np.testing.assert_array_equal(x, replace(skyline, short=np.zeros(n, dtype=bool)).solve(b))
    np.testing.assert_allclose(K @ x, b, rtol=0, atol=1e-10 * max(1.0, np.abs(b).max()))


def _envelope_column(f, reach, d, g, window):
    """kernels._column as it was, in Python: every row over its envelope through memory, the same stops (the reference)."""
    first, start, values, dinv = f.first, f.start, f.values, f.inverse_diagonal
    g[window[0]:window[1]] = 0.0
    g[d] = 1.0
    peak, quiet, hi = 0.0, 0, len(g)
    for i in range(d, len(g)):
        s = g[i]
        for j in range(max(first[i], d), i):
            s -= values[start[i] - first[i] + j] * g[j]
        g[i] = s = s * dinv[i]
        peak = max(peak, abs(s))
        quiet = quiet + 1 if abs(s) <= kernels.NEGLIGIBLE * peak else 0
        if quiet > reach:
            hi = i + 1
            break
    peak, quiet, lo = 0.0, 0, 0
    for i in range(hi - 1, -1, -1):
        g[i] = x = g[i] * dinv[i]
        for j in range(first[i], i):
            g[j] -= values[start[i] - first[i] + j] * x
        peak = max(peak, abs(x))
        quiet = quiet + 1 if i < d and abs(x) <= kernels.NEGLIGIBLE * peak else 0
        if quiet > reach:
            lo = max(i - reach, 0)
            g[lo:i] = 0.0
            break
    window[:] = lo, hi


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 60), reach=st.integers(0, 12), coupling=st.floats(-6.0, 0.0))
def test_an_influence_column_with_short_rows_padded_is_the_envelope_column_bit_for_bit(seed, n, reach, coupling):
    """_column's sweeps (short rows padded, their last values in locals, both stops) give the column and window of the
    sweeps over every row's envelope through memory, to the last bit, from any DOF, one column after another in the
    same arrays; the column solves K g = e_d where it is kept (weak couplings, 10^coupling, make the tails negligible
    early, so that both stops and the zeroing of the rows left unsolved are exercised)."""
    rng = np.random.default_rng(seed)
    K, _, skyline = _random_envelope(rng, n, reach, 10.0**coupling)
    width = int(np.max(np.arange(n) - skyline.first))
    g, h = np.zeros(n), np.zeros(n)
    window, window_envelope = np.zeros(2, dtype=np.int64), np.zeros(2, dtype=np.int64)
    for d in (*rng.integers(0, n, 4), 0, n - 1):
        kernels._column(skyline.arrays, width, int(d), g, window)
        _envelope_column(skyline, width, int(d), h, window_envelope)
        assert g.tobytes() == h.tobytes() and np.array_equal(window, window_envelope)
        assert not np.any(g[: window[0]]) and not np.any(g[window[1]:])
        np.testing.assert_allclose(K @ g, np.eye(1, n, int(d))[0], rtol=0, atol=1e-12 * np.abs(K).max() * np.abs(g).max())


def test_influence_columns_on_their_windows_are_the_whole_columns():
    """K_eff^-1 decays fast along the track: kept only where it is not negligible, a column still equals the whole one."""
    c = case(rough_car())
    tr = track.assemble(c)
    s = newmark.Scheme.named("average-acceleration", c.simulation.time_step)
    skyline = numba_backend.SkylineCholesky.of(newmark.effective_matrix(tr.K, tr.M, tr.C, s).tocsc())
    n, d = tr.ndof, tr.w_dof[len(tr.w_dof) // 2]
    reach = int(np.max(np.arange(n) - skyline.first))
    g, window = np.zeros(n), np.zeros(2, dtype=np.int64)
    for dof in (d, d + 1, d):  # reusing the arrays, as the cache does
        kernels._column(skyline.arrays, reach, dof, g, window)
        np.testing.assert_allclose(g, skyline.solve(np.eye(1, n, dof)[0]), rtol=0, atol=1e-25 * np.abs(g).max())
        assert 0 < window[0] < dof < window[1] < n
        assert not np.any(g[: window[0]]) and not np.any(g[window[1]:])


def test_a_cache_too_narrow_for_a_column_widens_and_gives_the_same_results(monkeypatch):
    """Slots sized by too narrow a probe: the kernel stops before the step whose column does not fit, the cache is widened
    (its columns kept) and the run goes on, bit for bit the run on slots wide enough from the start."""
    c = case(rough_car())
    expected = interaction.simulate(c)
    widened = []
    widen = numba_backend.NumbaFastSolver._widened

    def widening(self, cache):
        widened.append(cache.columns.shape[1])
        return widen(self, cache)

    monkeypatch.setattr(numba_backend.NumbaFastSolver, "_widest", lambda self: 100)
    monkeypatch.setattr(numba_backend.NumbaFastSolver, "_widened", widening)
    got = interaction.simulate(c)
    assert widened == [112]
    np.testing.assert_array_equal(got.contact_force.values, expected.contact_force.values)
    np.testing.assert_array_equal(got.rail_displacement.values, expected.rail_displacement.values)
    assert got.attrs["column_solves"] == expected.attrs["column_solves"] + 1  # the one that did not fit, solved again


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), wheels=st.integers(1, 6), moves=st.integers(1, 8))
def test_the_block_between_the_wheels_updated_where_they_moved_is_the_whole_gathered_block(seed, wheels, moves):
    """_gather refreshes only the rows and columns of the wheels that entered new elements: after any sequence of moves
    (some wheels at a time, columns in any slots, each stored on its window) the block is K_eff^-1 between the DOFs
    under the wheels, bit for bit."""
    rng = np.random.default_rng(seed)
    n, nq = 60, 4 * wheels
    width = 24
    block, before = np.full((nq, nq), np.nan), np.full(nq, -1, dtype=np.int64)
    for _ in range(moves):
        flat = np.repeat(rng.choice(n, size=wheels), 4) if rng.random() < 0.2 else rng.choice(n, size=nq)
        if np.all(before >= 0):
            keep = rng.random(wheels) < 0.6
            flat = np.where(np.repeat(keep, 4), before, flat)
        slot = rng.permutation(3 * nq)[:nq]
        whole = rng.normal(size=(3 * nq, n))
        columns, windows = np.full((3 * nq, width), np.nan), np.zeros((3 * nq, 2), dtype=np.int64)  # beyond a window: never read
        for q in range(nq):  # the same DOF's column wherever its slot, zero outside its window: the cache's invariant
            d = flat[q]
            lo, hi = max(0, d - 9 - d % 4), min(n, d + 5 + d % 7)
            whole[slot[q]] = np.where((np.arange(n) >= lo) & (np.arange(n) < hi), np.sin(d + np.arange(n)), 0.0)
            columns[slot[q], :hi - lo], windows[slot[q]] = whole[slot[q], lo:hi], (lo, hi)
        kernels._gather(block, columns, windows, slot, flat, before)
        np.testing.assert_array_equal(block, whole[slot][:, flat].T)
        np.testing.assert_array_equal(before, flat)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), wheels=st.integers(1, 12))
def test_the_wheels_rows_skip_only_pairs_whose_columns_do_not_reach_each_other(seed, wheels):
    """_wheel_system sums the track's share of wheel j's row over the wheels k whose columns' windows reach j's DOFs
    (_extent): a train's wheels spread along a track where each column is short, so most pairs are skipped, and the
    system is the one summed over every pair, bit for bit (the skipped blocks are zeros, as _gather gives them)."""
    rng = np.random.default_rng(seed)
    n, nq = 400, 4 * wheels
    dofs = rng.integers(0, n - 4, wheels)[:, None] + np.array([0, 1, 2, 3])
    flat, slot = dofs.ravel(), np.arange(nq)
    columns, windows = np.zeros((nq, 40)), np.zeros((nq, 2), dtype=np.int64)
    for q, d in enumerate(flat):
        lo, hi = max(0, d - 10 - d % 9), min(n, d + 10 + d % 7)
        columns[q, :hi - lo], windows[q] = rng.normal(size=hi - lo), (lo, hi)
    block = np.empty((nq, nq))
    kernels._gather(block, columns, windows, slot, flat, np.full(nq, -1, dtype=np.int64))
    extent, everywhere = np.empty((wheels, 4), dtype=np.int64), np.empty((wheels, 4), dtype=np.int64)
    kernels._extent(windows, slot, dofs, extent)
    everywhere[:] = extent
    everywhere[:, 2], everywhere[:, 3] = 0, n
    c = numba_backend.Coefficients.of(newmark.Scheme.named("average-acceleration", 6e-5))
    N, dN, Hw = rng.normal(size=(wheels, 4)), rng.normal(size=(wheels, 4)), rng.normal(size=(wheels, wheels))
    eta, eta_rate, u0, y_v = rng.normal(size=wheels), rng.normal(size=wheels), rng.normal(size=nq), rng.normal(size=wheels)
    track_state, vehicle_state = [rng.normal(size=n) for _ in range(3)], [rng.normal(size=wheels) for _ in range(3)]
    systems = []
    for r in (extent, everywhere):
        d0, v0, Dd, Dv = np.empty(wheels), np.empty(wheels), np.empty((wheels, wheels)), np.empty((wheels, wheels))
        kernels._wheel_system(c, 25.0, dofs, N, dN, eta, eta_rate, u0, block, r, Hw, np.arange(wheels), y_v, *track_state, *vehicle_state,
                              d0, v0, Dd, Dv)
        systems.append((d0, v0, Dd, Dv))
    for got, whole in zip(*systems):
        np.testing.assert_array_equal(got, whole)
    apart = (extent[:, None, 1] < extent[None, :, 2]) | (extent[:, None, 0] >= extent[None, :, 3])
    assert np.all(block.reshape(wheels, 4, wheels, 4).transpose(0, 2, 1, 3)[apart] == 0.0)


def test_contact_newton_that_does_not_converge_stops_with_the_step():
    """With too few iterations the contact Newton cannot converge: both backends stop at step 1 and say why."""
    errors = []
    for backend in ("numba", "numpy"):
        with pytest.raises(newmark.SolverError) as err:
            interaction.simulate(case(rough_car(max_iterations=1, backend=backend)))
        errors.append(err.value)
    assert [e.step for e in errors] == [1, 1] and "contact Newton" in errors[0].reason
    assert str(errors[0]) == str(errors[1])


@pytest.mark.parametrize("make, reason, advanced", [(moving_forces_on_sleepers, "not finite", 0), (short_case1, "contact Newton", 1)],
                         ids=["moving-forces", "car"])
def test_a_diverging_run_stops_at_the_same_step_as_the_reference(make, reason, advanced):
    """Linear acceleration far beyond its stability limit blows up: the kernel stops where NumPy does, for the same reason.

    Moving forces grow until they are not finite (the state is that step's); under a car the
    contact Newton fails first (the state is the step before).
    """
    c = case(make(end_position=make()["simulation"]["start_position"] + 0.5))
    tr, ve = track.assemble(c), vehicle.build(c)
    problem = newmark.Coupled(tr, ve, c.contact.hertz_coefficient, c.contact.damping, c.simulation.speed, c.simulation.start_position,
                              lambda steps: (np.zeros((len(steps), ve.nwheels)),) * 2)
    scheme = newmark.Scheme.named("linear-acceleration", c.simulation.time_step)
    steps = 5000
    reference = solvers.integrator(problem, scheme, newmark.static_state(problem))
    with pytest.raises(newmark.SolverError) as expected, np.errstate(over="ignore", invalid="ignore"):
        for _ in range(steps):
            reference.step()
    solver = solvers.integrator(problem, scheme, newmark.static_state(problem), backend="numba")
    recorder = recording(c, tr, ve, steps)
    with pytest.raises(newmark.SolverError) as err:
        solver.run(steps, 1, recorder)
    same = lambda e: (e.step, e.time, e.reason.split(" (|dR|")[0])  # noqa: E731  (|dR| of a blown-up state is noise)
    assert same(err.value) == same(expected.value) and reason in err.value.reason
    assert solver.step_index == reference.step_index == err.value.step - advanced
    assert recorder.rows == err.value.step - 1  # every step before the failing one is recorded


_STALE_FIRST = """
import sys, numpy as np
sys.path.insert(0, {folder!r})
from railvib import kernels
import gone_module
flat = (np.array([0, 1], dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), np.ones(1))
kernels._observe(flat, gone_module.Gone(*[np.full(2, 3.0)] * 8), np.zeros(1))
"""

_STALE_THEN = """
import numpy as np
from railvib import kernels, numba_backend
flat = (np.array([0, 1], dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), np.ones(1))
state = numba_backend.StateArrays(*[np.full(2, 3.0)] * 8)
out = np.zeros(1)
try:
    kernels._observe(flat, state, out)
    print("loaded")
except (AttributeError, ModuleNotFoundError):
    print("stale")
numba_backend.compiled(kernels._observe, flat, state, out)
print(out[0])
"""


def test_a_numba_cache_naming_a_type_gone_since_is_cleared_not_fatal(tmp_path):
    """numba's cache index pickles the argument types of every compiled signature: one written by a version with a
    kernel argument type this version lacks makes numba raise. numba_backend.compiled clears it and compiles afresh."""
    (tmp_path / "gone_module.py").write_text(
        "from typing import NamedTuple\nimport numpy as np\n"
        "Gone = NamedTuple('Gone', [(n, np.ndarray) for n in ('us', 'vs', 'as_', 'uv', 'vv', 'av', 'R', 'F')])\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    subprocess.run([sys.executable, "-c", _STALE_FIRST.format(folder=str(tmp_path))], check=True, env=env)
    (tmp_path / "gone_module.py").unlink()
    out = subprocess.run([sys.executable, "-c", _STALE_THEN], check=True, env=env, capture_output=True, text=True).stdout.split()
    assert out == ["stale", "3.0"]
