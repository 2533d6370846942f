"""Every compiled kernel against its NumPy reference, function by function, on random inputs.

The whole-run comparisons of tests/test_kernels.py would hide a change to one side of
a pair that a case happens not to exercise (a branch of the contact law, a consistent
mass, a support contact); here each pair sees its whole input space. Where both sides
do the same operations in the same order the results are equal to the last bit; where
the order differs (sums over a row), to a few ulps.
"""

import functools

import numpy as np
import pytest
from _cases import case, moving_forces_on_sleepers, short_case1
from hypothesis import given, settings
from hypothesis import strategies as st

from railvib import contact, interaction, kernels, newmark, numba_backend, solvers, track, vehicle
from railvib.outputs import Observation, Observed

settings.register_profile("parity", deadline=None, max_examples=60)
finite = functools.partial(st.floats, allow_nan=False, allow_infinity=False)
ONSET = contact.DAMPING_ONSET
SCHEMES = [newmark.Scheme.named(name, dt) for name in ("average-acceleration", "linear-acceleration") for dt in (6e-5, 1e-6)]


# Compressions from far apart (negative) through the damping onset (1e-9 m) to heavy contact,
# rates of both signs: every branch of the clipped law.
deltas = st.one_of(finite(min_value=-1e-3, max_value=1e-3), finite(min_value=-3 * ONSET, max_value=3 * ONSET))
rates = st.one_of(finite(min_value=-1.0, max_value=1.0), finite(min_value=-1e-4, max_value=1e-4))


@settings(settings.get_profile("parity"))
@given(delta=deltas, rate=rates, stiffness=finite(min_value=1e9, max_value=1e12), damping=finite(min_value=0.0, max_value=1e6))
def test_hertz_kernel_is_the_hertz_law(delta, rate, stiffness, damping):
    """_hertz gives contact.hertz's force and both derivatives, bit for bit, in and out of contact and in the onset."""
    expected = contact.hertz(np.array([delta]), np.array([rate]), stiffness, damping)
    got = kernels._hertz(delta, rate, stiffness, damping, ONSET)
    assert got == tuple(float(e[0]) for e in expected)


@settings(settings.get_profile("parity"))
@given(delta=deltas, rate=rates, stiffness=finite(min_value=1e6, max_value=1e10), damping=finite(min_value=0.0, max_value=1e6))
def test_one_sided_kernel_is_the_one_sided_law(delta, rate, stiffness, damping):
    """_one_sided gives contact.one_sided's force and both derivatives, bit for bit, while pushing and clipped."""
    expected = contact.one_sided(np.array([delta]), np.array([rate]), np.array([stiffness]), np.array([damping]))
    got = kernels._one_sided(delta, rate, stiffness, damping, ONSET)
    assert got == tuple(float(e[0]) for e in expected)


@settings(settings.get_profile("parity"))
@given(scheme=st.sampled_from(SCHEMES), seed=st.integers(0, 2**32 - 1))
def test_newmark_update_and_velocity_offset_kernels_are_the_references(scheme, seed):
    """_advance is newmark_update (u, v, a in place) and _velocity_offset is velocity_offset, bit for bit."""
    rng = np.random.default_rng(seed)
    u, v, a = rng.standard_normal((3, 7)) * [[1e-3], [1e-2], [10.0]]
    u_new = u + 1e-6 * rng.standard_normal(7)
    c = numba_backend.Coefficients.of(scheme)
    np.testing.assert_array_equal(kernels._velocity_offset(c, u, v, a), newmark.velocity_offset(scheme, u, v, a))
    ref, got = [x.copy() for x in (u, v, a)], [x.copy() for x in (u, v, a)]
    newmark.newmark_update(scheme, u_new, *ref)
    kernels._advance(c, u_new, *got)
    for r, g in zip(ref, got):
        np.testing.assert_array_equal(g, r)


def _near(got, expected, ulps=8):
    """Equal up to a few ulps of the largest term (sums taken in another order)."""
    scale = np.maximum(np.abs(expected).max(initial=0.0), np.finfo(float).tiny)
    np.testing.assert_allclose(got, expected, rtol=0, atol=ulps * np.finfo(float).eps * scale)


@functools.cache
def _track(consistent: bool) -> track.Track:
    """Table 3's track on 12 sleepers (ballast spring to ground), lumped or consistent rail mass."""
    d = moving_forces_on_sleepers()
    d["sleeper"]["count"] = 12
    d["rail"]["mass_matrix"] = "consistent" if consistent else "lumped"
    return track.assemble(case(d))


@settings(settings.get_profile("parity"))
@given(consistent=st.booleans(), scheme=st.sampled_from(SCHEMES), seed=st.integers(0, 2**32 - 1))
def test_track_history_kernel_is_the_history_load(consistent, scheme, seed):
    """_history (a diagonal pass, then the non-empty rows of C and a consistent M) is history_load on the sparse track."""
    tr = _track(consistent)
    rng = np.random.default_rng(seed)
    u, v, a = rng.standard_normal((3, tr.ndof)) * [[1e-3], [1e-2], [10.0]]
    mdiag = tr.M.diagonal()
    M = tr.M.tocsr() if consistent else mdiag
    expected = newmark.history_load(scheme, tr.gravity, M, tr.C.tocsr(), u, v, a)
    arrays = numba_backend.TrackArrays(np.zeros(0) if consistent else mdiag, numba_backend.Rows.of(tr.M if consistent else tr.M * 0), numba_backend.Rows.of(tr.C), tr.gravity)
    out = np.empty(tr.ndof)
    kernels._history(numba_backend.Coefficients.of(scheme), arrays, u, v, a, np.empty(tr.ndof), np.empty(tr.ndof), out)
    _near(out, expected)


@settings(settings.get_profile("parity"))
@given(scheme=st.sampled_from(SCHEMES), seed=st.integers(0, 2**32 - 1))
def test_vehicle_history_kernel_is_the_history_load(scheme, seed):
    """_dense_history is history_load on the half car's dense matrices, and on a train's block-diagonal ones (each row
    over its span of non-zero columns) the same to the bit as over whole rows."""
    ve = vehicle.build(case(short_case1()))
    rng = np.random.default_rng(seed)
    u, v, a = rng.standard_normal((3, ve.ndof)) * [[1e-3], [1e-2], [10.0]]
    expected = newmark.history_load(scheme, ve.gravity, ve.M, ve.C, u, v, a)
    c = numba_backend.Coefficients.of(scheme)
    _near(kernels._dense_history(c, ve.M, ve.C, ve.gravity, u, v, a, numba_backend.row_spans(ve.M, ve.C)), expected)
    train = vehicle.build(case(short_case1()).replace({"train.count": 3}))
    u, v, a = rng.standard_normal((3, train.ndof)) * [[1e-3], [1e-2], [10.0]]
    spans, whole = numba_backend.row_spans(train.M, train.C), np.tile([0, train.ndof], (train.ndof, 1))
    assert np.all(spans[:, 1] - spans[:, 0] <= ve.ndof)
    np.testing.assert_array_equal(kernels._dense_history(c, train.M, train.C, train.gravity, u, v, a, spans),
                                  kernels._dense_history(c, train.M, train.C, train.gravity, u, v, a, whole))
    np.testing.assert_array_equal(kernels._matvec(train.C, u, spans), kernels._matvec(train.C, u, whole))


def test_row_spans_cover_every_non_zero_entry():
    """Each row's span runs from its first to its last non-zero column in any of the matrices; an empty row's is empty,
    and a vehicle without DOFs has no rows."""
    A = np.array([[0.0, 2.0, 0.0, 3.0], [0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    B = np.zeros((4, 4))
    B[3, 2] = -1.0
    np.testing.assert_array_equal(numba_backend.row_spans(A, B), [[1, 4], [0, 0], [0, 1], [2, 3]])
    assert numba_backend.row_spans(np.zeros((0, 0))).shape == (0, 2)  # prescribed forces: no vehicle DOFs


@settings(settings.get_profile("parity"))
@given(n=st.integers(1, 9), seed=st.integers(0, 2**32 - 1))
def test_small_dense_solve_kernel_is_lapack(n, seed):
    """_linear_solve (Gaussian elimination, partial pivoting) solves what numpy.linalg.solve solves."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) + n * np.eye(n)
    b = rng.standard_normal(n)
    np.testing.assert_allclose(kernels._linear_solve(A.copy(), b.copy()), np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)


def _contacts(wheels: int, supports: int, scale: float, prescribed: bool = False, max_iterations: int = 100) -> numba_backend.Contacts:
    return numba_backend.Contacts(0.87e11, 3e5, ONSET, np.full(supports, 2.4e8), np.full(supports, 5.9e4), 25.0, scale, max_iterations,
                            newmark.BACKTRACKS, prescribed)


@settings(settings.get_profile("parity"))
@given(wheels=st.integers(0, 4), supports=st.integers(0, 3), lift=finite(min_value=-2e-4, max_value=2e-4),
       dt=st.sampled_from([6e-5, 5e-6]), seed=st.integers(0, 2**32 - 1))
def test_contact_newton_kernel_is_the_semismooth_newton(wheels, supports, lift, dt, seed):
    """_contact_newton finds semismooth_newton's forces in as many iterations, with wheels touching down, airborne
    (``lift`` moves every wheel up to 0.2 mm off its static compression) and support contacts open or closed."""
    n = wheels + supports
    if n == 0:
        return
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((n, n)) * 2e-10
    compliance = B @ B.T + np.diag(rng.uniform(2e-10, 1e-9, n))  # m/N: rail and wheel under each other's forces
    a1 = 0.5 / (0.25 * dt)
    Dd, Dv = -compliance, -a1 * compliance - 25.0 * rng.standard_normal((n, n)) * 1e-12
    load = rng.uniform(3e4, 1e5, n)
    d0 = np.concatenate([contact.static_compression(load[:wheels], 0.87e11), rng.uniform(-1e-4, 1e-4, supports)]) + compliance @ load + lift
    v0 = rng.standard_normal(n) * 1e-2
    law = _contacts(wheels, supports, 1e-10 * 1e5)
    wheel_law = lambda d, v: contact.hertz(d, v, law.hertz, law.damping)  # noqa: E731
    support_law = lambda d, v: contact.one_sided(d, v, law.support_stiffness, law.support_damping)  # noqa: E731

    def both_laws(d, v):
        return tuple(np.concatenate(p) for p in zip(wheel_law(d[:wheels], v[:wheels]), support_law(d[wheels:], v[wheels:])))

    P = load.copy()
    expected, iterations, change = newmark.semismooth_newton(d0, v0, Dd, Dv, P, both_laws, law.scale, law.max_iterations)
    got = P.copy()
    count, last = kernels._contact_newton(d0, v0, Dd, Dv, got, law, wheels)
    assert count == iterations
    if iterations:
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * load.max())


@functools.cache
def _solver(hanging: bool) -> tuple:
    """A compiled fast solver on Table 1's track and car (40 sleepers), with or without two hanging sleepers."""
    zones = [{"first_sleeper": 29, "last_sleeper": 30, "gap": 1e-4}] if hanging else []
    c = case(short_case1(end_position=19.5), zone=zones)
    tr, ve = track.assemble(c), vehicle.build(c)
    problem = newmark.Coupled(tr, ve, c.contact.hertz_coefficient, c.contact.damping, c.simulation.speed, c.simulation.start_position,
                              lambda steps: (np.outer(1e-4 * np.sin(steps), np.ones(ve.nwheels)), np.outer(1e-2 * np.cos(steps), np.ones(ve.nwheels))))
    scheme = newmark.Scheme.named("average-acceleration", c.simulation.time_step)
    solver = solvers.integrator(problem, scheme, newmark.static_state(problem), backend="numba")
    observation = Observation.of(Observed(tr, ve, interaction.observation_points(c)))
    return solver, observation


def _random_state(solver, rng) -> None:
    """Displacements, velocities and accelerations of plausible size in place of the solver's state."""
    st_ = solver.state
    for x, size in ((st_.us, 1e-3), (st_.vs, 1e-2), (st_.as_, 10.0), (st_.uv, 1e-3), (st_.vv, 1e-2), (st_.av, 10.0)):
        x[:] = size * rng.standard_normal(x.shape)
    st_.R = rng.uniform(3e4, 1e5, len(st_.R))
    st_.F = rng.uniform(0.0, 1e4, len(st_.F))


@settings(settings.get_profile("parity"), max_examples=25)
@given(hanging=st.booleans(), step=st.integers(1, 4400), seed=st.integers(0, 2**32 - 1))
def test_newton_system_kernels_are_the_fast_solvers(hanging, step, seed):
    """_influence, _gather, _project, _wheel_system and _support_rows assemble the Newton system FastSolver builds
    (_wheel_system, _with_supports): the same compressions, rates and their sensitivities to the forces, wherever
    the wheels are on the mesh, the influence columns solved on their windows."""
    solver, observation = _solver(hanging)
    _random_state(solver, np.random.default_rng(seed))
    p, s, st_ = solver.problem, solver.scheme, solver.state
    kin = newmark.Kinematics.at(p, step, (step - 1) * s.dt + s.dt)  # as Integrator.step and the kernel: a wheel on a node is in one element
    r_s = newmark.history_load(s, p.track.gravity, solver._Ms, solver._Cs, st_.us, st_.vs, st_.as_)
    r_v = newmark.history_load(s, p.vehicle.gravity, p.vehicle.M, p.vehicle.C, st_.uv, st_.vv, st_.av)
    expected = solver._wheel_system(kin, r_s.copy(), r_v)
    if hanging:
        expected = solver._with_supports(kin, r_s.copy(), *expected)

    model, cache = solver._model(observation), solver._column_cache()
    steps = solver._steps(step - 1, 1)
    dofs, N, dN = steps.dofs[0], steps.N[0], steps.dN[0]
    nw, nc = p.vehicle.nwheels, len(st_.F)
    flat, slot = dofs.ravel(), np.empty(4 * nw, dtype=np.int64)
    block, u0 = np.empty((4 * nw, 4 * nw)), np.empty(4 * nw)
    Dd, Dv, d0, v0 = np.empty((nw + nc, nw + nc)), np.empty((nw + nc, nw + nc)), np.empty(nw + nc), np.empty(nw + nc)
    kernels._influence(model.factor, flat, step, cache, slot)
    kernels._gather(block, cache.columns, cache.windows, slot, flat, np.full(4 * nw, -1, dtype=np.int64))
    kernels._project(u0, cache.columns, cache.windows, slot, r_s)
    ve, extent = model.vehicle, np.empty((nw, 4), dtype=np.int64)
    kernels._extent(cache.windows, slot, dofs, extent)
    kernels._wheel_system(model.coef, model.contacts.speed, dofs, N, dN, steps.eta[0], steps.eta_rate[0], u0, block, extent, ve.Hw, ve.wheel_dof,
                          ve.K_inv @ r_v, st_.us, st_.vs, st_.as_, st_.uv, st_.vv, st_.av, d0, v0, Dd, Dv)
    kernels._support_rows(model.coef, model.contacts.speed, model.supports, st_.us, st_.vs, st_.as_, r_s, dofs, N, dN, nw, d0, v0, Dd, Dv)
    for got, ref in zip((d0, v0, Dd, Dv), expected):
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


@settings(settings.get_profile("parity"), max_examples=25)
@given(hanging=st.booleans(), seed=st.integers(0, 2**32 - 1))
def test_observation_kernel_is_the_observation(hanging, seed):
    """_observe records every output of OUTPUTS as Observation.observe does, bit for bit."""
    solver, observation = _solver(hanging)
    _random_state(solver, np.random.default_rng(seed))
    st_ = solver.state
    model = solver._model(observation)
    out = np.empty(observation.size)
    kernels._observe(model.observation, numba_backend.state_arrays(st_), out)
    np.testing.assert_array_equal(out, observation.observe(st_))


@pytest.mark.parametrize("hanging", [False, True])
def test_support_columns_on_their_windows_give_the_whole_products(hanging):
    """The support contacts' rows of Z^T kept on their windows: Z^T r equals the whole product (negligible tails)."""
    solver, _ = _solver(hanging)
    sup = solver._supports()
    r = np.random.default_rng(0).standard_normal(solver.problem.track.ndof)
    for k in range(len(sup.gap)):
        lo, hi = sup.windows[k]
        np.testing.assert_allclose(sup.Zt[k, lo:hi] @ r[lo:hi], sup.Zt[k] @ r, rtol=1e-12)
