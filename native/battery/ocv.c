/* Open-circuit voltage of the LiFePO4 4S pack: fmu_src/battery/ocv.py.
 *
 * The table holds the same decimal literals as ocv.LFP_CELL, so the compiler gives
 * the same doubles as the Python parser (both round correctly). Interpolation and
 * extrapolation are the Python's expressions in the Python's order.
 */
#include "ocv.h"

/* ocv.LFP_CELL: (soc [1], cell open-circuit voltage [V]) */
#define N_LFP 15
static const double LFP_CELL[N_LFP][2] = {
    {0.00, 2.50},
    {0.05, 2.95},
    {0.10, 3.10},
    {0.20, 3.20},
    {0.30, 3.24},
    {0.40, 3.26},
    {0.50, 3.27},
    {0.60, 3.28},
    {0.70, 3.30},
    {0.80, 3.32},
    {0.90, 3.34},
    {0.95, 3.36},
    {0.98, 3.40},
    {0.99, 3.45},
    {1.00, 3.60},
};

/* ocv._segment: index k of the segment [k, k+1] that soc falls in; the end segments
 * outside the table. The same bisection as the Python (not a linear scan) so that
 * every soc, NaN included (it fails every comparison and lands in segment 0), picks
 * the same segment. */
static int segment(double soc) {
    int lo, hi;
    if (soc <= LFP_CELL[0][0]) {
        return 0;
    }
    if (soc >= LFP_CELL[N_LFP - 1][0]) {
        return N_LFP - 2;
    }
    lo = 0;
    hi = N_LFP - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;   /* lo + hi >= 0: C's / is Python's // here */
        if (LFP_CELL[mid][0] <= soc) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

/* ocv.U_cell: u0 + (u1 - u0) * (soc - s0) / (s1 - s0), evaluated left to right as
 * Python does: ((u1 - u0) * (soc - s0)) / (s1 - s0), then added to u0. */
double ocv_U_cell(double soc) {
    int k = segment(soc);
    double s0 = LFP_CELL[k][0], u0 = LFP_CELL[k][1];
    double s1 = LFP_CELL[k + 1][0], u1 = LFP_CELL[k + 1][1];
    return u0 + (u1 - u0) * (soc - s0) / (s1 - s0);
}

/* ocv.U_oc: n_series * U_cell (Python's int 4 times a float is 4.0 * x, exact). */
double ocv_U_oc(double soc) {
    return (double)OCV_N_SERIES * ocv_U_cell(soc);
}
