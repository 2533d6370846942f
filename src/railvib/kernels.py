"""Compiled kernels: skyline Cholesky solves and the fast solver's whole run in numba (the functions only).

The readable reference is :class:`railvib.solvers.FastSolver` (pure NumPy/SciPy);
:func:`run_block` re-expresses its algorithm with scalar loops, many steps per
call. Each compiled function has its NumPy partner, and ``tests/test_kernels_parity.py``
checks every pair on random inputs (hypothesis), ``tests/test_kernels.py`` whole runs:

=========================  ==================================================
kernel                     reference
=========================  ==================================================
:func:`_history`           :func:`railvib.newmark.history_load` (track, sparse)
:func:`_dense_history`     :func:`railvib.newmark.history_load` (vehicle)
:func:`_velocity_offset`   :func:`railvib.newmark.velocity_offset`
:func:`_advance`           :func:`railvib.newmark.newmark_update`
:func:`_hertz`             :func:`railvib.contact.hertz`
:func:`_one_sided`         :func:`railvib.contact.one_sided`
:func:`_contact_newton`    :func:`railvib.newmark.semismooth_newton`
:func:`_support_rows`      ``FastSolver._with_supports`` (hanging sleepers)
:func:`_observe`           :meth:`railvib.outputs.Observation.observe`
:func:`solve`              :meth:`railvib.newmark.BandedCholesky.solve`
=========================  ==================================================

One step (:func:`run_block`) is: the history loads, the wheels' rows of the
Newton system (:func:`_influence`, :func:`_gather`, :func:`_project`, :func:`_wheel_system`: influence columns of K_eff^-1 at the DOFs under
the wheels, cached per DOF, least recently used out, solved only when a wheel
enters a new element and stored on the short window where they are not negligible),
the support contacts' rows, the contact solve, and :func:`_finish_step` (forces on
the track, back-substitution, Newmark update). Every ``output.every``-th step is
recorded through the stacked observation operator into a block buffer that
:meth:`railvib.numba_backend.NumbaFastSolver.run` hands to the sink.
The arrays they take, as named tuples, and the solver class are in
:mod:`railvib.numba_backend`.

What stays in NumPy: the factorisation (SciPy's banded Cholesky, read into
skyline storage), the contact kinematics (element DOFs, shape functions and
irregularity under every wheel), computed in blocks of steps and passed to the
kernel block by block, and everything before and after the time loop.

Skyline storage: the track's DOFs are numbered along the track, so row i of the
Cholesky factor L is non-zero only from the first column of row i of K_eff to
the diagonal (Cholesky creates no fill outside that row envelope). Most rows
reach back one rail node; only the ballast rows reach back a whole bay, which
sets the half bandwidth. On Table 1 the envelope holds about 5 entries per row,
the band 33. The rows reaching back at most ``PADDED`` columns are
swept at that fixed width from a padded copy (:func:`_forward`, :func:`_backward`,
inlined rather than calls of the row functions, with a trip count that never changes):
a loop of varying length mispredicts its exit at almost every row. The last
PADDED values of a sweep are carried in locals: each row depends on the row before,
and through memory it waited for that row's store to be loaded back. The padding's
zeros change no finite result (the sign of an exact zero aside); a non-finite entry
of b spreads further through them, into a state that has diverged anyway.

numba's cache (``cache=True``) is keyed on this file only: the kernels call
nothing compiled from other modules (a stale cache cannot hide a change there).
docs/performance.md has the design and the measurements.
"""

from __future__ import annotations

import math

import numba
import numpy as np

PADDED = 4
"""Rows of the factor reaching back at most this many columns are also stored padded to this width
(:class:`railvib.numba_backend.SkylineCholesky`); the sweeps carry as many values in locals, written out for 4
(another width needs :func:`_forward` and :func:`_backward` rewritten: the padded-against-envelope test fails otherwise)."""

NEGLIGIBLE = 1e-30
"""Entries of an influence column below this fraction of its peak are dropped: 1e14 times below rounding."""

OK, DIVERGED, NEWTON, WIDER = 0, 1, 2, 3
"""run_block's status: all steps done; the state is not finite; a contact Newton did not converge; an influence
column is wider than the cache's slots (its window in ``cache.solving_window``: the caller widens the cache and goes on)."""


@numba.njit(cache=True)
def _forward_row(first, start, values, dinv, y, i, s, lowest):
    """Row i of the forward sweep L y = b with b_i = s: y_i (y zero above row ``lowest``).

    The factor's arrays are passed one by one, not as the Skyline tuple: the sweeps are the
    floor of a step, and numba keeps their loads out of the loop only for plain arguments
    (35.6 against 31.5 us per solve on Table 1, before the short rows were padded).
    """
    offset = start[i] - first[i]
    for j in range(max(first[i], lowest), i):
        s -= values[offset + j] * y[j]
    y[i] = s * dinv[i]
    return y[i]


@numba.njit(cache=True)
def _backward_row(first, start, values, dinv, y, i):
    """Row i of the back-substitution L^T x = y (by columns of L^T, the rows of L): x_i, its share taken off the rows above."""
    x = y[i] * dinv[i]
    y[i] = x
    offset = start[i] - first[i]
    for j in range(first[i], i):
        y[j] -= values[offset + j] * x
    return x


@numba.njit(cache=True)
def _forward(first, start, values, dinv, short, padded, b):
    """Solve L y = b in place, the short rows at their padded width (numba_backend.SkylineCholesky).

    The last PADDED solved values are carried in locals (y1 = y_{i-1} ... y4 = y_{i-4}): read back from b,
    each row waited for the row before to be stored and loaded again, the sweep's critical path (29.2 against
    17.5 us per forward sweep on Table 1). The products are taken in the same order, so the result is the same
    to the bit. The padded width is PADDED, the four locals.
    """
    y1 = y2 = y3 = y4 = 0.0
    for i in range(b.shape[0]):
        if short[i]:
            s = b[i] - padded[i, 0] * y4 - padded[i, 1] * y3 - padded[i, 2] * y2
            y = (s - padded[i, 3] * y1) * dinv[i]
            b[i] = y
        else:
            y = _forward_row(first, start, values, dinv, b, i, b[i], 0)
        y4, y3, y2, y1 = y3, y2, y1, y


@numba.njit(cache=True)
def _backward(first, start, values, dinv, short, padded, y):
    """Solve L^T x = y in place, the short rows at their padded width.

    As in :func:`_forward`, y_i ... y_{i-3}, still being reduced by the rows below, are carried in locals
    (z0 ... z3): a short row reduces them there, and y_{i-4} from memory joins them. A long row stores them
    back, reduces its envelope in memory and loads them again. Each y_j is reduced by the same rows in the
    same order as in memory, so the result is the same to the bit (33.6-37.0 against 19.4-21.6 us on Table 1).
    """
    n = y.shape[0]
    z0, z1, z2, z3 = _tail(y, n - 1), _tail(y, n - 2), _tail(y, n - 3), _tail(y, n - 4)
    for i in range(n - 1, -1, -1):
        if short[i]:
            x = z0 * dinv[i]
            y[i] = x
            z0, z1, z2, z3 = z1 - padded[i, 3] * x, z2 - padded[i, 2] * x, z3 - padded[i, 1] * x, y[i - 4] - padded[i, 0] * x
        else:
            _store(y, i, z0, z1, z2, z3)
            _backward_row(first, start, values, dinv, y, i)
            z0, z1, z2, z3 = _tail(y, i - 1), _tail(y, i - 2), _tail(y, i - 3), _tail(y, i - 4)


@numba.njit(cache=True)
def _store(y, i, z0, z1, z2, z3):
    """y[i], y[i - 1], y[i - 2], y[i - 3] = z0, z1, z2, z3, those from row 0 on: a backward sweep's locals back in memory."""
    y[i] = z0
    if i >= 1:
        y[i - 1] = z1
    if i >= 2:
        y[i - 2] = z2
    if i >= 3:
        y[i - 3] = z3


@numba.njit(cache=True)
def _tail(y, i):
    """y[i], zero before the first row."""
    return y[i] if i >= 0 else 0.0


@numba.njit(cache=True)
def solve(f, b):
    """Solve L L^T x = b in place (f: the Skyline arrays)."""
    _forward(f.first, f.start, f.values, f.inverse_diagonal, f.short, f.padded, b)
    _backward(f.first, f.start, f.values, f.inverse_diagonal, f.short, f.padded, b)


@numba.njit(cache=True)
def _column(f, reach, d, g, window):
    """g = K^-1 e_d without its tails below NEGLIGIBLE times its peak; window[:] = the rows [lo, hi) kept (f: the Skyline arrays).

    K_eff^-1 decays exponentially along the track (the mass term a0 M dominates),
    by ~1e-3 per half metre on Table 1: far from d a column is below anything
    double precision can add to the near field, then subnormal (slow arithmetic),
    then zero. A sweep stops after more than ``reach`` (the half bandwidth)
    consecutive negligible rows: no further row depends on anything but those.
    ``g`` is zero outside its window on entry and on return.

    The sweeps are :func:`_forward` and :func:`_backward`'s, short rows padded and the last values in
    locals, with the stops: the forward one from row d (the rows before d are zero, so the padding's
    entries there add exact zeros), the backward one until the rows before d are quiet (the locals of
    the rows not yet solved are then dropped: rows [lo, i) are zeroed, those before lo never written).
    The same column to the bit as over every row's envelope through memory, but for the sign of an
    exact zero (an underflow to -0 can come back +0); that way took 30.8-34.8 us a column on Table 1.
    The rows are written out here again rather than called: numba made a per-row function of the two
    sweeps, even with ``inline="always"``, 4-7 times slower.
    """
    first, start, values, dinv, short, padded = f
    g[window[0]:window[1]] = 0.0
    n = g.shape[0]
    g[d] = 1.0
    peak, quiet, hi = 0.0, 0, n
    y1 = y2 = y3 = y4 = 0.0
    for i in range(d, n):
        if short[i]:
            s = g[i] - padded[i, 0] * y4 - padded[i, 1] * y3 - padded[i, 2] * y2
            y = (s - padded[i, 3] * y1) * dinv[i]
            g[i] = y
        else:
            y = _forward_row(first, start, values, dinv, g, i, g[i], d)
        y4, y3, y2, y1 = y3, y2, y1, y
        peak = max(peak, abs(y))
        quiet = quiet + 1 if abs(y) <= NEGLIGIBLE * peak else 0
        if quiet > reach:
            hi = i + 1
            break
    peak, quiet, lo = 0.0, 0, 0
    z0, z1, z2, z3 = _tail(g, hi - 1), _tail(g, hi - 2), _tail(g, hi - 3), _tail(g, hi - 4)
    for i in range(hi - 1, -1, -1):
        if short[i]:
            x = z0 * dinv[i]
            g[i] = x
            z0, z1, z2, z3 = z1 - padded[i, 3] * x, z2 - padded[i, 2] * x, z3 - padded[i, 1] * x, g[i - 4] - padded[i, 0] * x
        else:
            _store(g, i, z0, z1, z2, z3)
            x = _backward_row(first, start, values, dinv, g, i)
            z0, z1, z2, z3 = _tail(g, i - 1), _tail(g, i - 2), _tail(g, i - 3), _tail(g, i - 4)
        peak = max(peak, abs(x))
        quiet = quiet + 1 if i < d and abs(x) <= NEGLIGIBLE * peak else 0
        if quiet > reach:
            lo = max(i - reach, 0)
            g[lo:i] = 0.0  # partial sums of the rows not solved: as negligible as the quiet rows
            break
    window[0], window[1] = lo, hi


@numba.njit(cache=True)
def repeated_solves(f, b, repeats):
    """Solve K x = b ``repeats`` times on a copy of b (the benchmark's floor, without call overhead)."""
    x = b.copy()
    for _ in range(repeats):
        x[:] = b
        solve(f, x)
    return x


@numba.njit(cache=True, fastmath={"reassoc"})
def _dot(a, b):
    """a . b, reassociated so that it vectorises (the order of a sum of products is not fixed anyway)."""
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@numba.njit(cache=True)
def _add_product(rows, indptr, indices, data, x, out):
    """out += A x, A given by its non-empty rows (the arrays of :class:`railvib.numba_backend.Rows`)."""
    for r in range(rows.shape[0]):
        s = 0.0
        for k in range(indptr[r], indptr[r + 1]):
            s += data[k] * x[indices[k]]
        out[rows[r]] += s


@numba.njit(cache=True)
def _lumped_history(c, mdiag, gravity, u, v, a, cpart, out):
    """out = q + diag(M) (a0 u + a2 v + a3 a), cpart = a1 u + a4 v + a5 a: one pass over the vectors."""
    a0, a1, a2, a3, a4, a5 = c.a0, c.a1, c.a2, c.a3, c.a4, c.a5  # locals: a tuple's fields are reloaded in the loop
    for i in range(u.shape[0]):
        cpart[i] = a1 * u[i] + a4 * v[i] + a5 * a[i]
        out[i] = gravity[i] + mdiag[i] * (a0 * u[i] + a2 * v[i] + a3 * a[i])


@numba.njit(cache=True)
def _history(c, track, u, v, a, mpart, cpart, out):
    """out = q + M (a0 u + a2 v + a3 a) + C (a1 u + a4 v + a5 a), M diagonal when ``track.mdiag`` is given.

    One pass over the vectors, then the few non-empty rows of C (a separate pass: folded
    into the forward sweep it slowed the sweep more than it saved). The loops take plain
    arrays: numba keeps their loads out of the loop only for arguments, not for a tuple's fields.
    """
    M, C = track.M, track.C
    if track.mdiag.shape[0] == u.shape[0]:
        _lumped_history(c, track.mdiag, track.gravity, u, v, a, cpart, out)
    else:
        a0, a1, a2, a3, a4, a5 = c.a0, c.a1, c.a2, c.a3, c.a4, c.a5
        for i in range(u.shape[0]):
            mpart[i] = a0 * u[i] + a2 * v[i] + a3 * a[i]
            cpart[i] = a1 * u[i] + a4 * v[i] + a5 * a[i]
            out[i] = track.gravity[i]
        _add_product(M.rows, M.indptr, M.indices, M.data, mpart, out)
    _add_product(C.rows, C.indptr, C.indices, C.data, cpart, out)


@numba.njit(cache=True)
def _matvec(A, x, span):
    """A x for the vehicle's small dense matrices, row i over its columns span[i, 0]:span[i, 1] (a loop: BLAS would
    wake its threads for 10 x 10)."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        for j in range(span[i, 0], span[i, 1]):
            out[i] += A[i, j] * x[j]
    return out


@numba.njit(cache=True)
def _dense_history(c, M, C, gravity, u, v, a, span):
    """The vehicle's history load q + M (a0 u + a2 v + a3 a) + C (a1 u + a4 v + a5 a), dense matrices, row i over its
    columns span[i, 0]:span[i, 1]."""
    n = u.shape[0]
    mpart = c.a0 * u + c.a2 * v + c.a3 * a
    cpart = c.a1 * u + c.a4 * v + c.a5 * a
    out = np.empty(n)
    for i in range(n):
        m, d = 0.0, 0.0
        for j in range(span[i, 0], span[i, 1]):
            m += M[i, j] * mpart[j]
            d += C[i, j] * cpart[j]
        out[i] = gravity[i] + (m + d)
    return out


@numba.njit(cache=True)
def _advance(c, u_new, u, v, a):
    """Newmark update of (u, v, a) to the new displacements, in place."""
    a0, a2, a3, dt, gamma = c.a0, c.a2, c.a3, c.dt, c.gamma  # locals: a tuple's fields are reloaded in the loop
    for i in range(u.shape[0]):
        a_new = a0 * (u_new[i] - u[i]) - a2 * v[i] - a3 * a[i]
        v[i] += dt * ((1.0 - gamma) * a[i] + gamma * a_new)
        a[i] = a_new
        u[i] = u_new[i]


@numba.njit(cache=True)
def _velocity_offset(c, u, v, a):
    """newmark.velocity_offset: the part of v_{i+1} = a1 u_{i+1} + (offset) not depending on u_{i+1}."""
    return -c.a1 * u + c.on_velocity * v + c.on_acceleration * a


@numba.njit(cache=True)
def _linear_solve(A, b):
    """Solve the small dense system A x = b by Gaussian elimination with partial pivoting (A, b overwritten).

    Within the band of A's non-zero entries only: a long train's wheels are coupled through the
    rail to their neighbours alone (K_eff^-1 is zero beyond its columns' windows) and through
    their own car, so the (wheels x wheels) system is banded. The result is the dense
    elimination's, operation for operation: outside the band it would only subtract zeros.
    """
    n = b.shape[0]
    lower, upper = 0, 0
    for i in range(n):
        for j in range(n):
            if A[i, j] != 0.0:
                lower, upper = max(lower, i - j), max(upper, j - i)
    for k in range(n):
        last_row, last_column = min(n, k + lower + 1), min(n, k + lower + upper + 1)
        p = k
        for i in range(k + 1, last_row):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if p != k:
            for j in range(k, last_column):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            b[k], b[p] = b[p], b[k]
        for i in range(k + 1, last_row):
            f = A[i, k] / A[k, k]
            for j in range(k, last_column):
                A[i, j] -= f * A[k, j]
            b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, min(n, k + lower + upper + 1)):
            s -= A[k, j] * b[j]
        b[k] = s / A[k, k]
    return b


@numba.njit(cache=True)
def _hertz(delta, rate, stiffness, damping, onset_length):
    """contact.hertz for one wheel: (R, dR/d delta, dR/d rate), the damping switched on over the onset length."""
    d = max(delta, 0.0)
    root = math.sqrt(d)
    onset = min(d / onset_length, 1.0)
    force = stiffness * d * root + damping * onset * rate
    if not (delta > 0.0 and force > 0.0):
        return 0.0, 0.0, 0.0
    ramp = damping * rate / onset_length if d < onset_length else 0.0
    return force, 1.5 * stiffness * root + ramp, damping * onset


@numba.njit(cache=True)
def _one_sided(delta, rate, stiffness, damping, onset_length):
    """contact.one_sided for one support contact: (F, dF/d delta, dF/d rate), clipped and its damping switched on as _hertz."""
    onset = min(max(delta / onset_length, 0.0), 1.0)
    force = stiffness * delta + damping * onset * rate
    if not (delta > 0.0 and force > 0.0):
        return 0.0, 0.0, 0.0
    ramp = damping * rate / onset_length if delta < onset_length else 0.0
    return force, stiffness + ramp, damping * onset


@numba.njit(cache=True)
def _contact_residual(d0, v0, Dd, Dv, P, law, wheels, h, hd, hv, band):
    """h = law(d0 + Dd P, v0 + Dv P) with its derivatives; returns |h - P|.

    The first ``wheels`` unknowns are wheel forces (Hertz), the rest support forces (one-sided);
    Dd and Dv are zero more than ``band`` places from the diagonal (:func:`_band`).
    """
    square = 0.0
    n = P.shape[0]
    for j in range(n):
        sd, sv = 0.0, 0.0
        for k in range(max(0, j - band), min(n, j + band + 1)):
            sd += Dd[j, k] * P[k]
            sv += Dv[j, k] * P[k]
        if j < wheels:
            h[j], hd[j], hv[j] = _hertz(d0[j] + sd, v0[j] + sv, law.hertz, law.damping, law.onset)
        else:
            c = j - wheels
            h[j], hd[j], hv[j] = _one_sided(d0[j] + sd, v0[j] + sv, law.support_stiffness[c], law.support_damping[c], law.onset)
        square += (h[j] - P[j]) ** 2
    return math.sqrt(square)


@numba.njit(cache=True)
def _band(A, B):
    """The largest |i - j| of a non-zero entry of A or B: a long train's wheels are coupled to their neighbours alone."""
    band = 0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            if A[i, j] != 0.0 or B[i, j] != 0.0:
                band = max(band, abs(i - j))
    return band


@numba.njit(cache=True)
def _max_abs(x):
    """max |x|, NaN if any entry is NaN (as np.max)."""
    m = 0.0
    for v in x:
        if v != v:
            return v
        m = max(m, abs(v))
    return m


@numba.njit(cache=True)
def _contact_newton(d0, v0, Dd, Dv, P, law, wheels):
    """newmark.semismooth_newton: P = h(d0 + Dd P, v0 + Dv P), steps halved until the residual shrinks.

    h is contact.hertz on the first ``wheels`` unknowns, contact.one_sided on the support forces after them;
    ``law`` (:class:`Contacts`) holds their constants, the scale [N] and the limits.

    Returns (iterations, last |dP|); iterations = 0 when it did not converge.
    """
    n = P.shape[0]
    J = np.empty((n, n))
    h, hd, hv, trial = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    dP = np.zeros(n)
    band = _band(Dd, Dv)
    residual = _contact_residual(d0, v0, Dd, Dv, P, law, wheels, h, hd, hv, band)
    for it in range(1, law.max_iterations + 1):
        J[:] = 0.0  # the last elimination's fill-in, outside the band
        for j in range(n):
            for k in range(max(0, j - band), min(n, j + band + 1)):
                J[j, k] = (1.0 if j == k else 0.0) - hd[j] * Dd[j, k] - hv[j] * Dv[j, k]
        dP = _linear_solve(J, h - P)
        trial_residual = residual
        for _ in range(law.backtracks):
            trial[:] = P + dP
            trial_residual = _contact_residual(d0, v0, Dd, Dv, trial, law, wheels, h, hd, hv, band)
            if trial_residual < residual or _max_abs(dP) <= law.scale:
                break
            dP *= 0.5
        P[:] = trial
        residual = trial_residual
        if _max_abs(dP) <= law.scale:
            return it, _max_abs(dP)
    return 0, _max_abs(dP)


@numba.njit(cache=True)
def _influence(f, flat, step, cache, slot):
    """Point ``slot[q]`` at the column K_eff^-1 e_flat[q] (:func:`_column`), solving those not in the cache.

    The cache keeps the least recently used columns beyond the wanted ones, so
    that a trailing wheel finds the columns its leading wheel needed. A column is
    solved whole into ``cache.solving`` and stored on its window only.
    Returns the number of columns solved and whether all fitted their slots (if not,
    the step cannot go on: the one that did not is in ``cache.solving``).
    """
    for q in range(flat.shape[0]):
        s = cache.slot_of[flat[q]]
        if s >= 0:
            cache.last_used[s] = step
    solves = 0
    for q in range(flat.shape[0]):
        d = flat[q]
        if cache.slot_of[d] < 0:
            window = cache.solving_window
            _column(f, cache.reach, d, cache.solving, window)
            solves += 1
            lo, hi = window[0], window[1]
            if hi - lo > cache.columns.shape[1]:
                return solves, False
            s = np.argmin(cache.last_used)
            if cache.slot_dof[s] >= 0:
                cache.slot_of[cache.slot_dof[s]] = -1
            cache.columns[s, :hi - lo] = cache.solving[lo:hi]
            cache.windows[s, 0], cache.windows[s, 1] = lo, hi
            cache.slot_dof[s], cache.slot_of[d], cache.last_used[s] = d, s, step
        slot[q] = cache.slot_of[d]
    return solves, True


@numba.njit(cache=True)
def _observe(observation, state, out):
    """out = sum over components c of O_c x_c: the stacked outputs of the state (outputs.Observation.observe).

    One pass over the rows of the flattened operator (Observation.flat), each entry naming its
    state component: half the time of a sparse product per component and a scatter.
    """
    indptr, component, column, data = observation
    for r in range(out.shape[0]):
        s = 0.0
        for k in range(indptr[r], indptr[r + 1]):
            s += data[k] * state[component[k]][column[k]]
        out[r] = s


@numba.njit(cache=True)
def _wheel_system(c, speed, dofs, N, dN, eta, eta_rate, u0, block_inverse, extent, Hw, wheel_dof, y_v, us, vs, as_, uv, vv, av, d0, v0, Dd, Dv):
    """FastSolver._wheel_system from the gathered parts: d0, v0 (w,) and Dd, Dv (w, w) of the wheels' Newton system.

    u0: K_eff^-1 r_s at the DOFs under the wheels; block_inverse: K_eff^-1 between them; extent: the
    wheels' DOFs and their columns' rows (:func:`_extent`); y_v: the vehicle's K_eff^-1 r_v. Plain
    arrays, not tuples: the loops below are the hot part of a step with many wheels, and numba
    reloads a tuple's array fields inside loops that store.
    The track's share of wheel j's row (16 products per pair) is summed only over the wheels k whose
    columns reach j's DOFs: for the others block_inverse holds zeros (its entries are 0 outside a
    column's window, :func:`_entry`), which would add exact zeros, so the skipped pairs change no
    bit. The loop over the pairs stays (w^2 comparisons and stores), with a small constant.
    """
    nw = N.shape[0]
    for j in range(nw):
        zr0, sr0, ncs = 0.0, 0.0, 0.0
        for a in range(4):
            d = dofs[j, a]
            zr0 += N[j, a] * u0[4 * j + a]
            sr0 += dN[j, a] * u0[4 * j + a]
            ncs += N[j, a] * _velocity_offset(c, us[d], vs[d], as_[d])
        for k in range(nw):
            gr, gs = 0.0, 0.0
            if extent[j, 1] >= extent[k, 2] and extent[j, 0] < extent[k, 3]:
                for a in range(4):
                    for e in range(4):
                        G = block_inverse[4 * j + a, 4 * k + e]
                        gr += N[j, a] * G * N[k, e]
                        gs += dN[j, a] * G * N[k, e]
            Dd[j, k] = -(Hw[j, k] + gr)
            Dv[j, k] = c.a1 * Dd[j, k] - speed * gs
        w = wheel_dof[j]
        zw0 = y_v[w]
        cw = _velocity_offset(c, uv[w], vv[w], av[w])
        d0[j] = zw0 - zr0 - eta[j]
        v0[j] = c.a1 * zw0 + cw - c.a1 * zr0 - ncs - speed * sr0 - eta_rate[j]


@numba.njit(cache=True)
def _extent(windows, slot, dofs, extent):
    """extent[k] = (lowest, highest) DOF under wheel k, then [lo, hi) spanning the windows of its columns (slot[4k:4k+4])."""
    for k in range(dofs.shape[0]):
        extent[k, 0], extent[k, 1] = dofs[k, 0], dofs[k, 0]
        extent[k, 2], extent[k, 3] = windows[slot[4 * k], 0], windows[slot[4 * k], 1]
        for a in range(1, 4):
            s = slot[4 * k + a]
            extent[k, 0], extent[k, 1] = min(extent[k, 0], dofs[k, a]), max(extent[k, 1], dofs[k, a])
            extent[k, 2], extent[k, 3] = min(extent[k, 2], windows[s, 0]), max(extent[k, 3], windows[s, 1])


@numba.njit(cache=True)
def _entry(columns, windows, s, i):
    """Row i of the cached column in slot s: stored from its window's start on, zero outside the window."""
    lo, hi = windows[s, 0], windows[s, 1]
    return columns[s, i - lo] if lo <= i < hi else 0.0


@numba.njit(cache=True)
def _gather(block, columns, windows, slot, flat, before):
    """block[p, q] = K_eff^-1[flat[p], flat[q]] from the cached columns (column q in slot[q], on its window), the rows
    and columns of the wheels whose DOFs differ from ``before`` (then ``before`` = flat).

    Only those: with many wheels one of them enters a new element almost every step, and the
    whole block's scattered reads would cost more than the step's back-substitution.
    """
    nq = flat.shape[0]
    for j in range(nq // 4):
        moved = False
        for a in range(4):
            moved = moved or flat[4 * j + a] != before[4 * j + a]
        if not moved:
            continue
        for p in range(4 * j, 4 * j + 4):
            for q in range(nq):
                block[p, q] = _entry(columns, windows, slot[q], flat[p])
                block[q, p] = _entry(columns, windows, slot[p], flat[q])
    before[:] = flat


@numba.njit(cache=True)
def _project(u0, columns, windows, slot, r):
    """u0[q] = (K_eff^-1 r)[flat[q]]: each cached column (symmetric K_eff) dotted with r on its window."""
    for q in range(u0.shape[0]):
        lo, hi = windows[slot[q], 0], windows[slot[q], 1]
        u0[q] = _dot(columns[slot[q], :hi - lo], r[lo:hi])


@numba.njit(cache=True)
def _support_rows(c, speed, supports, us, vs, as_, r_s, dofs, N, dN, wheels, d0, v0, Dd, Dv):
    """FastSolver._with_supports: the support contacts' unknowns after the first ``wheels`` of the Newton system.

    Compression of contact k with the track loaded by r_s alone: Z_k . r_s - gap_k; the
    wheel forces reach it through W = N Z at the wheels, the support forces through -S.
    """
    nc = supports.gap.shape[0]
    for k in range(nc):
        lo, hi = supports.windows[k, 0], supports.windows[k, 1]
        y = _dot(supports.Zt[k, lo:hi], r_s[lo:hi])
        upper, lower = supports.upper[k], supports.lower[k]
        rate = _velocity_offset(c, us[upper], vs[upper], as_[upper])
        if lower >= 0:
            rate -= _velocity_offset(c, us[lower], vs[lower], as_[lower])
        i = wheels + k
        d0[i], v0[i] = y - supports.gap[k], c.a1 * y + rate
        for e in range(nc):
            Dd[i, wheels + e], Dv[i, wheels + e] = -supports.S[k, e], -c.a1 * supports.S[k, e]
        for j in range(wheels):
            W, Ws = 0.0, 0.0
            for a in range(4):
                W += N[j, a] * supports.Zt[k, dofs[j, a]]
                Ws += dN[j, a] * supports.Zt[k, dofs[j, a]]
            Dd[j, i], Dv[j, i] = W, c.a1 * W + speed * Ws
            Dd[i, j], Dv[i, j] = W, c.a1 * W


@numba.njit(cache=True)
def _load_rail(r_s, dofs, N, R):
    """r_s += N R: the wheel forces on the rail DOFs under them."""
    for j in range(R.shape[0]):
        for a in range(4):
            r_s[dofs[j, a]] += N[j, a] * R[j]


@numba.njit(cache=True)
def _finish_step(model, state, r_s, r_v):
    """The step with its forces known: support forces on the track, back-substitution, Newmark update (r_v: the vehicle's history load).

    Returns False when the new state is not finite (it is advanced nonetheless, as Integrator.step).
    """
    c, ve, sup = model.coef, model.vehicle, model.supports
    R, F = state.R, state.F
    for k in range(F.shape[0]):
        r_s[sup.upper[k]] -= F[k]
        if sup.lower[k] >= 0:
            r_s[sup.lower[k]] += F[k]
    solve(model.factor, r_s)
    if state.uv.shape[0]:
        for j in range(R.shape[0]):
            r_v[ve.wheel_dof[j]] -= R[j]
        _advance(c, _matvec(ve.K_inv, r_v, ve.span), state.uv, state.vv, state.av)
    _advance(c, r_s, state.us, state.vs, state.as_)
    finite = True
    for j in range(R.shape[0]):
        finite = finite and math.isfinite(R[j])
    n = r_s.shape[0]
    for i in range(0, n, max(1, n // 64)):
        finite = finite and math.isfinite(r_s[i])
    return finite


@numba.njit(cache=True, nogil=True)
def run_block(first_step, model, state, cache, kin, every, buffer, iterations):
    """Advance ``len(kin.dofs)`` steps of FastSolver.step from step ``first_step``, recording every ``every``-th.

    The Newton unknowns are [R, F] (F alone under prescribed forces, nothing without
    hanging sleepers then); ``iterations[b]`` is its count, 0 when there was none.
    The wheels' rows come from the influence columns under the wheels (:func:`_influence`,
    their block gathered again only when a wheel entered a new element), the support
    contacts' rows after them (:func:`_support_rows`). Recorded rows go to ``buffer``
    (time, values, iterations), from its first row on.

    Returns (status, step, column solves, rows recorded, last |dR|); status is
    OK, DIVERGED (state advanced to the non-finite step), NEWTON or WIDER (state
    left at the step before). It runs without the GIL, so that the CLI's imports for
    writing the results go on beside it (``railvib.cli.WRITE_IMPORTS``).
    """
    c, law, ve = model.coef, model.contacts, model.vehicle
    R, F = state.R, state.F
    n, nq, nc = state.us.shape[0], 4 * R.shape[0], F.shape[0]
    m = 0 if law.prescribed else R.shape[0]  # wheel forces among the Newton unknowns [R, F]
    # scratch of the block; allocated here rather than once per run: measured no slower, and 0.5-1 us per
    # step faster on Table 1 than arrays made in Python (where they land in memory matters at this size)
    mpart, cpart, r_s = np.empty(n), np.empty(n), np.empty(n)
    slot, flat_before = np.empty(nq, dtype=np.int64), np.full(nq, -1, dtype=np.int64)
    block_inverse, u0 = np.empty((nq, nq)), np.empty(nq)  # K_eff^-1 between the DOFs under the wheels, K_eff^-1 r there
    extent = np.empty((R.shape[0], 4), dtype=np.int64)
    Dd, Dv = np.empty((m + nc, m + nc)), np.empty((m + nc, m + nc))
    d0, v0, P = np.empty(m + nc), np.empty(m + nc), np.empty(m + nc)
    solves, row = 0, 0
    for b in range(kin.dofs.shape[0]):
        step = first_step + b + 1
        dofs, N, dN = kin.dofs[b], kin.N[b], kin.dN[b]
        _history(c, model.track, state.us, state.vs, state.as_, mpart, cpart, r_s)
        r_v = _dense_history(c, ve.M, ve.C, ve.gravity, state.uv, state.vv, state.av, ve.span)
        if law.prescribed:
            R[:] = ve.static_load
            _load_rail(r_s, dofs, N, R)
        else:
            flat = dofs.ravel()
            solved, stored = _influence(model.factor, flat, step, cache, slot)
            solves += solved
            if not stored:  # nothing of the step is done yet: it is done again on the widened cache
                return WIDER, step, solves, row, 0.0
            _gather(block_inverse, cache.columns, cache.windows, slot, flat, flat_before)
            _extent(cache.windows, slot, dofs, extent)
            _project(u0, cache.columns, cache.windows, slot, r_s)
            _wheel_system(c, law.speed, dofs, N, dN, kin.eta[b], kin.eta_rate[b], u0, block_inverse, extent, ve.Hw, ve.wheel_dof,
                          _matvec(ve.K_inv, r_v, ve.span), state.us, state.vs, state.as_, state.uv, state.vv, state.av, d0, v0, Dd, Dv)
        # prescribed forces load the track before its supports are solved (PaperSolver._track_response)
        _support_rows(c, law.speed, model.supports, state.us, state.vs, state.as_, r_s, dofs, N, dN, m, d0, v0, Dd, Dv)
        iterations[b] = 0
        if m + nc:
            P[:m], P[m:] = R[:m], F
            count, change = _contact_newton(d0, v0, Dd, Dv, P, law, m)
            if count == 0:
                return NEWTON, step, solves, row, change
            iterations[b] = count
            F[:] = P[m:]
            if not law.prescribed:
                R[:] = P[:m]
                _load_rail(r_s, dofs, N, R)
        if not _finish_step(model, state, r_s, r_v):
            return DIVERGED, step, solves, row, 0.0
        if step % every == 0:
            buffer.time[row] = step * c.dt
            _observe(model.observation, state, buffer.values[row])
            buffer.iterations[row] = iterations[b]
            row += 1
    return OK, first_step + kin.dofs.shape[0], solves, row, 0.0
