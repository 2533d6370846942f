"""Two-node Timoshenko beam element (vertical displacement w and rotation theta per node).

The element uses the interdependent interpolation of Friedman & Kosmatka (1993):
cubic w and quadratic theta, tied by the shear parameter

    Phi = 12 E I / (kappa G A L^2),

which makes the stiffness matrix exact for a beam loaded only at its nodes
(no shear locking). Element DOFs are ``(w1, theta1, w2, theta2)`` with w
positive downward and theta = dw/dx for Phi = 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)


@dataclass(frozen=True)
class Section:
    """Beam section properties.

    Attributes:
        EI: bending stiffness [N m^2].
        kGA: shear stiffness kappa G A [N].
        rhoA: mass per unit length [kg/m].
        rhoI: rotary inertia per unit length [kg m].
    """

    EI: float
    kGA: float
    rhoA: float
    rhoI: float

    def phi(self, length: float) -> float:
        """Shear parameter Phi of an element of the given length [m]."""
        return shear_parameter(self.EI, self.kGA, length**2)


def shear_parameter(EI, kGA, length_squared):
    """Phi = 12 EI / (kappa G A L^2) [-] from EI [N m^2], kGA [N] and L^2 [m^2] (floats or arrays)."""
    return 12.0 * EI / (kGA * length_squared)


def stiffness(section: Section, length: float) -> np.ndarray:
    """Exact 4x4 Timoshenko element stiffness matrix [N/m, N, N m]."""
    return stiffnesses((section,), np.array([length], dtype=float))[0]


def stiffnesses(sections: Sequence[Section], lengths: np.ndarray) -> np.ndarray:
    """:func:`stiffness` of each element (its section, its length [m]) at once, shape (e, 4, 4).

    The powers of L are C's ``pow`` (as Python's and NumPy's scalar ``**``): NumPy's vectorised power rounds some
    of them differently, and assembled tracks keep their matrices to the bit."""
    L = np.asarray(lengths, dtype=float)
    EI, kGA = (np.array([getattr(s, name) for s in sections], dtype=float) for name in ("EI", "kGA"))
    L2, L3 = (np.array([math.pow(x, n) for x in L.tolist()]).reshape(L.shape) for n in (2.0, 3.0))
    p = shear_parameter(EI, kGA, L2)
    k = EI / (L3 * (1.0 + p))
    a, b, c, twelve = 6.0 * L, (4.0 + p) * L2, (2.0 - p) * L2, np.full(L.shape, 12.0)
    K = np.stack([np.stack(row, axis=-1) for row in ([twelve, a, -twelve, a], [a, b, -a, c], [-twelve, -a, twelve, -a], [a, c, -a, b])], axis=-2)
    return k[:, None, None] * K


def _columns(*values: np.ndarray | float) -> list[np.ndarray]:
    """Each value as a float array with a trailing axis, to broadcast against the 4 element DOFs."""
    return [np.asarray(v, dtype=float)[..., None] for v in values]


def shape_functions(xi: np.ndarray | float, length: np.ndarray | float, phi: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Interpolation of w and theta at local coordinates ``xi = x / L`` in [0, 1].

    ``xi``, ``length`` [m] and ``phi`` broadcast together. Returns ``(Nw, Nt)``,
    each of shape ``(..., 4)``, so that ``w(xi) = Nw @ q`` and
    ``theta(xi) = Nt @ q`` for element DOFs ``q``.
    """
    x, L, p = _columns(xi, length, phi)
    c = 1.0 / (1.0 + p)
    x2, x3 = x * x, x * x * x
    Nw = c * np.concatenate(
        [
            2 * x3 - 3 * x2 - p * x + 1 + p,
            L * (x3 - (2 + p / 2) * x2 + (1 + p / 2) * x),
            -2 * x3 + 3 * x2 + p * x,
            L * (x3 - (1 - p / 2) * x2 - (p / 2) * x),
        ],
        axis=-1,
    )
    Nt = c * np.concatenate(
        [
            6 * (x2 - x) / L,
            3 * x2 - (4 + p) * x + 1 + p,
            -6 * (x2 - x) / L,
            3 * x2 - (2 - p) * x,
        ],
        axis=-1,
    )
    return Nw, Nt


def slope_functions(xi: np.ndarray | float, length: np.ndarray | float, phi: np.ndarray | float) -> np.ndarray:
    """dNw/dx [1/m, -]: the slope of the displacement field, shape ``(..., 4)``.

    Needed for the rate of the rail displacement seen by a moving wheel,
    d/dt w(x_w(t), t) = Nw v + V (dNw/dx) u.
    """
    x, L, p = _columns(xi, length, phi)
    x2 = x * x
    return np.concatenate(
        [
            (6 * x2 - 6 * x - p) / L,
            3 * x2 - (4 + p) * x + 1 + p / 2,
            (-6 * x2 + 6 * x + p) / L,
            3 * x2 - (2 - p) * x - p / 2,
        ],
        axis=-1,
    ) / (1.0 + p)


def consistent_mass(section: Section, length: float) -> np.ndarray:
    """Consistent 4x4 mass matrix: integral of rhoA Nw'Nw + rhoI Nt'Nt [kg, kg m, kg m^2]."""
    xi = 0.5 * (_GAUSS_X + 1.0)
    w = 0.5 * _GAUSS_W * length
    Nw, Nt = shape_functions(xi, length, section.phi(length))
    return section.rhoA * (Nw.T * w) @ Nw + section.rhoI * (Nt.T * w) @ Nt


def lumped_mass(section: Section, length: float) -> np.ndarray:
    """Diagonal 4x4 mass: half the element's mass and rotary inertia at each node (the paper's Eq. (4))."""
    return lumped_masses((section,), np.array([length], dtype=float))[0]


def lumped_masses(sections: Sequence[Section], lengths: np.ndarray) -> np.ndarray:
    """:func:`lumped_mass` of each element at once, shape (e, 4, 4)."""
    L = np.asarray(lengths, dtype=float)
    rhoA, rhoI = (np.array([getattr(s, name) for s in sections], dtype=float) for name in ("rhoA", "rhoI"))
    m, j = 0.5 * rhoA * L, 0.5 * rhoI * L
    out = np.zeros((len(L), 4, 4))
    out[:, 0, 0], out[:, 1, 1], out[:, 2, 2], out[:, 3, 3] = m, j, m, j
    return out


def consistent_masses(sections: Sequence[Section], lengths: np.ndarray) -> np.ndarray:
    """:func:`consistent_mass` of each element, shape (e, 4, 4)."""
    return np.array([consistent_mass(s, L) for s, L in zip(sections, lengths)]).reshape(-1, 4, 4)
