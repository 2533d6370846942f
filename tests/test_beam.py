"""Timoshenko element against closed-form beam theory."""

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from railvib import beam

SECTION = beam.Section(EI=2.07e11 * 2348e-8, kGA=0.34 * 2.07e11 / 2.6 * 71.7e-4, rhoA=56.0, rhoI=56.0 / 71.7e-4 * 2348e-8)


def _assemble(n_el: int, length: float, mass=beam.consistent_mass):
    L = length / n_el
    n = 2 * (n_el + 1)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for e in range(n_el):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += beam.stiffness(SECTION, L)
        M[s, s] += mass(SECTION, L)
    return K, M


@pytest.mark.parametrize("length", [0.05, 0.3, 2.0])
def test_one_element_cantilever_tip_deflection_is_exact(length):
    """Tip deflection of a cantilever under an end load is P L^3/(3EI) + P L/(kappa G A), for any L."""
    P = 1e5
    K = beam.stiffness(SECTION, length)[2:, 2:]
    w_tip = np.linalg.solve(K, [P, 0.0])[0]
    exact = P * length**3 / (3 * SECTION.EI) + P * length / SECTION.kGA
    assert w_tip == pytest.approx(exact, rel=1e-12)


def test_stiffness_is_the_strain_energy_of_the_shape_functions():
    """K = integral of EI theta'^2 + kGA (w' - theta)^2 over the interdependent shape functions."""
    L = 0.07
    xi, wq = np.polynomial.legendre.leggauss(6)
    xi, wq = 0.5 * (xi + 1), 0.5 * wq * L
    h = 1e-6
    p = SECTION.phi(L)
    Nw, Nt = beam.shape_functions(xi, L, p)
    dNw = (beam.shape_functions(xi + h, L, p)[0] - beam.shape_functions(xi - h, L, p)[0]) / (2 * h * L)
    dNt = (beam.shape_functions(xi + h, L, p)[1] - beam.shape_functions(xi - h, L, p)[1]) / (2 * h * L)
    gamma = dNw - Nt
    K = SECTION.EI * (dNt.T * wq) @ dNt + SECTION.kGA * (gamma.T * wq) @ gamma
    np.testing.assert_allclose(K, beam.stiffness(SECTION, L), rtol=1e-6, atol=1e-6 * np.abs(K).max())


def test_shape_functions_interpolate_rigid_motions():
    """A rigid translation and a rigid rotation are reproduced exactly (w = 1; w = x, theta = 1)."""
    xi = np.linspace(0, 1, 7)
    L = 0.4
    Nw, Nt = beam.shape_functions(xi, L, SECTION.phi(L))
    np.testing.assert_allclose(Nw @ [1, 0, 1, 0], 1.0, atol=1e-14)
    np.testing.assert_allclose(Nt @ [1, 0, 1, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(Nw @ [0, 1, L, 1], xi * L, atol=1e-14)
    np.testing.assert_allclose(Nt @ [0, 1, L, 1], 1.0, atol=1e-14)


def timoshenko_simply_supported(mode: int, length: float) -> float:
    """Lower root of EI k^4 - rhoA w^2 - (rhoI + EI rhoA/kGA) k^2 w^2 + rhoI rhoA/kGA w^4 = 0, k = n pi / L [rad/s]."""
    k = mode * np.pi / length
    s = SECTION
    a = s.rhoI * s.rhoA / s.kGA
    b = -(s.rhoA + (s.rhoI + s.EI * s.rhoA / s.kGA) * k**2)
    c = s.EI * k**4
    return float(np.sqrt((-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)))


@pytest.mark.parametrize("mass", [beam.consistent_mass, beam.lumped_mass])
def test_simply_supported_frequencies_converge_to_timoshenko_theory(mass):
    """The lowest 4 natural frequencies of a pinned-pinned rail converge to the analytic Timoshenko ones."""
    length = 0.698
    exact = np.array([timoshenko_simply_supported(m, length) for m in range(1, 5)])
    errors = []
    for n_el in (16, 32, 64):
        K, M = _assemble(n_el, length, mass)
        keep = [i for i in range(K.shape[0]) if i not in (0, K.shape[0] - 2)]
        w2 = sla.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)[:4]
        errors.append(np.sqrt(w2) / exact - 1)
    errors = np.array(errors)
    # the consistent mass bounds the frequencies from above, the lumped one from below
    assert np.all(errors > 0) if mass is beam.consistent_mass else np.all(errors < 0)
    errors = np.abs(errors)
    assert errors[-1].max() < 2e-3
    assert np.all(errors[1] < errors[0]) and np.all(errors[2] < errors[1])
    # second order in the element size
    assert np.all(errors[0] / errors[2] > 10)


def test_shear_lowers_the_frequencies_below_euler_bernoulli():
    """Shear deformation and rotary inertia make a deep rail span softer than Euler-Bernoulli theory predicts."""
    length = 0.698
    euler = (np.pi / length) ** 2 * np.sqrt(SECTION.EI / SECTION.rhoA)
    assert timoshenko_simply_supported(1, length) < 0.95 * euler


def test_slope_functions_are_the_derivative_of_the_displacement_interpolation():
    """dNw/dx from slope_functions equals the finite-difference derivative of Nw."""
    L, p = 0.05, SECTION.phi(0.05)
    xi = np.linspace(0.05, 0.95, 5)
    h = 1e-6
    fd = (beam.shape_functions(xi + h, L, p)[0] - beam.shape_functions(xi - h, L, p)[0]) / (2 * h * L)
    np.testing.assert_allclose(beam.slope_functions(xi, L, p), fd, rtol=1e-6, atol=1e-6)


def _stiffness_as_written(s: beam.Section, L: float) -> np.ndarray:
    """Friedman & Kosmatka's matrix term by term in Python floats, one element at a time."""
    p = 12.0 * s.EI / (s.kGA * L**2)
    k = s.EI / (L**3 * (1.0 + p))
    return k * np.array([[12.0, 6.0 * L, -12.0, 6.0 * L], [6.0 * L, (4.0 + p) * L**2, -6.0 * L, (2.0 - p) * L**2],
                         [-12.0, -6.0 * L, 12.0, -6.0 * L], [6.0 * L, (2.0 - p) * L**2, -6.0 * L, (4.0 + p) * L**2]])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(1e5, 1e9), st.floats(1e7, 1e11), st.floats(0.01, 5.0)), min_size=1, max_size=40))
def test_element_matrices_at_once_are_those_of_each_element_to_the_bit(elements):
    """stiffnesses and lumped_masses, vectorised over the elements of a beam (each its own section and length), give
    every element's matrix as the scalar formulas do, bit for bit: assembled tracks keep their matrices exactly."""
    sections = [beam.Section(EI=ei, kGA=kga, rhoA=60.0 * L, rhoI=0.2 * L) for ei, kga, L in elements]
    lengths = np.array([L for *_, L in elements])
    K = beam.stiffnesses(sections, lengths)
    M = beam.lumped_masses(sections, lengths)
    for e, (s, L) in enumerate(zip(sections, lengths.tolist())):
        assert K[e].tobytes() == _stiffness_as_written(s, L).tobytes()
        assert M[e].tobytes() == np.diag([0.5 * s.rhoA * L, 0.5 * s.rhoI * L] * 2).tobytes()
