/* The battery's Thevenin rows: fmu_src/battery/cell.py. */
#include "cell.h"

/* cell.terminal_rows. With the charge path's conductance g_s and the load's G_aux,
 * the terminal voltage solves v_t = U_oc + v_1 + R_0 (g_s (v - v_t) - G_aux v_t):
 *     v_t = (R_0 g_s v + v_1 + U_oc) / D,     D = 1 + R_0 g_s + R_0 G_aux,
 * and the currents follow from it. D >= 1, so the division is always safe. The
 * expressions are the Python's, term by term; -g_s * x is (-g_s) * x in both
 * languages (negation is exact, so the order does not matter either). */
void cell_terminal_rows(double g_s, double G_aux, double R_0, TerminalRows *r) {
    double D = 1.0 + R_0 * g_s + R_0 * G_aux;
    int j;
    r->v_t[0] = R_0 * g_s / D;
    r->v_t[1] = 1.0 / D;
    r->v_t[2] = 1.0 / D;
    r->i_c[0] = g_s * (1.0 - r->v_t[0]);
    r->i_c[1] = -g_s * r->v_t[1];
    r->i_c[2] = -g_s * r->v_t[2];
    for (j = 0; j < 3; j++) {
        r->i_aux[j] = G_aux * r->v_t[j];
    }
    for (j = 0; j < 3; j++) {
        r->i_b[j] = r->i_c[j] - r->i_aux[j];
    }
}

/* cell.G_aux: P_aux_nom / (V_nom * V_nom). */
double cell_G_aux(double P_aux_nom, double V_nom) {
    return P_aux_nom / (V_nom * V_nom);
}
