/* Small dense matrices and the matrix exponential: the C image of
 * fmu_src/numerics/linalg.py, operation for operation.
 *
 * Matrices are row-major arrays of LINALG_MAX_N columns, of which the first n are
 * used (n <= LINALG_MAX_N). No function allocates or keeps state.
 */
#ifndef NUMERICS_LINALG_H
#define NUMERICS_LINALG_H

/* the largest order handled: SpEhsa's augmented 12 x 12 system */
#define LINALG_MAX_N 12

typedef struct {
    double m[LINALG_MAX_N][LINALG_MAX_N];
} LinalgMat;

/* linalg.identity(n) */
void linalg_identity(int n, LinalgMat *out);

/* linalg.matmul(a, b): out = a b (out may not alias a or b) */
void linalg_matmul(int n, const LinalgMat *a, const LinalgMat *b, LinalgMat *out);

/* linalg.solve(a, b): out = a^-1 b by Gaussian elimination with partial pivoting.
 * Returns 0, or -1 where the Python raises ZeroDivisionError("singular matrix")
 * (out is then undefined). */
int linalg_solve(int n, const LinalgMat *a, const LinalgMat *b, LinalgMat *out);

/* linalg.expm_minus_identity(a): exp(a) - I by scaling and squaring with a (6,6)
 * Pade approximant, never forming exp(a): E = (V - U)^-1 2U, then E <- E E + 2 E per
 * squaring. Returns 0, or -1 where the Python raises: the norm of a is infinite
 * (math.ceil of an infinite log2: OverflowError) or the Pade denominator is singular
 * (ZeroDivisionError). */
int linalg_expm_minus_identity(int n, const LinalgMat *a, LinalgMat *out);

/* linalg.expm(a): exp(a) = I + expm_minus_identity(a) (1.0 added to each diagonal
 * entry). Returns 0, or -1 as expm_minus_identity. */
int linalg_expm(int n, const LinalgMat *a, LinalgMat *out);

#endif /* NUMERICS_LINALG_H */
