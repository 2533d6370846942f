"""Assembly of a track from its parts: nodes, beams and spring-damper links; no physics here.

A track model is a list of :class:`Nodes` (one set per layer: rail nodes, sleepers,
ballast blocks, slab nodes...), :class:`Beam` elements along a set of nodes, and
:class:`Links` (spring-dampers between nodes of two sets, or from a set to the fixed
ground). :func:`assemble` numbers every DOF along the track, by position and then
top-down (so the matrices stay narrow-banded whatever the layers), and sums the
element matrices into sparse M, C, K, the hysteretic stiffness K_loss (the loss
factors, frequency domain only), the frequency domain's viscous damping, the weight
load and the force operators of every link. The layers (:mod:`railvib.layers`)
say what the parts are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from . import beam
from .config import GRAVITY


@dataclass(frozen=True)
class Nodes:
    """The nodes of one layer.

    Attributes:
        name: the layer's name ('rail', 'sleeper', 'ballast', 'slab', ...).
        x: positions along the track [m].
        mass: lumped translational mass of each node [kg] (beam nodes: 0, their mass is the beam's).
        rotation: True for beam nodes: a rotation DOF [rad] after each displacement DOF [m].
    """

    name: str
    x: np.ndarray
    mass: np.ndarray
    rotation: bool = False


@dataclass(frozen=True)
class Beam:
    """Timoshenko elements between consecutive nodes ``first[e]``, ``first[e] + 1`` of a node set.

    Attributes:
        nodes: the node set's name.
        first: first node of each element (a free joint is an element left out).
        sections: one :class:`railvib.beam.Section` per element.
        mass_matrix: 'lumped' or 'consistent'.
        loss_factor: hysteretic loss factor of each element's stiffness [-] (frequency domain).
        foundation_stiffness, foundation_damping: a continuous elastic layer under each element
            [N/m per m, N s/m per m] (zeros: none), to the ground.
        foundation_loss: its loss factor [-], or NaN for its viscous damping in the frequency domain too.
        foundation_support: the support each node's share of the layer's force belongs to (its nodal rows are summed
            per support; the support's position is the centroid of its nodes).
    """

    nodes: str
    first: np.ndarray
    sections: tuple[beam.Section, ...]
    mass_matrix: str
    loss_factor: np.ndarray
    foundation_stiffness: np.ndarray
    foundation_damping: np.ndarray
    foundation_loss: float = float("nan")
    foundation_support: np.ndarray | None = None


@dataclass(frozen=True)
class Links:
    """Spring-dampers between node ``upper[j]`` of one set and node ``lower[j]`` of another (``lower_set`` None: the ground).

    Attributes:
        name: what they are ('pad', 'ballast', 'subgrade', 'bearing', ...).
        upper_set, upper: the upper nodes.
        lower_set, lower: the lower nodes (ignored for the ground).
        stiffness, damping: k [N/m], c [N s/m] of each link.
        loss: loss factor of each [-]; NaN keeps the viscous damping in the frequency domain too.
        group: the support each link belongs to (links of one rail seat share a group), for forces per support.
        gap: NaN for bonded links; a one-sided contact's gap [m] otherwise (left out of K and C, see
            :class:`SupportContacts`).
    """

    name: str
    upper_set: str
    upper: np.ndarray
    lower_set: str | None
    lower: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    loss: np.ndarray
    group: np.ndarray
    gap: np.ndarray | None = None

    @property
    def bonded(self) -> np.ndarray:
        return np.ones(len(self.upper), dtype=bool) if self.gap is None else np.isnan(self.gap)


@dataclass(frozen=True)
class Parts:
    """A track's parts, top layer first."""

    nodes: tuple[Nodes, ...]
    beams: tuple[Beam, ...] = ()
    links: tuple[Links, ...] = ()


@dataclass(frozen=True)
class Force:
    """The force in a layer's links, per support: ``K u + C v`` (+ ``P F`` for one-sided contacts) [N], compression positive.

    Attributes:
        x: position of each support [m].
        K, C: (supports, ndof) sparse operators on displacements and velocities.
        P: (supports, contacts) on the one-sided contacts' forces.
    """

    x: np.ndarray
    K: sp.csr_matrix
    C: sp.csr_matrix
    P: sp.csr_matrix


@dataclass(frozen=True)
class SupportContacts:
    """The one-sided contacts (hanging sleepers on their ballast), one entry each.

    Compression ``delta = u[upper] - u[lower] - gap`` (displacements positive
    downward; ``u[lower]`` = 0 for the ground); the contact pushes the upper node up
    and the lower one down with ``k delta + c d(delta)/dt`` while that is positive
    (``contact.one_sided``).

    Attributes:
        sleeper: the support (sleeper, 0-based) of each contact.
        upper: DOF above the gap.
        lower: DOF below, -1 for ground.
        stiffness, damping: k [N/m], c [N s/m].
        gap: [m].
    """

    sleeper: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gap: np.ndarray

    def __len__(self) -> int:
        return len(self.sleeper)

    def operator(self, ndof: int) -> sp.csr_matrix:
        """Sparse (h, ndof) E with ``E u + gap`` = u[upper] - u[lower]; the contact forces load the track with ``-E^T F``."""
        return _difference(self.upper, self.lower, ndof)


@dataclass(frozen=True)
class Assembled:
    """The assembled track.

    Attributes:
        dofs: per node set, the displacement DOF of each node.
        rotations: per beam node set, the rotation DOF of each node.
        node_x: per node set, the positions of its nodes [m].
        M, C, K: sparse mass [kg], damping [N s/m] and stiffness [N/m] matrices (CSR).
        K_loss: hysteretic stiffness (sum of eta k), the imaginary part of the frequency domain's stiffness [N/m].
        C_frequency: the viscous damping the frequency domain keeps (links with a loss factor left out) [N s/m].
        gravity: weight load vector q [N].
        forces: per link name, the force per support (:class:`Force`); 'ground' sums everything into the fixed ground.
        support_contacts: the one-sided contacts (left out of K and C).
    """

    dofs: dict[str, np.ndarray]
    rotations: dict[str, np.ndarray]
    node_x: dict[str, np.ndarray]
    M: sp.csr_matrix
    C: sp.csr_matrix
    K: sp.csr_matrix
    K_loss: sp.csr_matrix
    C_frequency: sp.csr_matrix
    gravity: np.ndarray
    forces: dict[str, Force]
    support_contacts: SupportContacts

    @property
    def ndof(self) -> int:
        return self.K.shape[0]


def numbering(nodes: tuple[Nodes, ...]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], int]:
    """DOFs along the track: nodes by position (within 1e-9 m), then top-down by layer; a beam node's rotation after its displacement.

    Returns (displacement DOFs per set, rotation DOFs per beam set, number of DOFs).
    """
    key_x = np.concatenate([np.round(n.x * 1e9) for n in nodes])
    depth = np.concatenate([np.full(len(n.x), i) for i, n in enumerate(nodes)])
    order = np.lexsort((depth, key_x))
    width = np.concatenate([np.full(len(n.x), 2 if n.rotation else 1) for n in nodes])
    start = np.empty(len(order), dtype=int)
    start[order] = np.concatenate([[0], np.cumsum(width[order])[:-1]])
    stops = np.cumsum([0, *(len(n.x) for n in nodes)])
    dofs = {n.name: start[a:b] for n, a, b in zip(nodes, stops[:-1], stops[1:])}
    rotations = {n.name: start[a:b] + 1 for n, a, b in zip(nodes, stops[:-1], stops[1:]) if n.rotation}
    return dofs, rotations, int(width.sum())


def blocks(n: int, dofs: np.ndarray, mats: np.ndarray) -> sp.csr_matrix:
    """The (n, n) sum of element matrices ``mats[e]`` (k x k) placed at DOFs ``dofs[e]`` (k)."""
    k = dofs.shape[1]
    rows, cols = np.repeat(dofs, k, axis=1).ravel(), np.tile(dofs, (1, k)).ravel()
    return sp.coo_matrix((mats.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def _pairs(n: int, a: np.ndarray, b: np.ndarray, value: np.ndarray) -> sp.csr_matrix:
    """Springs (or dampers) of the given values between DOFs a and b; b < 0 is the ground."""
    ground = b < 0
    pair = blocks(n, np.stack([a[~ground], b[~ground]], axis=1), value[~ground, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]]))
    return pair + blocks(n, a[ground, None], value[ground, None, None])


def _link_dofs(link: Links, dofs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    upper = dofs[link.upper_set][link.upper]
    lower = dofs[link.lower_set][link.lower] if link.lower_set is not None else np.full(len(link.upper), -1)
    return upper, lower


def _element_dofs(b: Beam, dofs: dict[str, np.ndarray], rotations: dict[str, np.ndarray]) -> np.ndarray:
    w, t = dofs[b.nodes], rotations[b.nodes]
    return np.stack([w[b.first], t[b.first], w[b.first + 1], t[b.first + 1]], axis=1)


def _foundation(section: beam.Section, length: float, per_metre: float) -> np.ndarray:
    """Consistent 4x4 matrix of a continuous spring (or damper) layer ``per_metre`` [N/m per m] under one element:
    the integral of per_metre N^T N over its length (4-point Gauss, exact for the cubic shape functions)."""
    xi, weight = np.polynomial.legendre.leggauss(4)
    N, _ = beam.shape_functions(0.5 * (xi + 1.0), length, section.phi(length))
    return per_metre * 0.5 * length * np.einsum("g,ga,gb->ab", weight, N, N)


def assemble(parts: Parts) -> Assembled:
    """Number the DOFs along the track and sum every part into the track's matrices and force operators."""
    dofs, rotations, n = numbering(parts.nodes)
    x_of = {s.name: s.x for s in parts.nodes}
    zero = sp.csr_matrix((n, n))
    M, C, K, K_loss, C_frequency = zero, zero, zero, zero, zero
    forces: dict[str, list] = {}
    for b in parts.beams:
        edofs = _element_dofs(b, dofs, rotations)
        x = x_of[b.nodes]
        lengths = x[b.first + 1] - x[b.first]
        masses = beam.lumped_masses if b.mass_matrix == "lumped" else beam.consistent_masses
        Ke = beam.stiffnesses(b.sections, lengths)
        K = K + blocks(n, edofs, Ke)
        K_loss = K_loss + blocks(n, edofs, b.loss_factor[:, None, None] * Ke)
        M = M + blocks(n, edofs, masses(b.sections, lengths))
        if np.any(b.foundation_stiffness) or np.any(b.foundation_damping):
            Kf = blocks(n, edofs, np.array([_foundation(s, L, k) for s, L, k in zip(b.sections, lengths, b.foundation_stiffness)]))
            Cf = blocks(n, edofs, np.array([_foundation(s, L, c) for s, L, c in zip(b.sections, lengths, b.foundation_damping)]))
            K, C = K + Kf, C + Cf
            if np.isnan(b.foundation_loss):
                C_frequency = C_frequency + Cf
            else:
                K_loss = K_loss + b.foundation_loss * Kf
            groups, row = np.unique(b.foundation_support, return_inverse=True)
            S = sp.csr_matrix((np.ones(len(row)), (row, np.arange(len(row)))), shape=(len(groups), len(row)))
            w = dofs[b.nodes]
            none = np.zeros(0, dtype=int)
            forces.setdefault("ground", []).append((np.bincount(row, x) / np.bincount(row), S @ Kf[w], S @ Cf[w], none, none))
    contacts: list[tuple] = []
    for link in parts.links:
        upper, lower = _link_dofs(link, dofs)
        bonded = link.bonded
        k, c = np.where(bonded, link.stiffness, 0.0), np.where(bonded, link.damping, 0.0)
        viscous = np.isnan(link.loss)
        K = K + _pairs(n, upper, lower, k)
        C = C + _pairs(n, upper, lower, c)
        C_frequency = C_frequency + _pairs(n, upper, lower, np.where(viscous, c, 0.0))
        K_loss = K_loss + _pairs(n, upper, lower, np.where(viscous, 0.0, link.loss * k))
        groups, row = np.unique(link.group, return_inverse=True)
        x = x_of[link.upper_set][link.upper]
        S = sp.csr_matrix((np.ones(len(row)), (row, np.arange(len(row)))), shape=(len(groups), len(row)))
        E = _difference(upper, lower, n)
        hanging = np.flatnonzero(~bonded)
        piece = (np.bincount(row, x) / np.bincount(row), S @ sp.diags(k) @ E, S @ sp.diags(c) @ E, row[hanging], len(contacts) + np.arange(len(hanging)))
        forces.setdefault(link.name, []).append(piece)
        if link.lower_set is None:
            forces.setdefault("ground", []).append(piece)
        contacts.extend((int(link.group[j]), int(upper[j]), int(lower[j]), float(link.stiffness[j]), float(link.damping[j]), float(link.gap[j]))
                        for j in hanging)
    columns = list(zip(*contacts)) if contacts else [()] * 6
    support = SupportContacts(*(np.array(v, dtype=t) for v, t in zip(columns, (int, int, int, float, float, float))))
    vertical = np.zeros(n)
    for s in parts.nodes:
        vertical[dofs[s.name]] = 1.0
    M = M + blocks(n, np.concatenate([dofs[s.name] for s in parts.nodes])[:, None],
                   np.concatenate([s.mass for s in parts.nodes])[:, None, None])
    # A rigid vertical translation is interpolated exactly by both mass matrices,
    # so M @ r is the work-equivalent weight of every part.
    gravity = GRAVITY * (M @ vertical)
    return Assembled(dofs, rotations, x_of, M.tocsr(), C.tocsr(), K.tocsr(), K_loss.tocsr(), C_frequency.tocsr(), gravity,
                     {name: _stack(entries, len(support)) for name, entries in forces.items()}, support)


def _difference(upper: np.ndarray, lower: np.ndarray, n: int) -> sp.csr_matrix:
    """(links, n) operator u[upper] - u[lower] (lower < 0: the ground)."""
    rows = np.arange(len(upper))
    ground = lower < 0
    data = np.concatenate([np.ones(len(upper)), -np.ones(int(np.sum(~ground)))])
    return sp.csr_matrix((data, (np.concatenate([rows, rows[~ground]]), np.concatenate([upper, lower[~ground]]))), shape=(len(upper), n))


def _stack(pieces: list, contacts: int) -> Force:
    """One :class:`Force` from the pieces of every part that loads a layer (or the ground): (x, K rows, C rows,
    rows of the one-sided contacts among them, their contact numbers)."""
    offsets = np.cumsum([0, *(len(p[0]) for p in pieces)])
    rows = np.concatenate([p[3] + o for p, o in zip(pieces, offsets)])
    columns = np.concatenate([p[4] for p in pieces])
    P = sp.csr_matrix((np.ones(len(rows)), (rows, columns)), shape=(offsets[-1], contacts))
    return Force(np.concatenate([p[0] for p in pieces]), _pruned(sp.vstack([p[1] for p in pieces], format="csr")),
                 _pruned(sp.vstack([p[2] for p in pieces], format="csr")), P)


def _pruned(A: sp.csr_matrix) -> sp.csr_matrix:
    """A without the entries below 1e-14 of its largest: what is left of sums that cancel (a continuous layer's rows
    summed over a support cancel on its inner nodes' rotations), below any rounding of the force they feed."""
    A = A.copy()
    A.data[np.abs(A.data) < 1e-14 * np.abs(A.data).max(initial=0.0)] = 0.0
    A.eliminate_zeros()
    return A
