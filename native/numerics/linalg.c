/* fmu_src/numerics/linalg.py in C, operation for operation.
 *
 * How the mirroring holds to the last bit:
 *   - Python's sum() of floats (CPython 3.11, the project's interpreter) starts from
 *     the int 0, whose first addition is 0.0 + a, and then adds left to right; so
 *     every sum here starts from 0.0 and adds in the Python's order (CPython >= 3.12
 *     sums floats with Neumaier compensation and would need another mirror);
 *   - max(iterable) and max(range, key=...) keep the first of equal values and
 *     replace only on a strictly greater one (a NaN never replaces, is never
 *     replaced): written as `if (x > best)`;
 *   - every expression keeps the Python's operands and association; build with
 *     -ffp-contract=off, never -ffast-math.
 */
#include <math.h>
#include <string.h>

#include "linalg.h"

/* _PADE6: Pade(6,6) coefficients of exp (Higham 2005); each quotient as the
 * Python computes it at import (a correctly rounded division, here folded by the
 * compiler to the same value) */
static const double PADE6[7] = {1.0, 1.0 / 2, 5.0 / 44, 1.0 / 66, 1.0 / 792, 1.0 / 15840, 1.0 / 665280};

void linalg_identity(int n, LinalgMat *out) {
    int r, c;
    for (r = 0; r < n; r++) {
        for (c = 0; c < n; c++) {
            out->m[r][c] = r == c ? 1.0 : 0.0;
        }
    }
}

/* matmul: out[i][j] = sum(a[i][k] * b[k][j] for k in range(n)), from 0.0, left to
 * right (the Python zips each row of a with each column of b) */
void linalg_matmul(int n, const LinalgMat *a, const LinalgMat *b, LinalgMat *out) {
    int i, j, k;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            double acc = 0.0;
            for (k = 0; k < n; k++) {
                acc += a->m[i][k] * b->m[k][j];
            }
            out->m[i][j] = acc;
        }
    }
}

/* _lin(ca, a, cb, b): ca * x + cb * y elementwise (out may alias a or b) */
static void lin(int n, double ca, const LinalgMat *a, double cb, const LinalgMat *b, LinalgMat *out) {
    int r, c;
    for (r = 0; r < n; r++) {
        for (c = 0; c < n; c++) {
            out->m[r][c] = ca * a->m[r][c] + cb * b->m[r][c];
        }
    }
}

/* solve: the augmented rows [a | b] (2n columns), for each column the first row of
 * largest |m[r][col]| from col down as pivot, the pivot row scaled by inv = 1/pivot
 * (all 2n entries, v * inv), every other row with a nonzero entry in the column
 * reduced by f * pivot row (all 2n entries, vr - f * vc); the right half is the
 * solution. */
int linalg_solve(int n, const LinalgMat *a, const LinalgMat *b, LinalgMat *out) {
    double m[LINALG_MAX_N][2 * LINALG_MAX_N];
    int w = 2 * n;
    int r, c, col;
    for (r = 0; r < n; r++) {
        for (c = 0; c < n; c++) {
            m[r][c] = a->m[r][c];
            m[r][n + c] = b->m[r][c];
        }
    }
    for (col = 0; col < n; col++) {
        int piv = col;
        double best = fabs(m[col][col]);
        double inv;
        for (r = col + 1; r < n; r++) {
            double key = fabs(m[r][col]);
            if (key > best) {
                best = key;
                piv = r;
            }
        }
        if (m[piv][col] == 0.0) {
            return -1;      /* ZeroDivisionError("singular matrix") */
        }
        if (piv != col) {
            double tmp[2 * LINALG_MAX_N];
            memcpy(tmp, m[col], sizeof tmp);
            memcpy(m[col], m[piv], sizeof tmp);
            memcpy(m[piv], tmp, sizeof tmp);
        }
        inv = 1.0 / m[col][col];
        for (c = 0; c < w; c++) {
            m[col][c] = m[col][c] * inv;
        }
        for (r = 0; r < n; r++) {
            if (r != col && m[r][col] != 0.0) {
                double f = m[r][col];
                for (c = 0; c < w; c++) {
                    m[r][c] = m[r][c] - f * m[col][c];
                }
            }
        }
    }
    for (r = 0; r < n; r++) {
        for (c = 0; c < n; c++) {
            out->m[r][c] = m[r][n + c];
        }
    }
    return 0;
}

/* expm_minus_identity: norm = max row sum of |a|; s = max(0, ceil(log2(norm / 0.5))
 * + 1) squarings where norm > 0.5 (a NaN norm gives s = 0, as in the Python);
 * x = a 2**-s; the Pade odd part u = x (c1 I + c3 x^2 + c5 x^4), even part
 * v = c0 I + c2 x^2 + c4 x^4 + c6 x^6; e = (v - u)^-1 _lin(2.0, u, 0.0, u); s times
 * e = _lin(1.0, e e, 2.0, e). */
int linalg_expm_minus_identity(int n, const LinalgMat *a, LinalgMat *out) {
    LinalgMat x, eye, x2, x4, x6, t, u, v;
    LinalgMat den = {{{0.0}}}, num = {{{0.0}}};   /* (zeroed: gcc cannot see that lin fills them) */
    const double *c = PADE6;
    double norm = 0.0, scale;
    int r, col, s = 0, k;
    for (r = 0; r < n; r++) {
        double row = 0.0;
        for (col = 0; col < n; col++) {
            row += fabs(a->m[r][col]);
        }
        if (r == 0 || row > norm) {
            norm = row;
        }
    }
    if (norm > 0.5) {
        double l = ceil(log2(norm / 0.5));
        if (!isfinite(l)) {
            return -1;      /* int(math.ceil(inf)): OverflowError */
        }
        s = (int)l + 1;
        if (s < 0) {
            s = 0;
        }
    }
    /* 2.0 ** -s: an exact power of two (pow and ldexp agree, subnormals included) */
    scale = ldexp(1.0, -s);
    for (r = 0; r < n; r++) {
        for (col = 0; col < n; col++) {
            x.m[r][col] = a->m[r][col] * scale;
        }
    }
    linalg_identity(n, &eye);
    linalg_matmul(n, &x, &x, &x2);
    linalg_matmul(n, &x2, &x2, &x4);
    linalg_matmul(n, &x4, &x2, &x6);
    /* u = matmul(x, _lin(1.0, _lin(c5, x4, c3, x2), c1, eye)) */
    lin(n, c[5], &x4, c[3], &x2, &t);
    lin(n, 1.0, &t, c[1], &eye, &t);
    linalg_matmul(n, &x, &t, &u);
    /* v = _lin(c6, x6, 1.0, _lin(c4, x4, 1.0, _lin(c2, x2, c0, eye))) */
    lin(n, c[2], &x2, c[0], &eye, &t);
    lin(n, c[4], &x4, 1.0, &t, &t);
    lin(n, c[6], &x6, 1.0, &t, &v);
    lin(n, 1.0, &v, -1.0, &u, &den);
    lin(n, 2.0, &u, 0.0, &u, &num);
    if (linalg_solve(n, &den, &num, out) != 0) {
        return -1;
    }
    for (k = 0; k < s; k++) {
        linalg_matmul(n, out, out, &t);
        lin(n, 1.0, &t, 2.0, out, out);
    }
    return 0;
}

/* expm: expm_minus_identity, then row[r] += 1.0 on the diagonal */
int linalg_expm(int n, const LinalgMat *a, LinalgMat *out) {
    int r;
    if (linalg_expm_minus_identity(n, a, out) != 0) {
        return -1;
    }
    for (r = 0; r < n; r++) {
        out->m[r][r] += 1.0;
    }
    return 0;
}
