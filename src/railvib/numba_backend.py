"""The numba backend: the fast solver's whole run in compiled blocks, and the data the kernels take.

:class:`NumbaFastSolver` is :class:`railvib.solvers.FastSolver` whose :meth:`~NumbaFastSolver.run`
hands blocks of steps to :func:`railvib.kernels.run_block`; its :meth:`step` is the
inherited NumPy step on the same skyline factor (:class:`SkylineCholesky`). What the
kernels take is passed as named tuples (numba types them by their fields): the
constant :class:`Model` (Newmark :class:`Coefficients`, the factor, :class:`TrackArrays`,
:class:`VehicleArrays`, the :class:`Contacts` laws, the hanging sleepers'
:class:`Supports`, the outputs' operator flattened by ``Observation.flat``), the
:class:`StateArrays` advanced in place, the :class:`ColumnCache` of K_eff^-1 columns,
the :class:`Steps` kinematics of a block and the :class:`Buffer` of recorded rows.

The compiled functions live in :mod:`railvib.kernels` alone: numba's cache is keyed
on the file a function is defined in, so a kernel must call nothing compiled from
another file (a stale cache could hide a change there). This module compiles nothing.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from numba.core import caching

from . import contact, kernels, newmark, solvers
from .outputs import COMPONENTS, Observation

def compiled(kernel, *args):
    """``kernel(*args)``; if numba's cache, written by another version of railvib, names a type or module this one
    has no more (numba raises from unpickling its index), the cache of every kernel is cleared and compiled afresh."""
    try:
        return kernel(*args)
    except (AttributeError, ModuleNotFoundError) as exc:
        if not any(caching.__file__ == frame.filename for frame in traceback.extract_tb(exc.__traceback__)):
            raise
        for dispatcher in vars(kernels).values():
            if isinstance(getattr(dispatcher, "_cache", None), caching.FunctionCache):
                dispatcher._cache.flush()
        return kernel(*args)


BLOCK_VALUES = 1 << 14
"""Per-wheel kinematic values (steps x wheels) computed in NumPy at once: bounds the memory of a block."""

COLUMN_BYTES = 64 << 20
"""Memory for cached influence columns of K_eff^-1 [bytes] (64 MiB = 67 MB). Each column is stored on its window only
(the rows where it is not negligible, :func:`railvib.kernels._column`), in slots an eighth wider than the widest probed
(:data:`PROBED`): 871 rows (7.0 kB) on Table 1's track at dt = 6e-5 s, whatever the track's length, where a whole column
grows with it. With no more slots than rail DOFs (w and theta) this holds every column a train on the window needs, which
on uniform track are the same at every shift: Case 1's car on its 99-sleeper line 2 974 slots (21 MB, 2 746 used); 8 cars
on their 289-sleeper window 8 674 slots (60 MB, 4 816 used: 34 MB touched); 12 cars on 418 sleepers the cap's 9 631
slots (7 204 used: 50 MB). Whole columns of those 8 and 12 cars would take 356 and 766 MB. Wider columns (a longer time
step) get fewer slots, whole ones (seeded from the NumPy step) as many as fit."""

PROBED = 32
"""Rail DOFs at the middle of the track whose columns are solved to size the cache's slots (:meth:`NumbaFastSolver._widest`)."""


class Skyline(NamedTuple):
    """The arrays of a :class:`SkylineCholesky`, as the kernels take them."""

    first: np.ndarray
    start: np.ndarray
    values: np.ndarray
    inverse_diagonal: np.ndarray
    short: np.ndarray
    padded: np.ndarray


@dataclass(frozen=True)
class SkylineCholesky:
    """Cholesky factor ``K = L L^T`` in row-envelope (skyline) storage, its short rows also at a fixed width.

    The short rows (87 % on Table 1: most rows reach back one rail node, 2 or 3 columns) are
    swept at one fixed width, with zeros in front: a loop whose length never changes is
    predicted, one whose length changes from row to row mispredicts its branch at almost
    every row, and that, not the arithmetic, was most of a sweep (0.37-0.51 of the time per
    solve with the short rows padded, on Table 1 and on an 8-car window, pairs in one process). The
    zeros add exact zeros, so a finite solution is the same to the bit (but for the sign of an exact zero).

    Attributes:
        first: (n,) column of the first stored entry of each row of L.
        start: (n + 1,) offset of each row's entries in ``values``.
        values: L[i, first[i]:i] for every row i, one row after the other.
        inverse_diagonal: (n,) 1 / L[i, i].
        short: (n,) whether row i is also in ``padded``: i - first[i] <= kernels.PADDED <= i.
        padded: (n, kernels.PADDED) L[i, i - kernels.PADDED:i] of the short rows (zeros before first[i]), zeros elsewhere.
    """

    first: np.ndarray
    start: np.ndarray
    values: np.ndarray
    inverse_diagonal: np.ndarray
    short: np.ndarray
    padded: np.ndarray

    @classmethod
    def of(cls, A: sp.spmatrix) -> SkylineCholesky:
        return cls.from_banded(newmark.BandedCholesky.of(A))

    @classmethod
    def from_banded(cls, banded: newmark.BandedCholesky) -> SkylineCholesky:
        """The same factor, from LAPACK lower banded storage ``ab[i - j, j] = L[i, j]``."""
        ab = banded.factor
        n = ab.shape[1]
        k, j = np.nonzero(ab)
        first = np.arange(n)
        np.minimum.at(first, k + j, j)
        lengths = np.arange(n) - first
        start = np.concatenate([[0], np.cumsum(lengths)])
        rows = np.repeat(np.arange(n), lengths)
        cols = np.arange(start[-1]) - start[rows] + first[rows]
        values = ab[rows - cols, cols]
        short = (lengths <= kernels.PADDED) & (np.arange(n) >= kernels.PADDED)
        padded = np.zeros((n, kernels.PADDED))
        entries = short[rows]
        padded[rows[entries], cols[entries] - rows[entries] + kernels.PADDED] = values[entries]
        return cls(first, start, values, 1.0 / ab[0], short, padded)

    @property
    def arrays(self) -> Skyline:
        return Skyline(self.first, self.start, self.values, self.inverse_diagonal, self.short, self.padded)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """K^-1 b."""
        x = np.array(b, dtype=float)
        compiled(kernels.solve, self.arrays, x)
        return x


class Coefficients(NamedTuple):
    """The Newmark scheme's numbers (:class:`railvib.newmark.Scheme`): a0..a5, dt [s], gamma, and the
    velocity offset's factors on v and a (``1 - gamma/beta``, ``dt (1 - gamma/(2 beta))``)."""

    a0: float
    a1: float
    a2: float
    a3: float
    a4: float
    a5: float
    dt: float
    gamma: float
    on_velocity: float
    on_acceleration: float

    @classmethod
    def of(cls, s: newmark.Scheme) -> Coefficients:
        return cls(s.a0, s.a1, s.a2, s.a3, s.a4, s.a5, s.dt, s.gamma, 1.0 - s.gamma / s.beta, s.dt * (1.0 - 0.5 * s.gamma / s.beta))


class Rows(NamedTuple):
    """A sparse matrix by its non-empty rows only: ``rows`` (their numbers), then CSR arrays of those rows."""

    rows: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray

    @classmethod
    def of(cls, A: sp.spmatrix) -> Rows:
        A = sp.csr_matrix(A)
        rows = np.flatnonzero(np.diff(A.indptr))
        return cls(rows.astype(np.int64), np.append(A.indptr[rows], A.indptr[-1]).astype(np.int64), A.indices.astype(np.int64),
                   A.data.astype(float))


class TrackArrays(NamedTuple):
    """Track matrices: the lumped mass's diagonal (empty if consistent), M and C by rows, the weight q [N]."""

    mdiag: np.ndarray
    M: Rows
    C: Rows
    gravity: np.ndarray


class VehicleArrays(NamedTuple):
    """The vehicle's dense M, C, K_eff^-1 and weights, its wheel DOFs, K_eff^-1 between the wheels, the static loads [N],
    and each row's columns [lo, hi) spanning the non-zero entries of M, C and K_eff^-1 (:func:`row_spans`)."""

    M: np.ndarray
    C: np.ndarray
    K_inv: np.ndarray
    gravity: np.ndarray
    wheel_dof: np.ndarray
    Hw: np.ndarray
    static_load: np.ndarray
    span: np.ndarray


def row_spans(*matrices: np.ndarray) -> np.ndarray:
    """(n, 2) [lo, hi) of each row: the columns from the first to the last non-zero entry of that row in any matrix.

    A train's cars share no DOF, so its matrices are block diagonal, ten columns a row in 80 on 8 cars: the products
    over the spans skip the zeros (exact zeros, so the sums are the same to the bit) and grow with the cars instead of
    their square. An empty row gets an empty span.
    """
    nonzero = np.logical_or.reduce([np.asarray(A) != 0 for A in matrices])
    columns = np.arange(nonzero.shape[1])
    lo = np.where(nonzero, columns, nonzero.shape[1]).min(axis=1, initial=nonzero.shape[1])
    hi = np.where(nonzero, columns + 1, 0).max(axis=1, initial=0)
    return np.stack([np.minimum(lo, hi), hi], axis=1).astype(np.int64)


class Contacts(NamedTuple):
    """The contact laws and their Newton: Hertz K_h [N/m^1.5], C_h [N s/m], the damping onset [m], the support
    contacts' k [N/m] and c [N s/m], the speed [m/s], the convergence scale [N], the limits, prescribed loads or not."""

    hertz: float
    damping: float
    onset: float
    support_stiffness: np.ndarray
    support_damping: np.ndarray
    speed: float
    scale: float
    max_iterations: int
    backtracks: int
    prescribed: bool


class Supports(NamedTuple):
    """Support contacts (newmark.support_columns): upper DOF, lower DOF or -1, gap [m], Z^T rows, their windows, S = E Z."""

    upper: np.ndarray
    lower: np.ndarray
    gap: np.ndarray
    Zt: np.ndarray
    windows: np.ndarray
    S: np.ndarray


class Model(NamedTuple):
    """Everything constant over a run."""

    coef: Coefficients
    factor: Skyline
    track: TrackArrays
    vehicle: VehicleArrays
    contacts: Contacts
    supports: Supports
    observation: tuple  # Observation.flat(): indptr, component, column, data


StateArrays = NamedTuple("StateArrays", [(name, np.ndarray) for name in COMPONENTS])
"""newmark.State's arrays by the names of :data:`railvib.outputs.COMPONENTS`, in that order (advanced in place)."""


def state_arrays(state: newmark.State) -> StateArrays:
    return StateArrays(*(getattr(state, name) for name in COMPONENTS))


class ColumnCache(NamedTuple):
    """Cached columns of K_eff^-1: slot -> DOF, DOF -> slot, the last step each slot was wanted, the columns on their
    windows (slot s holds rows [lo, hi) of its column in columns[s, :hi - lo], zero elsewhere), those windows [lo, hi),
    the half bandwidth; the whole column being solved and its window."""

    slot_dof: np.ndarray
    slot_of: np.ndarray
    last_used: np.ndarray
    columns: np.ndarray
    windows: np.ndarray
    reach: int
    solving: np.ndarray
    solving_window: np.ndarray


class Steps(NamedTuple):
    """Contact kinematics of a block of steps: element DOFs, N, dN (steps, w, 4); eta [m], its rate [m/s] (steps, w)."""

    dofs: np.ndarray
    N: np.ndarray
    dN: np.ndarray
    eta: np.ndarray
    eta_rate: np.ndarray


class Buffer(NamedTuple):
    """Recorded rows of a block: time [s], the stacked outputs, the step's iteration count."""

    time: np.ndarray
    values: np.ndarray
    iterations: np.ndarray


class NumbaFastSolver(solvers.FastSolver):
    """FastSolver on a skyline factor, whose :meth:`run` does many steps in one compiled call.

    :meth:`step` is the inherited NumPy step (on the same factor); :meth:`run`
    gives the same results without the per-step Python overhead.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._cache: ColumnCache | None = None

    def run(self, steps: int, every: int, sink: newmark.Sink, progress: newmark.Progress | None = None) -> None:
        """Advance ``steps`` steps, recording every ``every``-th into ``sink`` block by block; ``progress(done, steps)`` after each.

        Raises:
            newmark.SolverError: the solution diverged or the contact Newton did not converge.
        """
        st, ve = self.state, self.problem.vehicle
        st.R, st.F = np.array(st.R, dtype=float), np.array(st.F, dtype=float)
        state = state_arrays(st)
        if self._cache is None:  # kept across calls: a run in pieces (a travelling window) solves each column once
            self._cache = self._column_cache()
        model, cache = self._model(sink.observation), self._cache
        block = max(1, BLOCK_VALUES // max(ve.nwheels, 1))
        done = 0
        try:
            while done < steps:
                count = min(block, steps - done)
                iterations = np.zeros(count, dtype=np.int64)
                buffer = Buffer(*sink.reserve((self.step_index + count) // every - self.step_index // every))
                status, step, solves, rows, change = compiled(
                    kernels.run_block, self.step_index, model, state, cache, self._steps(self.step_index, count), every, buffer, iterations)
                sink.commit(rows)
                self.stats.column_solves += solves
                finished = step - self.step_index - (status in (kernels.NEWTON, kernels.WIDER))
                if not ve.prescribed or len(st.F):
                    self.stats.iterations.extend(iterations[:finished].tolist())
                self.step_index += finished
                if status == kernels.DIVERGED:
                    raise newmark.SolverError(self.step_index, self.t, "the solution is not finite (diverged)")
                if status == kernels.NEWTON:
                    what = "support contact" if ve.prescribed else "contact"
                    raise self._error(f"{what} Newton iteration did not converge in {self.max_iterations} iterations (|dR| = {change:.3g} N)")
                if status == kernels.WIDER:
                    self._cache = cache = self._widened(cache)
                done += finished
                if progress is not None:
                    progress(done, steps)
        finally:
            self._columns = {int(d): _whole(cache, k) for k, d in enumerate(cache.slot_dof) if d >= 0 and cache.last_used[k] == self.step_index}

    def _model(self, observation: Observation) -> Model:
        """The kernel's constant inputs."""
        p, ve, tr = self.problem, self.problem.vehicle, self.problem.track
        lumped = isinstance(self._Ms, np.ndarray)
        track = TrackArrays(self._Ms if lumped else np.zeros(0), Rows.of(sp.csr_matrix((tr.ndof, tr.ndof)) if lumped else self._Ms),
                            Rows.of(self._Cs), tr.gravity)
        dense = [np.ascontiguousarray(A, dtype=float) for A in (ve.M, ve.C, self._Kv_inv, ve.gravity)]
        vehicle = VehicleArrays(*dense, ve.wheel_dof.astype(np.int64), np.ascontiguousarray(self._Hw), np.asarray(ve.static_load, dtype=float),
                                row_spans(*dense[:3]))
        sc = tr.support_contacts
        contacts = Contacts(float(p.hertz), float(p.contact_damping), float(contact.DAMPING_ONSET), sc.stiffness.astype(float),
                            sc.damping.astype(float), float(p.speed), self.tolerance * max(self._load_scale, 1.0), int(self.max_iterations),
                            int(newmark.BACKTRACKS), bool(ve.prescribed))
        return Model(Coefficients.of(self.scheme), self._factor.arrays, track, vehicle, contacts, self._supports(),
                     observation.flat())

    def _supports(self) -> Supports:
        """The support contacts' arrays (newmark.support_columns).

        Z = K_eff^-1 E^T decays along the track as the wheels' columns do: each row of Z^T
        is kept only on the window where it is not below kernels.NEGLIGIBLE times its peak.
        """
        sc = self.problem.track.support_contacts
        Zt = np.ascontiguousarray(self._Z.T, dtype=float)
        windows = np.zeros((len(sc), 2), dtype=np.int64)
        for c, z in enumerate(Zt):
            kept = np.flatnonzero(np.abs(z) > kernels.NEGLIGIBLE * np.abs(z).max())
            windows[c] = kept[0], kept[-1] + 1
        return Supports(sc.upper.astype(np.int64), sc.lower.astype(np.int64), sc.gap.astype(float), Zt, windows,
                        np.ascontiguousarray(self._S, dtype=float))

    def _column_cache(self) -> ColumnCache:
        """The cache of K_eff^-1 columns, seeded from the NumPy cache (whole columns: then its slots are whole columns too)."""
        n = self.problem.track.ndof
        cache = self._empty_cache(n if self._columns else self._widest())
        for slot, (dof, column) in enumerate(self._columns.items()):
            cache.slot_dof[slot], cache.slot_of[dof] = dof, slot
            cache.columns[slot], cache.windows[slot] = column, (0, n)
        return cache

    def _empty_cache(self, widest: int) -> ColumnCache:
        """An empty cache for columns of up to ``widest`` rows: slots an eighth wider, as the columns elsewhere on the track
        may be a little wider (on Table 1 a zone's, 777 rows against 775); at least the 4 w columns a step needs, up to
        COLUMN_BYTES, but no more than one per rail DOF."""
        tr = self.problem.track
        n, wanted = tr.ndof, 4 * self.problem.vehicle.nwheels
        width = min(n, widest + widest // 8)
        slots = max(wanted, min(COLUMN_BYTES // (8 * width), len(tr.w_dof) + len(tr.theta_dof)))
        unused = np.full(slots, -1, dtype=np.int64)
        return ColumnCache(unused, np.full(n, -1, dtype=np.int64), unused.copy(), np.zeros((slots, width)), np.zeros((slots, 2), dtype=np.int64),
                           self._reach(), np.zeros(n), np.zeros(2, dtype=np.int64))

    def _reach(self) -> int:
        """The factor's half bandwidth [rows]."""
        return int(np.max(np.arange(self.problem.track.ndof) - self._factor.first))

    def _widest(self) -> int:
        """The widest window [rows] of the columns of the :data:`PROBED` rail DOFs at the middle of the track."""
        tr, f, reach = self.problem.track, self._factor.arrays, self._reach()
        rail = np.sort(np.concatenate([tr.w_dof, tr.theta_dof]))
        middle = max(0, (len(rail) - PROBED) // 2)
        column, window = np.zeros(tr.ndof), np.zeros(2, dtype=np.int64)
        widest = 0
        for dof in rail[middle:middle + PROBED]:
            compiled(kernels._column, f, reach, int(dof), column, window)
            widest = max(widest, int(window[1] - window[0]))
        return widest

    def _widened(self, cache: ColumnCache) -> ColumnCache:
        """The cache with slots for the column that did not fit (its window in ``cache.solving_window``), keeping the most
        recently used columns that the wider slots leave room for."""
        lo, hi = cache.solving_window
        wider = self._empty_cache(int(hi - lo))
        kept = np.argsort(cache.last_used, kind="stable")[::-1][:len(wider.slot_dof)]
        kept = kept[cache.slot_dof[kept] >= 0]
        k = len(kept)
        wider.columns[:k, :cache.columns.shape[1]] = cache.columns[kept]
        for name in ("windows", "last_used", "slot_dof"):
            getattr(wider, name)[:k] = getattr(cache, name)[kept]
        wider.slot_of[wider.slot_dof[:k]] = np.arange(k)
        return wider

    def _steps(self, start: int, count: int) -> Steps:
        """The contact kinematics of steps start+1 ... start+count."""
        p, nw = self.problem, self.problem.vehicle.nwheels
        t = np.arange(start, start + count) * self.scheme.dt + self.scheme.dt  # as Integrator: t + dt
        dofs, N, dN = p.track.rail_shapes(p.wheel_positions(t[:, None]).ravel())
        eta, eta_rate = p.irregularity(np.arange(start + 1, start + count + 1))
        shape = (count, nw, 4)
        return Steps(dofs.astype(np.int64).reshape(shape), N.reshape(shape), dN.reshape(shape), eta, eta_rate)


def _whole(cache: ColumnCache, slot: int) -> np.ndarray:
    """The whole column in ``slot`` of the cache (zero outside its window)."""
    lo, hi = cache.windows[slot]
    column = np.zeros(len(cache.slot_of))
    column[lo:hi] = cache.columns[slot, :hi - lo]
    return column


BACKEND = solvers.Backend(SkylineCholesky.of, {"fast": NumbaFastSolver, "paper": solvers.PaperSolver})
"""simulation.backend = 'numba': the skyline factor; the fast solver's whole run compiled, the paper's scheme on skyline solves."""
