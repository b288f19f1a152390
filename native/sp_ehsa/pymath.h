/* Python's float operations where C's differ in the last bit or in a corner:
 * shared by the sp_ehsa sources (static inline: no state, no symbols). */
#ifndef SP_EHSA_PYMATH_H
#define SP_EHSA_PYMATH_H

#include <math.h>

/* x ** 2 as CPython computes it for a float x: float_pow handles the sign itself
 * (a negative base is replaced by its absolute value for an even exponent) and then
 * calls libm pow(|x|, 2.0), which is not x * x in the last bit for about one
 * argument in 1200 (glibc, measured). The exponent passes through a volatile so that
 * the compiler cannot fold the call into x * x (gcc and clang do at -O2).
 * (Where CPython would raise OverflowError, |x| > 1.3e154, this gives inf.) */
static inline double py_square(double x) {
    volatile double two = 2.0;
    return pow(fabs(x), two);
}

/* Python's max(a, b): a unless b > a (NaN order as the Python's) */
static inline double py_max(double a, double b) {
    return b > a ? b : a;
}

/* Python's min(a, b): a unless b < a */
static inline double py_min(double a, double b) {
    return b < a ? b : a;
}

/* Python's format(x, "g") writes any NaN as "nan"; glibc's printf writes a NaN with
 * the sign bit set as "-nan". Clearing the sign gives the Python's text. */
static inline double py_fmt(double x) {
    return isnan(x) ? fabs(x) : x;
}

#endif /* SP_EHSA_PYMATH_H */
