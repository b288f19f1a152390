/* The battery circuit: fmu_src/battery/circuit.py in C, operation for operation.
 *
 * How the mirroring holds to the last bit:
 *   - every expression keeps the Python's operands, order and association (Python
 *     evaluates a * b * c as (a * b) * c and a + b + c as (a + b) + c, as C does);
 *     build with -ffp-contract=off so that no a * b + c is fused, never -ffast-math;
 *   - branches compare the same values with the same operators, so every regime
 *     switch, halving and message happens where the Python's does;
 *   - Python's x ** 2 is libm's pow(x, 2.0), which is not x * x in the last bit for
 *     about one argument in 1200 (glibc 2.36, measured); compilers fold a literal
 *     pow(x, 2.0) into x * x, so py_square keeps the call;
 *   - the Python's dict caches (rows, updates) hold pure functions of their keys;
 *     here the rows are computed once per regime at init and the updates on first
 *     use, from the same expressions, so the values are the ones Python computes.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "circuit.h"
#include "controller.h"
#include "coupling.h"
#include "ocv.h"
#include "textlog.h"

/* ------------------------------------------------------------------ helpers */

/* x ** 2 as CPython computes it for a float x: float_pow handles the sign itself
 * (a negative base is replaced by its absolute value for an even exponent) and then
 * calls libm pow(|x|, 2.0). The exponent passes through a volatile so that the
 * compiler cannot see 2.0 and fold the call into x * x (gcc and clang do at -O2).
 * (Where CPython would raise OverflowError, |x| > 1.3e154, this gives inf.) */
static double py_square(double x) {
    volatile double two = 2.0;
    return pow(fabs(x), two);
}

/* Python's format(x, ".Ng") writes any NaN as "nan"; glibc's printf writes a NaN
 * with the sign bit set as "-nan". Clearing the sign gives the Python's text. */
static double py_fmt(double x) {
    return isnan(x) ? fabs(x) : x;
}

/* circuit._dot: row[0] * z[0] + row[1] * z[1] + row[2] * z[2], left to right */
static double dot3(const double row[3], double z0, double z1, double z2) {
    return row[0] * z0 + row[1] * z1 + row[2] * z2;
}

/* regime key (closed, aux_on, mode) -> index into rows and the cache */
static int regime_index(int closed, int aux_on, int mode) {
    return closed * 6 + aux_on * 3 + mode;
}

/* The event texts of one step (Python's list self._msgs, native/util/textlog.h)
 * and the time advanced within it. */
typedef struct {
    TextLog texts;
    double tau;         /* self._tau: time advanced within the step [s] */
} StepLog;

/* Python's min(a, b): the first unless the second is smaller */
static double py_min(double a, double b) {
    return b < a ? b : a;
}

/* ------------------------------------------------------------------ set-up */

/* Circuit.rows(key), for every key: cell.terminal_rows with the regime's
 * conductances, the chopper's affine law, g_s. */
static void derive_rows(Circuit *c) {
    const BatteryParams *p = &c->p;
    int closed, aux_on, mode;
    for (closed = 0; closed <= 1; closed++) {
        for (aux_on = 0; aux_on <= 1; aux_on++) {
            for (mode = DUMP_OFF; mode <= DUMP_FULL; mode++) {
                RegimeRows *r = &c->rows[regime_index(closed, aux_on, mode)];
                double g_s = closed ? 1.0 / p->R_s : 0.0;
                double G = aux_on ? c->G_aux_on : 0.0;
                cell_terminal_rows(g_s, G, p->R_0, &r->t);
                controller_dump_affine(mode, p->R_slope, p->R_dump, &r->g_d, &r->k_d);
                r->g_s = g_s;
            }
        }
    }
}

/* Circuit._derive: capacity in A.s, the aux conductance, the substep limit
 * h_sub = min(h_int, tau_bus, tau_rc) with Python's min (first of equals). */
static void derive(Circuit *c) {
    const BatteryParams *p = &c->p;
    double tau_bus, tau_rc;
    c->Q = 3600.0 * p->Q_nom;
    c->G_aux_on = cell_G_aux(p->P_aux_nom, BATTERY_V_AUX_NOM);
    c->latch = p->dump_latch == 1;
    tau_bus = p->C_bus * py_min(p->R_s + p->R_0, p->R_slope);
    tau_rc = p->R_0 > 0.0 ? p->C_1 * p->R_1 * p->R_0 / (p->R_1 + p->R_0) : INFINITY;
    c->h_sub = py_min(py_min(p->h_int, tau_bus), tau_rc);
    derive_rows(c);
}

void circuit_cache_clear(Circuit *c) {
    memset(&c->cache, 0, sizeof c->cache);
}

void circuit_init(Circuit *c, const BatteryParams *p) {
    memset(c, 0, sizeof *c);
    c->p = *p;
    derive(c);
    circuit_cache_clear(c);
    circuit_start(c, 0.0);
}

/* Circuit._observe: branch values at the end of the step, in the regime of the
 * end state. */
static void observe(Circuit *c) {
    CircuitState *s = &c->s;
    int mode = controller_dump_mode(s->v, !s->closed, s->V_set, c->p.R_slope, c->p.R_dump);
    const RegimeRows *r = &c->rows[regime_index(s->closed, s->aux_on, mode)];
    double U = ocv_U_oc(s->soc);
    s->U = U;
    s->v_t = dot3(r->t.v_t, s->v, s->v1, U);
    s->i_c = dot3(r->t.i_c, s->v, s->v1, U);
    s->i_b = dot3(r->t.i_b, s->v, s->v1, U);
    s->i_aux = dot3(r->t.i_aux, s->v, s->v1, U);
    s->i_dump = r->g_d * s->v + r->k_d * s->V_set;
    s->dump_mode = mode;
}

/* Circuit.start: at rest, soc0, v_1 = 0, the bus at the battery's terminal
 * voltage; the BMS and the load switch set from that voltage; books zero. */
void circuit_start(Circuit *c, double i_in) {
    const BatteryParams *p = &c->p;
    CircuitState *s = &c->s;
    double U, G, v_t;
    int k;
    s->t = 0.0;
    s->soc = p->soc0;
    s->v1 = 0.0;
    s->i_in = i_in;
    U = ocv_U_oc(s->soc);
    s->aux_on = c->G_aux_on > 0.0 && U >= p->V_lvd;
    G = s->aux_on ? c->G_aux_on : 0.0;
    v_t = U / (1.0 + p->R_0 * G);
    s->closed = v_t < p->V_max;
    s->V_set = controller_setpoint(c->latch, v_t, p->V_dump);
    s->v = v_t;
    s->cutoffs = 0;
    s->steps = 0;
    s->soc_out = !(0.0 <= s->soc && s->soc <= 1.0);
    for (k = 0; k < N_TERMS; k++) {
        s->E[k] = 0.0;
    }
    s->E_stored0 = circuit_stored_energy(c);
    for (k = 0; k < N_TERMS; k++) {
        s->P[k] = 0.0;
    }
    observe(c);
}

/* ------------------------------------------------------------------ update */

/* Circuit.system(key): (A, Bw) of s' = A s + Bw w, s = (v, v_1), w = (U_oc, i_in,
 * V_set): C_bus v' = i_in - i_c - i_dump, C_1 v_1' = i_b - v_1 / R_1. */
static void system_matrices(const Circuit *c, const RegimeRows *r, double A[2][2], double Bw[2][3]) {
    double C = c->p.C_bus, C1 = c->p.C_1, R1 = c->p.R_1;
    const double *ic = r->t.i_c, *ib = r->t.i_b;
    double g_d = r->g_d, k_d = r->k_d;
    A[0][0] = -(ic[0] + g_d) / C;
    A[0][1] = -ic[1] / C;
    A[1][0] = ib[0] / C1;
    A[1][1] = (ib[1] - 1.0 / R1) / C1;
    Bw[0][0] = -ic[2] / C;
    Bw[0][1] = 1.0 / C;
    Bw[0][2] = -k_d / C;
    Bw[1][0] = ib[2] / C1;
    Bw[1][1] = 0.0;
    Bw[1][2] = 0.0;
}

/* Circuit._update uncached: the implicit midpoint rule over h,
 *     (I - h/2 A) s1 = (I + h/2 A) s0 + h Bw w,   phi = M^-1 N,  gam = h M^-1 Bw,
 * with M inverted by its adjugate. det M >= 1: the circuit is passive (the
 * eigenvalues of A have no positive real part), so the division is safe. */
static void midpoint_update(const Circuit *c, const RegimeRows *r, double h, CircuitUpdate *u) {
    double A[2][2], Bw[2][3], inv[2][2];
    double hh = 0.5 * h;
    double m00, m01, m10, m11, det, n00, n01, n10, n11;
    int rr, cc;
    system_matrices(c, r, A, Bw);
    m00 = 1.0 - hh * A[0][0];
    m01 = -hh * A[0][1];
    m10 = -hh * A[1][0];
    m11 = 1.0 - hh * A[1][1];
    det = m00 * m11 - m01 * m10;
    inv[0][0] = m11 / det;
    inv[0][1] = -m01 / det;
    inv[1][0] = -m10 / det;
    inv[1][1] = m00 / det;
    n00 = 1.0 + hh * A[0][0];
    n01 = hh * A[0][1];
    n10 = hh * A[1][0];
    n11 = 1.0 + hh * A[1][1];
    u->phi[0][0] = inv[0][0] * n00 + inv[0][1] * n10;
    u->phi[0][1] = inv[0][0] * n01 + inv[0][1] * n11;
    u->phi[1][0] = inv[1][0] * n00 + inv[1][1] * n10;
    u->phi[1][1] = inv[1][0] * n01 + inv[1][1] * n11;
    for (rr = 0; rr < 2; rr++) {
        for (cc = 0; cc < 3; cc++) {
            u->gam[rr][cc] = h * (inv[rr][0] * Bw[0][cc] + inv[rr][1] * Bw[1][cc]);
        }
    }
}

/* Circuit._update(key, h), cached. Python keys its cache by (key, h); here by (slot
 * of the step's base substep hs, depth, regime): within a step the piece at depth d
 * is always hs halved d times, the same h, so each entry is the Python's value. */
static const CircuitUpdate *update(Circuit *c, int slot, int depth, int regime, double h) {
    CircuitUpdate *u = &c->cache.upd[slot][depth][regime];
    if (!c->cache.valid[slot][depth][regime]) {
        midpoint_update(c, &c->rows[regime], h, u);
        c->cache.valid[slot][depth][regime] = 1;
    }
    return u;
}

/* the cache slot of base substep hs: the one holding it, else the one not used by
 * the last step (emptied) */
static int cache_slot(Circuit *c, double hs) {
    CircuitCache *k = &c->cache;
    int j;
    for (j = 0; j < CIRCUIT_CACHE_SLOTS; j++) {
        if (k->used[j] && k->hs[j] == hs) {
            k->recent = j;
            return j;
        }
    }
    j = k->used[k->recent] ? (k->recent + 1) % CIRCUIT_CACHE_SLOTS : k->recent;
    memset(k->valid[j], 0, sizeof k->valid[j]);
    k->hs[j] = hs;
    k->used[j] = 1;
    k->recent = j;
    return j;
}

/* ------------------------------------------------------------------ stepping */

/* Circuit._account: the energy of one accepted piece, every power at the midpoint
 * state (vm, wm) with U_oc and i_in held. */
static void account(Circuit *c, double h, const RegimeRows *r, double vm, double wm, double U, double i_in) {
    const BatteryParams *p = &c->p;
    double *E = c->s.E;
    double vt = dot3(r->t.v_t, vm, wm, U);
    double ic = dot3(r->t.i_c, vm, wm, U);
    double ib = dot3(r->t.i_b, vm, wm, U);
    double ia = dot3(r->t.i_aux, vm, wm, U);
    double idp = r->g_d * vm + r->k_d * c->s.V_set;
    E[TERM_in] += h * vm * i_in;
    if (r->g_s > 0.0) {
        E[TERM_R_s] += h * p->R_s * ic * ic;
    }
    E[TERM_R_0] += h * p->R_0 * ib * ib;
    E[TERM_R_1] += h * wm * wm / p->R_1;
    E[TERM_batt] += h * U * ib;
    E[TERM_aux] += h * vt * ia;
    E[TERM_dump] += h * vm * idp;
}

/* Circuit._advance: advance the state over h; where the end of the piece would see
 * the regime change or the controller switch, halve it (to MAX_DEPTH) and advance
 * the halves instead. At MAX_DEPTH the piece is taken as it is and the switch
 * happens at its end. The whole piece is computed before the decision, as in the
 * Python, which is what makes the switching points the same. */
static void advance(Circuit *c, StepLog *events, int slot, double h, int depth) {
    const BatteryParams *p = &c->p;
    CircuitState *s = &c->s;
    double v0 = s->v, w0 = s->v1;
    int mode = controller_dump_mode(v0, !s->closed, s->V_set, p->R_slope, p->R_dump);
    int regime = regime_index(s->closed, s->aux_on, mode);
    const CircuitUpdate *u = update(c, slot, depth, regime, h);
    const RegimeRows *r = &c->rows[regime];
    const double *ib = r->t.i_b, *vt = r->t.v_t;
    double U = ocv_U_oc(s->soc);
    double i_in = s->i_in, Vs = s->V_set;
    double v1, w1, vm, wm, soc1, U1, vt1, vtc1, t_event;
    int closed1, aux1, mode1, changed;

    v1 = u->phi[0][0] * v0 + u->phi[0][1] * w0 + u->gam[0][0] * U + u->gam[0][1] * i_in
         + u->gam[0][2] * Vs;
    w1 = u->phi[1][0] * v0 + u->phi[1][1] * w0 + u->gam[1][0] * U + u->gam[1][1] * i_in
         + u->gam[1][2] * Vs;
    vm = 0.5 * (v0 + v1);
    wm = 0.5 * (w0 + w1);
    soc1 = s->soc + h * (ib[0] * vm + ib[1] * wm + ib[2] * U) / c->Q;
    /* switching conditions at the end of the piece */
    U1 = ocv_U_oc(soc1);
    vt1 = vt[0] * v1 + vt[1] * w1 + vt[2] * U1;
    aux1 = s->aux_on;
    if (c->G_aux_on > 0.0) {
        aux1 = controller_aux_next(s->aux_on, vt1, p->V_lvd, p->V_lvd_on);
    }
    if (s->closed) {
        vtc1 = vt1;
    } else {    /* the terminal voltage with the path closed (and the aux switch as it will be) */
        const double *vc = c->rows[regime_index(1, aux1, DUMP_OFF)].t.v_t;
        vtc1 = vc[0] * v1 + vc[1] * w1 + vc[2] * U1;
    }
    closed1 = controller_charge_path_next(s->closed, vt1, vtc1, p->V_max, p->V_rec);
    mode1 = controller_dump_mode(v1, !s->closed, Vs, p->R_slope, p->R_dump);
    changed = closed1 != s->closed || aux1 != s->aux_on || mode1 != mode;
    if (changed && depth < CIRCUIT_MAX_DEPTH) {
        advance(c, events, slot, 0.5 * h, depth + 1);
        advance(c, events, slot, 0.5 * h, depth + 1);
        return;
    }
    account(c, h, r, vm, wm, U, i_in);
    s->v = v1;
    s->v1 = w1;
    s->soc = soc1;
    events->tau += h;
    t_event = s->t + events->tau;
    if (aux1 != s->aux_on) {
        s->aux_on = aux1;
        textlog_add(&events->texts, "auxiliary load %s at t = %.6g s, battery terminal voltage %.4g V",
                  aux1 ? "reconnected" : "disconnected", py_fmt(t_event), py_fmt(vt1));
    }
    if (closed1 != s->closed) {
        s->closed = closed1;
        if (!closed1) {
            double G, vt_open;
            s->cutoffs += 1;
            G = s->aux_on ? c->G_aux_on : 0.0;    /* the aux switch above already applied */
            vt_open = (U1 + w1) / (1.0 + p->R_0 * G);
            s->V_set = controller_setpoint(c->latch, vt_open, p->V_dump);
            textlog_add(&events->texts, "charge path opened at t = %.6g s: battery terminal voltage %.4g V"
                      " reached V_max = %g V (soc %.4g); the dump chopper takes over at %.4g V",
                      py_fmt(t_event), py_fmt(vt1), py_fmt(p->V_max), py_fmt(soc1), py_fmt(s->V_set));
        } else {
            textlog_add(&events->texts, "charge path closed at t = %.6g s: terminal voltage %.4g V fell to"
                      " V_rec = %g V, and closed it is %.4g V, below V_max = %g V", py_fmt(t_event),
                      py_fmt(vt1), py_fmt(p->V_rec), py_fmt(vtc1), py_fmt(p->V_max));
        }
    }
}

/* Circuit.step: n = max(1, ceil(h / h_sub - 1e-9)) equal substeps, each advanced
 * (and halved where needed), then the mean powers, the outputs and the soc check. */
int circuit_step(Circuit *c, double i_in, double h, char *msg, size_t msg_size) {
    CircuitState *s = &c->s;
    StepLog events;
    double E0[N_TERMS], n_real, hs;
    long n, j;
    int k, out;

    textlog_open(&events.texts, msg, msg_size);
    events.tau = 0.0;
    /* Where the Python fails, refuse instead, before touching the state. The
     * Python (circuit.py, Circuit.step, the line n = max(1, ...)) raises
     * ZeroDivisionError when h_sub underflows to 0 (C_bus = R_slope = 1e-200 pass
     * the range checks), OverflowError when h / h_sub overflows (C_bus = 1e-160,
     * R_slope = 1e-163), and loops for days when it is merely huge (C_bus = 1e-9 F,
     * h = 1 s: 3.3e10 substeps); reported, not fixed there. A step the Python takes
     * in reasonable time is taken here identically. */
    n_real = ceil(h / c->h_sub - 1e-9);
    if (!(h > 0.0 && isfinite(h)) || !(n_real <= CIRCUIT_MAX_SUBSTEPS)) {
        textlog_add(&events.texts, "step h = %g s refused by the battery circuit: it must be finite, > 0 and"
                  " need at most %g substeps of h_sub = %g s", py_fmt(h), CIRCUIT_MAX_SUBSTEPS,
                  py_fmt(c->h_sub));
        return -1;
    }
    n = n_real < 1.0 ? 1 : (long)n_real;
    hs = h / (double)n;

    s->i_in = i_in;
    for (k = 0; k < N_TERMS; k++) {
        E0[k] = s->E[k];
    }
    {
        int slot = cache_slot(c, hs);
        for (j = 0; j < n; j++) {
            advance(c, &events, slot, hs, 0);
        }
    }
    s->t += h;
    s->steps += 1;
    for (k = 0; k < N_TERMS; k++) {
        s->P[k] = (s->E[k] - E0[k]) / h;
    }
    observe(c);
    out = !(0.0 <= s->soc && s->soc <= 1.0);
    if (out && !s->soc_out) {
        textlog_add(&events.texts, "soc = %.6g left [0, 1] at t = %.6g s: the OCV table is extrapolated"
                  " (check V_max and the BMS, or Q_nom)", py_fmt(s->soc), py_fmt(s->t));
    }
    s->soc_out = out;
    return events.texts.count;
}

/* ------------------------------------------------------------------ energies */

/* Circuit.stored_energy: 0.5 * C_bus * v ** 2 + 0.5 * C_1 * v_1 ** 2 */
double circuit_stored_energy(const Circuit *c) {
    return 0.5 * c->p.C_bus * py_square(c->s.v) + 0.5 * c->p.C_1 * py_square(c->s.v1);
}

/* Circuit.loss_energy: sum(E[k] for k in LOSS_TERMS). CPython 3.11 sums floats left
 * to right from 0.0 (0.0 + a is a, but for -0.0); CPython >= 3.12 sums floats with
 * Neumaier compensation, which can differ in the last bit (sum([0.1, 0.2, 0.3]) is
 * 0.6000000000000001 on 3.11, 0.6 on 3.12), so the Python reference itself depends
 * on the interpreter here (reported). This is the 3.11 sum (the project's venv). */
double circuit_loss_energy(const Circuit *c) {
    const double *E = c->s.E;
    return 0.0 + E[TERM_R_s] + E[TERM_R_0] + E[TERM_R_1];
}

/* Circuit.balance_residual */
double circuit_balance_residual(const Circuit *c) {
    const double *E = c->s.E;
    return E[TERM_in] - (E[TERM_batt] + E[TERM_dump] + E[TERM_aux] + circuit_loss_energy(c)
                         + circuit_stored_energy(c) - c->s.E_stored0);
}

/* ------------------------------------------------------------------ calculated parameters */

double circuit_h_couple_max(const BatteryParams *p) {
    return coupling_h_stable(p->R_src, p->C_bus);
}

double circuit_tau_bus(const BatteryParams *p) {
    return p->C_bus * (p->R_s + p->R_0);
}
