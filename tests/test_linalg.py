"""The matrix exponential of fmu_src/numerics/linalg.py against scipy.linalg.expm.

What matters to the models is exp(A) - I, the change a step makes: over a short piece
(a regime switch located to h_max/128) or along a slow mode it is tiny, and formed as
exp(A) less I it keeps only |exp(A) - I| / 1e-16 significant digits. The references:

- exp(A) - I = A phi_1(A), phi_1(A) = int_0^1 exp(A s) ds the top-right block of
  scipy's expm of [[A, I], [0, 0]] (phi_1 is near I, so nothing cancels);
- triangular matrices, whose exp - I is closed-form through math.expm1:
  [[a, b], [0, c]] -> [[expm1(a), b (expm1(a) - expm1(c))/(a - c)], [0, expm1(c)]].
"""

import math

import numpy as np
import pytest
from scipy.linalg import expm as scipy_expm

from fmu_src.numerics.linalg import expm, expm_minus_identity
from fmu_src.sp_ehsa.absorber import Absorber
from fmu_src.sp_ehsa.params import parameter_set

EPS = np.finfo(float).eps


def scipy_expm_minus_identity(A):
    n = len(A)
    aug = np.zeros((2 * n, 2 * n))
    aug[:n, :n] = A
    aug[:n, n:] = np.eye(n)
    return A @ scipy_expm(aug)[:n, n:]


def ours(A):
    return np.array(expm_minus_identity(np.asarray(A).tolist()))


@pytest.mark.parametrize("norm", [1e-14, 1e-10, 1e-6, 1e-3, 0.3, 3.0, 300.0])
def test_exp_minus_identity_against_scipy(norm):
    """Random 6 x 6 matrices from 1e-14 to 300 in norm: exp(A) - I to a few eps of its
    own size (formed as exp(A) less I it was 1.3e-6 off at 1e-10), and I + E equals
    scipy's exp(A) to a few eps."""
    rng = np.random.default_rng(7)
    for _ in range(5):
        A = rng.standard_normal((6, 6))
        A *= norm / np.abs(A).sum(axis=1).max()
        ref = scipy_expm_minus_identity(A)
        err = np.abs(ours(A) - ref).max() / np.abs(ref).max()
        assert err < 64 * EPS * max(1.0, norm), err
        e = np.array(expm(A.tolist()))
        full = scipy_expm(A)
        assert np.abs(e - full).max() <= 64 * EPS * max(1.0, norm) * np.abs(full).max()


@pytest.mark.parametrize("a, b, c", [(-1e5, 3.0, -1e-3), (-138.0, 50.0, -1e-6), (-40.0, 1.0, 1e-8),
                                     (-3e3, 1e3, -0.5), (-1e-9, 1e-9, 2e-9)])
def test_stiff_triangular_to_machine_precision_entrywise(a, b, c):
    """Stiff (a fast and a slow mode, ratios to 1e8) and tiny triangular matrices: every
    entry of exp(A) - I, the slow mode's expm1(c) included, to a few eps of itself
    (as exp(A) less I the slow entry was 1e-8..1e-6 off; scipy's exp(A) less I is)."""
    A = np.array([[a, b], [0.0, c]])
    ref = np.array([[math.expm1(a), b * (math.expm1(a) - math.expm1(c)) / (a - c)], [0.0, math.expm1(c)]])
    e = ours(A)
    assert e[1][0] == 0.0
    m = ref != 0.0
    rel = np.abs(e - ref)[m] / np.abs(ref)[m]
    assert rel.max() < 16 * EPS, rel.max()


@pytest.mark.parametrize("h", [1e-3, 1e-3 / 128, 1e-9])
def test_absorbers_update_matrix_at_every_piece_length(h):
    """What SpEhsa exponentiates: the augmented matrix of one regime (states d, u, i,
    inputs v, 1, V_off, and their integrals over the piece), at the step h_max, the
    shortest located piece h_max/128, and 1e-9 s. Entry by entry exp - I against scipy
    to 1e-11 (the scipy route's own accuracy here; as exp less I it was 4.9e-10 at
    h_max/128 and 9e-5 at 1e-9)."""
    a = Absorber(parameter_set("motorcycle"))
    key = a.decode(a._code(0.0, 0.1, 0.0, 0.1, 0.0))
    A, Bw = a.system(key, 5.0)
    big = np.zeros((12, 12))
    big[:3, :3] = np.array(A) * h
    big[:3, 3:6] = np.array(Bw) * h
    big[:6, 6:] = np.eye(6) * h
    ref = scipy_expm_minus_identity(big)
    e = ours(big)
    m = ref != 0.0
    assert np.all(e[~m] == 0.0)
    rel = np.abs(e - ref)[m] / np.abs(ref)[m]
    assert rel.max() < 1e-11, rel.max()
