"""Small dense matrices as lists of rows, and the matrix exponential (pure Python).

Used when a regime's update matrices are first needed, never per step (sp_ehsa, vehicle).
"""

import math

# Pade(6,6) coefficients of exp (Higham 2005, "The scaling and squaring method").
_PADE6 = (1.0, 1.0 / 2, 5.0 / 44, 1.0 / 66, 1.0 / 792, 1.0 / 15840, 1.0 / 665280)


def identity(n):
    """n x n identity."""
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


def matmul(a, b):
    """Product of two matrices."""
    bt = list(zip(*b))
    return [[sum(x * y for x, y in zip(row, col)) for col in bt] for row in a]


def _lin(ca, a, cb, b):
    return [[ca * x + cb * y for x, y in zip(ra, rb)] for ra, rb in zip(a, b)]


def solve(a, b):
    """Solve a X = b (b a matrix) by Gaussian elimination with partial pivoting."""
    n = len(a)
    m = [list(ra) + list(rb) for ra, rb in zip(a, b)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(m[r][col]))
        if m[piv][col] == 0.0:
            raise ZeroDivisionError("singular matrix")
        m[col], m[piv] = m[piv], m[col]
        inv = 1.0 / m[col][col]
        m[col] = [v * inv for v in m[col]]
        for r in range(n):
            if r != col and m[r][col] != 0.0:
                f = m[r][col]
                m[r] = [vr - f * vc for vr, vc in zip(m[r], m[col])]
    return [row[n:] for row in m]


def expm_minus_identity(a):
    """exp(a) - I, computed without ever forming exp(a), so that its digits survive
    where exp(a) is close to I (a short step, a slow mode).

    Scaling and squaring with the (6,6) Pade approximant, rearranged for E = exp - I:
    with the odd part U and the even part V of the approximant, exp(x) ~ (V + U)/(V - U),
    so exp(x) - I ~ (V - U)^-1 2U, whose size is that of x (no 1 + small to cancel);
    and exp(2y) - I = (E + I)^2 - I = E^2 + 2E undoes each halving on E itself.
    exp(a) - I formed as exp(a) less I keeps only |exp(a) - I| / 1e-16 significant
    digits: a 1e-10 step would keep six.
    """
    n = len(a)
    norm = max(sum(abs(v) for v in row) for row in a)
    s = max(0, int(math.ceil(math.log2(norm / 0.5))) + 1) if norm > 0.5 else 0
    scale = 2.0 ** -s
    x = [[v * scale for v in row] for row in a]
    eye = identity(n)
    x2 = matmul(x, x)
    x4 = matmul(x2, x2)
    x6 = matmul(x4, x2)
    c = _PADE6
    # odd part x (c1 I + c3 x^2 + c5 x^4), even part c0 I + c2 x^2 + c4 x^4 + c6 x^6
    u = matmul(x, _lin(1.0, _lin(c[5], x4, c[3], x2), c[1], eye))
    v = _lin(c[6], x6, 1.0, _lin(c[4], x4, 1.0, _lin(c[2], x2, c[0], eye)))
    e = solve(_lin(1.0, v, -1.0, u), _lin(2.0, u, 0.0, u))
    for _ in range(s):
        e = _lin(1.0, matmul(e, e), 2.0, e)
    return e


def expm(a):
    """exp(a): I plus ``expm_minus_identity(a)`` (each entry rounded once when I is added)."""
    e = expm_minus_identity(a)
    for r, row in enumerate(e):
        row[r] += 1.0
    return e
