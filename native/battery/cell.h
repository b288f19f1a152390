/* The battery as a Thevenin circuit behind the charge path: fmu_src/battery/cell.py.
 *
 *     v_t = U_oc + v_1 + R_0 i_b        terminal voltage [V]
 *     i_c = g_s (v_bus - v_t)           charge path current [A]
 *     i_aux = G_aux v_t                 auxiliary load current [A]
 *     i_b = i_c - i_aux                 battery current, charging positive [A]
 *
 * every one affine in z = (v_bus, v_1, U_oc).
 */
#ifndef BATTERY_CELL_H
#define BATTERY_CELL_H

/* cell.terminal_rows' dict: each row holds (a_v, a_1, a_U), the value is row . z */
typedef struct {
    double v_t[3];
    double i_c[3];
    double i_aux[3];
    double i_b[3];
} TerminalRows;

/* cell.terminal_rows: the rows for charge-path conductance g_s [S] (0 when open),
 * auxiliary load conductance G_aux [S] (0 when off) and R_0 [Ohm]. */
void cell_terminal_rows(double g_s, double G_aux, double R_0, TerminalRows *r);

/* cell.G_aux: conductance [S] of a resistive load drawing P_aux_nom [W] at V_nom [V]. */
double cell_G_aux(double P_aux_nom, double V_nom);

#endif /* BATTERY_CELL_H */
