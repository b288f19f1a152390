/* The SP-EHSA absorber: fmu_src/sp_ehsa/absorber.py in C, operation for operation.
 *
 * How the mirroring holds to the last bit:
 *   - every expression keeps the Python's operands, order and association (Python
 *     evaluates a * b * c as (a * b) * c and a + b + c as (a + b) + c, as C does);
 *     build with -ffp-contract=off so that no a * b + c is fused, never -ffast-math;
 *   - branches compare the same values with the same operators, so every regime
 *     change, halving and message happens where the Python's does;
 *   - Python's x ** 2 is libm's pow(|x|, 2.0) (py_square, pymath.h), max/min keep
 *     the first argument unless the second is strictly greater/smaller, sum() adds
 *     from 0.0 left to right (CPython 3.11, the project's interpreter);
 *   - an int times a float in the Python (band * T_cu, -cond / L_i, bz * hb) is the
 *     int converted to double first, as written here;
 *   - the Python's update cache (a dict per step length, of dicts per regime code)
 *     holds pure functions of the key; here tables keyed by (h, R_load in load_mode
 *     1) of entries per code, filled on first use from the same expressions, so the
 *     values are the ones Python computes whatever either cache holds.
 *
 * Where the Python misbehaves (reported, not fixed there; the slave and the glue
 * refuse such steps and parameters first, and absorber_step returns -1 with the state
 * untouched for the rest):
 *   - Absorber.step divides by h (h = 0: ZeroDivisionError) and takes
 *     n = int(math.ceil(h / h_max - 1e-9)) substeps without a limit: an infinite h
 *     raises OverflowError, and a long step at a small h_max runs for minutes (h_max
 *     = 1e-6 s, the table's least, and h = 20 s: 2e7 substeps); refused above
 *     ABSORBER_MAX_SUBSTEPS (the slaves' own limit, 100000, is lower);
 *   - linalg.expm raises OverflowError when the regime matrix has an infinite norm
 *     (L_i = 1e-308 H, below the table's range: K_gen G / L_i overflows); an update
 *     of non-finite entries would make the state NaN silently: both refused.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "absorber.h"
#include "endstop.h"
#include "friction.h"
#include "linalg.h"
#include "pymath.h"
#include "textlog.h"

/* ------------------------------------------------------------------ helpers */

/* the regime tuple (pol, band, fwd, cond, bz) of Absorber.regime and decode */
typedef struct {
    int pol, band, fwd, cond, bz;
} RegimeKey;

/* ------------------------------------------------------------------ set-up */

/* Absorber._derive */
static void derive(Absorber *a) {
    const SpEhsaParams *p = &a->p;
    int em = p->efficiency_model;
    int fwd;
    a->G = drivetrain_gear_ratio(p->r_pp, p->k_ec, p->k_mul);
    a->M0 = drivetrain_reflected_mass(p, drivetrain_unit_factors());
    a->mode = p->load_mode;
    for (fwd = 1; fwd >= 0; fwd--) {
        StageFactors f = drivetrain_stage_factors(p, fwd, em);
        a->M[fwd] = drivetrain_reflected_mass(p, f);
        a->B[fwd] = drivetrain_torque_gain(p, f);
    }
    a->use_direction = em == 1;
    a->hb = 0.5 * p->backlash;
    a->eps = p->omega_eps;
    a->Vd = 2.0 * p->V_f;
    a->kc = p->k_c;
    a->cc = p->c_c;
    a->KgG = p->K_gen * a->G;
    a->stroke = p->stroke;
    {   /* the belt mode at the lightest reflected mass (absorber.BELT_RESOLVE) */
        const double m_min = fmin(a->M[1], a->M[0]);
        const double zeta_b = p->c_c / (2.0 * sqrt(p->k_c * m_min));
        a->omega_b = sqrt(p->k_c / m_min);
        a->h_max = zeta_b < 1.0 ? fmin(p->h_max, ABSORBER_BELT_RESOLVE / a->omega_b) : p->h_max;
    }
    a->Ri = p->R_i;
    a->Li = p->L_i;
    a->stiff_hh = 0.5 * ABSORBER_STIFF_PIECE * p->L_i;
    a->half_M0 = 0.5 * a->M0;
    a->half_Li = 0.5 * p->L_i;
    a->dK = p->K_i - p->K_gen;
    a->has_fric = p->T_cu != 0.0 || p->f_vi != 0.0;
    a->output_mode = p->output_mode;
    a->Ki = p->K_i;
}

void absorber_cache_clear(Absorber *a) {
    int j;
    a->cache.n_tables = 0;
    a->cache.n_entries = 0;
    for (j = 0; j <= ABSORBER_MAX_DEPTH; j++) {
        a->cache.recent[j] = 0;
    }
}

void absorber_init(Absorber *a, const SpEhsaParams *p) {
    memset(a, 0, sizeof *a);
    a->p = *p;
    derive(a);
    absorber_cache_clear(a);
    absorber_start(a, 0.0, 0.0, 5.0, 0.0);
}

/* ---------------------------------------------------------------- regimes */

/* Absorber.regime: the key as a tuple (used by start and terminal_voltage) */
static RegimeKey regime(const Absorber *a, double d, double u, double i, double v, double v_bus) {
    RegimeKey k;
    double w = a->G * u;
    double eps = a->eps;
    double hb = a->hb;
    double fb;
    k.band = w > eps ? 1 : (w < -eps ? -1 : 0);
    k.pol = a->mode == 0 ? (u >= 0.0 ? 1 : -1) : 1;
    if (hb == 0.0) {
        k.bz = 1;
        fb = a->kc * d + a->cc * (v - u);
    } else {
        k.bz = d > hb ? 1 : (d < -hb ? -1 : 0);
        fb = k.bz ? a->kc * (d - (double)k.bz * hb) + a->cc * (v - u) : 0.0;
    }
    k.fwd = a->use_direction ? fb * u >= 0.0 : 1;
    if (a->mode == 2) {
        if (i > 0.0) {
            k.cond = 1;
        } else if (i < 0.0) {
            k.cond = -1;
        } else {
            double emf = a->KgG * u;
            double th = v_bus + a->Vd;
            k.cond = emf > th ? 1 : (emf < -th ? -1 : 0);
        }
    } else {
        k.cond = 1;
    }
    return k;
}

/* Absorber._make_code's closure: the regime as pol + 2 (band+1) + 6 fwd
 * + 12 (cond+1) + 36 (bz+1), computed as the closure does (the hot path) */
static int regime_code(const Absorber *a, double d, double u, double i, double v, double v_bus) {
    double w = a->G * u;
    double eps = a->eps, hb = a->hb;
    double fb;
    int c = w > eps ? 4 : (w < -eps ? 0 : 2);
    if (u >= 0.0 || a->mode != 0) {
        c += 1;
    }
    if (hb == 0.0) {
        c += 72;
        fb = a->kc * d + a->cc * (v - u);
    } else if (d > hb) {
        c += 72;
        fb = a->kc * (d - hb) + a->cc * (v - u);
    } else if (d < -hb) {
        fb = a->kc * (d + hb) + a->cc * (v - u);
    } else {
        c += 36;
        fb = 0.0;
    }
    if (fb * u >= 0.0 || !a->use_direction) {
        c += 6;
    }
    if (a->mode == 2) {
        if (i > 0.0) {
            c += 24;
        } else if (i == 0.0) {
            double emf = a->KgG * u;
            double th = v_bus + a->Vd;
            c += emf > th ? 24 : (emf < -th ? 0 : 12);
        }
    } else {
        c += 24;
    }
    return c;
}

/* Absorber.decode */
static RegimeKey decode(int code) {
    RegimeKey k;
    k.pol = code % 2 ? 1 : -1;
    k.band = (code / 2) % 3 - 1;
    k.fwd = (code / 6) % 2;
    k.cond = (code / 12) % 3 - 1;
    k.bz = code / 36 - 1;
    return k;
}

/* Absorber._resistance */
static double resistance(const Absorber *a, RegimeKey key, double R_load) {
    const SpEhsaParams *p = &a->p;
    if (a->mode == 0) {
        return p->R_i + (key.pol > 0 ? p->R_comp : p->R_ext);
    }
    if (a->mode == 1) {
        return p->R_i + R_load;
    }
    return p->R_i;
}

/* Absorber._quasi_static_current */
static double quasi_static_current(const Absorber *a, RegimeKey key, double u, double R_load, double v_bus) {
    const SpEhsaParams *p = &a->p;
    double emf = p->K_gen * a->G * u;
    int cond = key.cond;
    double R = resistance(a, key, R_load);
    if (a->mode == 2) {
        return cond ? (double)cond * py_max(0.0, fabs(emf) - (v_bus + a->Vd)) / R : 0.0;
    }
    return emf / R;
}

/* Absorber.start */
void absorber_start(Absorber *a, double x, double v, double R_load, double v_bus) {
    AbsorberState *s = &a->s;
    RegimeKey key;
    int k;
    s->t = 0.0;
    s->d = 0.0;
    s->u = v;
    s->i = 0.0;
    key = regime(a, 0.0, v, 0.0, v, v_bus);
    s->i = quasi_static_current(a, key, v, R_load, v_bus);
    s->x = x;
    s->v = v;
    s->R_load = R_load;
    s->v_bus = v_bus;
    s->Voff = v_bus + a->Vd;
    s->steps = 0;
    s->F_mean = 0.0;
    s->has_F_mean_prev = 0;
    s->F_mean_prev = 0.0;
    s->F_end = s->F_belt = s->F_stop = s->F_out = 0.0;
    for (k = 0; k < N_TERMS; k++) {
        s->E[k] = 0.0;
    }
    s->E_stored0 = absorber_stored_energy(a);
    s->P_mech = 0.0;
    s->P_elec = 0.0;
    s->P_elec_inst = 0.0;
    s->outside = x < 0.0 || x > a->p.stroke;
    s->stop_hits = 0;
}

/* ---------------------------------------------------------------- update */

/* Absorber.system: (A, Bw) of s' = A s + Bw w, s = (d, u, i), w = (v, 1, V_off) */
static void system_matrices(const Absorber *a, RegimeKey key, double R_load, double A[3][3], double Bw[3][3]) {
    const SpEhsaParams *p = &a->p;
    double M = a->M[key.fwd], B = a->B[key.fwd], G = a->G;
    double k = key.bz ? p->k_c : 0.0;
    double c = key.bz ? p->c_c : 0.0;
    double delta = (double)key.bz * a->hb;
    double cf, t0, L, R;
    int r, col;
    friction_affine(key.band, p->T_cu, p->f_vi, a->eps, &cf, &t0);
    L = p->L_i;
    R = resistance(a, key, R_load);
    A[0][0] = 0.0;
    A[0][1] = -1.0;
    A[0][2] = 0.0;
    A[1][0] = k / M;
    A[1][1] = -(c + B * cf * G) / M;
    A[1][2] = -B * p->K_i / M;
    A[2][0] = 0.0;
    A[2][1] = p->K_gen * G / L;
    A[2][2] = -R / L;
    for (r = 0; r < 3; r++) {
        for (col = 0; col < 3; col++) {
            Bw[r][col] = 0.0;
        }
    }
    Bw[0][0] = 1.0;
    Bw[1][0] = c / M;
    Bw[1][1] = (-k * delta - B * t0) / M;
    if (a->mode == 2) {
        if (key.cond == 0) {
            A[2][0] = A[2][1] = A[2][2] = 0.0;    /* the bridge blocks: i stays 0 */
        } else {
            Bw[2][2] = (double)(-key.cond) / L;
        }
    }
}

/* Absorber._update uncached: the exact update of one regime over h from the
 * exponential of the augmented 12 x 12 matrix [[A h, Bw h, 0], [0, 0, I h], [0, 0, 0]]
 * of z = (d, u, i, v, 1, V_off): its first three rows of the upper-left block are
 * the next state, its upper-right block psi the integrals over the piece, of which
 * the impulse row k (psi_d - delta psi_1) + c (psi_v - psi_u) is formed; then the
 * energy coefficients premultiplied as the booking would. Returns -1 where expm
 * fails or the update is not finite (see the file head). */
static int make_update(const Absorber *a, int code, double R_load, double h, AbsorberUpdate *up) {
    enum { n = 6 };
    RegimeKey key = decode(code);
    double A[3][3], Bw[3][3];
    LinalgMat big, E;
    double k, c, delta, hh, R;
    int r, col, j;
    system_matrices(a, key, R_load, A, Bw);
    memset(&big, 0, sizeof big);
    for (r = 0; r < 3; r++) {
        for (col = 0; col < 3; col++) {
            big.m[r][col] = A[r][col] * h;
            big.m[r][3 + col] = Bw[r][col] * h;
        }
    }
    for (r = 0; r < n; r++) {
        big.m[r][n + r] = h;
    }
    if (linalg_expm(2 * n, &big, &E) != 0) {
        return -1;
    }
    for (r = 0; r < 3; r++) {
        for (j = 0; j < n; j++) {
            up->P[r][j] = E.m[r][j];
        }
    }
    k = key.bz ? a->p.k_c : 0.0;
    c = key.bz ? a->p.c_c : 0.0;
    delta = (double)key.bz * a->hb;
    /* psi[r][j] = E[r][n + j] */
    for (j = 0; j < n; j++) {
        up->imp[j] = k * (E.m[0][n + j] - delta * E.m[4][n + j]) + c * (E.m[3][n + j] - E.m[1][n + j]);
    }
    friction_affine(key.band, a->p.T_cu, a->p.f_vi, a->eps, &up->cf, &up->t0);
    hh = 0.5 * h;
    R = resistance(a, key, R_load);
    up->hdM = (a->M[key.fwd] - a->M0) * 0.5;
    up->dfhh = (a->B[key.fwd] / a->G - 1.0) * hh;
    up->R = R;
    up->cond = key.cond;
    up->contact = key.bz != 0;
    up->RmRi = R - a->Ri;
    up->cchh = a->cc * hh;
    up->hh = hh;
    up->half_k = 0.5 * k;
    up->delta = delta;
    for (r = 0; r < 3; r++) {
        for (j = 0; j < n; j++) {
            if (!isfinite(up->P[r][j])) {
                return -1;
            }
        }
    }
    for (j = 0; j < n; j++) {
        if (!isfinite(up->imp[j])) {
            return -1;
        }
    }
    return 0;
}

/* Absorber._table + tab.get(code) / tab[code] = _update(...): the update of regime
 * code over h (R_load keyed in load_mode 1 only), computed on first use. The table
 * of the last piece at the same depth is tried first (a step at a fixed h finds it at
 * once), then the others; keys compare as the Python's dict compares floats (==).
 * NULL where make_update fails. */
static const AbsorberUpdate *lookup(Absorber *a, int code, double R_load, double h, int depth) {
    AbsorberCache *k = &a->cache;
    double Rk = a->mode == 1 ? R_load : 0.0;
    int t = k->recent[depth], e;
    AbsorberCacheTable *tab;
    AbsorberUpdate *up;
    if (!(t < k->n_tables && k->table[t].h == h && k->table[t].R_load == Rk)) {
        for (t = 0; t < k->n_tables; t++) {
            if (k->table[t].h == h && k->table[t].R_load == Rk) {
                break;
            }
        }
        if (t == k->n_tables) {
            if (t == ABSORBER_CACHE_TABLES) {
                absorber_cache_clear(a);
                t = 0;
            }
            tab = &k->table[t];
            tab->h = h;
            tab->R_load = Rk;
            memset(tab->entry, 0, sizeof tab->entry);
            k->n_tables = t + 1;
        }
        k->recent[depth] = t;
    }
    tab = &k->table[t];
    e = tab->entry[code];
    if (e != 0) {
        return &k->upd[e - 1];
    }
    if (k->n_entries == ABSORBER_CACHE_ENTRIES) {      /* full: empty it, keep this table */
        absorber_cache_clear(a);
        tab = &k->table[0];
        tab->h = h;
        tab->R_load = Rk;
        memset(tab->entry, 0, sizeof tab->entry);
        k->n_tables = 1;
    }
    up = &k->upd[k->n_entries];
    if (make_update(a, code, R_load, h, up) != 0) {
        return NULL;
    }
    tab->entry[code] = (short)(++k->n_entries);
    return up;
}

/* ------------------------------------------------------------------ stepping */

/* Absorber._advance: advance the internal state over h; where the end of the piece
 * is in another regime, halve it (to MAX_DEPTH) and advance the halves instead; book
 * the energy of the accepted piece. switched: the regime changed at the start of h
 * (a new R_load), so the first half is halved again down to MAX_DEPTH. *impulse is
 * the Python's self._impulse. Returns -1 where an update cannot be formed. */
static int advance(Absorber *a, double h, int depth, int switched, double *impulse) {
    AbsorberState *s = &a->s;
    const AbsorberUpdate *up;
    const double *P0, *P1, *P2, *imp;
    double v, d, u, i, k0, k1, k2, ki, d1, u1, i1, G, w0, w1, tf0, tf1, Ki, ii, hh, dimp;
    double e_fric, e_gear, e_machine, e_copper, e_elec, e_diode, e_belt, spring, dissipated;
    int code, blocked, mode2 = a->mode == 2;
    if (switched && depth < ABSORBER_MAX_DEPTH) {
        if (advance(a, 0.5 * h, depth + 1, 1, impulse) != 0) {
            return -1;
        }
        return advance(a, 0.5 * h, depth + 1, 0, impulse);
    }
    v = s->v;
    d = s->d;
    u = s->u;
    i = s->i;
    code = regime_code(a, d, u, i, v, s->v_bus);
    up = lookup(a, code, s->R_load, h, depth);
    if (up == NULL) {
        return -1;
    }
    P0 = up->P[0];
    P1 = up->P[1];
    P2 = up->P[2];
    imp = up->imp;
    hh = up->hh;
    if (mode2) {        /* only the bridge has a voltage input (V_off) */
        double z5 = s->Voff;
        k0 = P0[4] + P0[5] * z5;
        k1 = P1[4] + P1[5] * z5;
        k2 = P2[4] + P2[5] * z5;
        ki = imp[4] + imp[5] * z5;
    } else {
        k0 = P0[4];
        k1 = P1[4];
        k2 = P2[4];
        ki = imp[4];
    }
    d1 = P0[0] * d + P0[1] * u + P0[2] * i + P0[3] * v + k0;
    u1 = P1[0] * d + P1[1] * u + P1[2] * i + P1[3] * v + k1;
    i1 = P2[0] * d + P2[1] * u + P2[2] * i + P2[3] * v + k2;
    blocked = 0;
    if (mode2 && up->cond && i1 * (double)up->cond < 0.0) {
        i1 = 0.0;       /* the conducting diode pair blocks as its current reaches zero */
        blocked = 1;    /* a regime change inside the piece, even where the end reads as conducting */
    }
    if (depth < ABSORBER_MAX_DEPTH && (blocked || regime_code(a, d1, u1, i1, v, s->v_bus) != code)) {
        if (advance(a, 0.5 * h, depth + 1, 0, impulse) != 0) {
            return -1;
        }
        return advance(a, 0.5 * h, depth + 1, 0, impulse);
    }
    dimp = imp[0] * d + imp[1] * u + imp[2] * i + imp[3] * v + ki;
    *impulse += dimp;
    s->d = d1;
    s->u = u1;
    s->i = i1;
    /* energy of the piece */
    G = a->G;
    w0 = G * u;
    w1 = G * u1;
    tf0 = up->cf * w0 + up->t0;
    tf1 = up->cf * w1 + up->t0;
    e_fric = a->has_fric ? hh * (tf0 * w0 + tf1 * w1) : 0.0;
    Ki = a->Ki;
    e_gear = up->hdM * (u1 * u1 - u * u) + up->dfhh * ((Ki * i + tf0) * w0 + (Ki * i1 + tf1) * w1);
    e_machine = a->dK != 0.0 ? a->dK * hh * (w0 * i + w1 * i1) : 0.0;
    ii = hh * (i * i + i1 * i1);
    if (mode2) {
        double ai = hh * (fabs(i) + fabs(i1));
        e_copper = up->R * ii;
        e_diode = a->Vd * ai;
        e_elec = s->v_bus * ai;
        s->P_elec_inst = s->v_bus * fabs(i1);
    } else {
        if (up->R * hh > a->stiff_hh) {
            /* more than STIFF_PIECE electrical time constants: where the trapezoid of
             * i^2 books more than STIFF_EXCESS times the loop's power balance
             * (converted energy less the inductance's gain), the current was a
             * transient shorter than the piece: book the balance (absorber._advance) */
            double eR = a->KgG * hh * (u * i + u1 * i1) + 0.5 * a->Li * (i * i - i1 * i1);
            if (up->R * ii > ABSORBER_STIFF_EXCESS * eR) {
                ii = eR > 0.0 ? eR / up->R : 0.0;
            }
        }
        e_copper = a->Ri * ii;
        e_elec = up->RmRi * ii;
        e_diode = 0.0;
        s->P_elec_inst = up->RmRi * i1 * i1;
    }
    if (up->contact) {
        double s0 = v - u, s1 = v - u1, de0 = d - up->delta, de1 = d1 - up->delta;
        e_belt = up->cchh * (s0 * s0 + s1 * s1);
        spring = up->half_k * (de1 * de1 - de0 * de0);
    } else {
        e_belt = spring = 0.0;
    }
    /* no piece delivers more than it dissipated (exact: the work at the clamp less what
     * the rotor, the belt spring and the inductance stored); where its trapezoids do (a
     * transient spanning the piece), every book is scaled to it (absorber._advance) */
    dissipated = v * dimp - (a->half_M0 * (u1 * u1 - u * u) + spring + a->half_Li * (i1 * i1 - i * i));
    if (e_elec > dissipated && e_elec > 0.0) {
        double booked = e_fric + e_gear + e_machine + e_copper + e_elec + e_diode + e_belt, k;
        if (dissipated > 0.0) {
            k = booked > dissipated ? dissipated / booked : 1.0;
        } else {
            k = a->use_direction ? 0.0 : 1.0;
        }
        e_fric *= k;
        e_gear *= k;
        e_machine *= k;
        e_copper *= k;
        e_elec *= k;
        e_diode *= k;
        e_belt *= k;
    }
    if (a->has_fric) {
        s->E[TERM_fric] += e_fric;
    }
    s->E[TERM_gear] += e_gear;
    if (a->dK != 0.0) {
        s->E[TERM_machine] += e_machine;
    }
    s->E[TERM_copper] += e_copper;
    s->E[TERM_elec] += e_elec;
    if (mode2) {
        s->E[TERM_diode] += e_diode;
    }
    if (up->contact) {
        s->E[TERM_belt] += e_belt;
    }
    return 0;
}

/* Absorber.belt_force */
static double belt_force(const Absorber *a, double d, double u, double v) {
    const SpEhsaParams *p = &a->p;
    double hb = a->hb;
    if (d > hb || hb == 0.0) {
        return p->k_c * (d - hb) + p->c_c * (v - u);
    }
    if (d < -hb) {
        return p->k_c * (d + hb) + p->c_c * (v - u);
    }
    return 0.0;
}

/* Absorber._stop_events: count an excursion out of the stroke and say so once */
static void stop_events(Absorber *a, TextLog *log, double x0, double x1) {
    AbsorberState *s = &a->s;
    double stroke = a->p.stroke;
    int out = x1 < 0.0 || x1 > stroke || x0 < 0.0 || x0 > stroke;
    if (out && !s->outside) {
        const char *side;
        s->stop_hits += 1;
        side = py_max(x0, x1) > stroke ? "full compression (x > stroke)" : "full extension (x < 0)";
        textlog_add(log, "stroke left at t = %.6g s towards %s: x = %.6g m, stroke = %g m; the end stop"
                 " takes the load", py_fmt(s->t), side, py_fmt(x1), py_fmt(stroke));
    }
    s->outside = x1 < 0.0 || x1 > stroke;
}

/* Absorber.step */
int absorber_step(Absorber *a, double x, double v, double R_load, double v_bus, double h,
                  char *msg, size_t msg_size) {
    AbsorberState *s = &a->s;
    AbsorberState saved;
    TextLog log;
    double x0, vc, e_mech0, e_elec0, impulse, hm, x1, stroke, imp_stop, f_stop_end, prev, f_mean, fb;
    double n_real = 1.0;
    int has_prev, om, switched;

    textlog_open(&log, msg, msg_size);
    hm = a->h_max;
    if (h > hm) {
        n_real = ceil(h / hm - 1e-9);
    }
    if (!(h > 0.0 && isfinite(h)) || !(n_real <= ABSORBER_MAX_SUBSTEPS)) {
        textlog_add(&log, "step h = %g s refused by the absorber: it must be finite, > 0 and need at most"
                 " %g substeps of h_max = %g s", py_fmt(h), ABSORBER_MAX_SUBSTEPS, py_fmt(hm));
        return -1;
    }
    saved = *s;
    x0 = s->x;          /* the previous hold's end point x_end */
    vc = v + (x - x0) / h;
    s->v = vc;
    /* a new R_load (mode 1) switches the load at t_k: the first piece is located as
     * a regime switch at t_k would be */
    switched = a->mode == 1 && R_load != s->R_load;
    s->R_load = R_load;
    s->v_bus = v_bus;
    s->Voff = v_bus + a->Vd;
    e_mech0 = s->E[TERM_mech];
    e_elec0 = s->E[TERM_elec];
    impulse = 0.0;
    if (h <= hm) {
        if (advance(a, h, 0, switched, &impulse) != 0) {
            goto failed;
        }
    } else {
        long n = n_real < 1.0 ? 1 : (long)n_real, j;
        double hs = h / (double)n;
        for (j = 0; j < n; j++) {
            if (advance(a, hs, 0, j == 0 && switched, &impulse) != 0) {
                goto failed;
            }
        }
    }
    x1 = x + v * h;     /* = x0 + vc h up to rounding; the hold's end is the contract */
    stroke = a->stroke;
    /* the end stops follow the clamp's path x0 + vc t, as the belt does */
    if (0.0 <= x0 && x0 <= stroke && 0.0 <= x1 && x1 <= stroke) {
        imp_stop = f_stop_end = 0.0;
    } else {
        double loss_stop;
        endstop_step(x0, vc, h, stroke, a->p.k_stop, a->p.c_stop, &imp_stop, &loss_stop, &f_stop_end);
        s->E[TERM_stop] += loss_stop;
    }
    s->E[TERM_mech] += vc * (impulse + imp_stop);
    has_prev = s->steps != 0;
    prev = has_prev ? s->F_mean : 0.0;
    s->has_F_mean_prev = has_prev;
    s->F_mean_prev = prev;
    f_mean = s->F_mean = (impulse + imp_stop) / h;
    s->steps += 1;
    fb = a->hb == 0.0 ? a->kc * s->d + a->cc * (vc - s->u) : belt_force(a, s->d, s->u, vc);
    s->F_belt = fb;
    s->F_end = fb + f_stop_end;
    s->F_stop = f_stop_end;
    om = a->output_mode;
    if (om == 1 || (om == 2 && !has_prev)) {
        s->F_out = f_mean;
    } else if (om == 2) {
        s->F_out = 2.0 * f_mean - prev;
    } else {
        s->F_out = s->F_end;
    }
    s->t += h;
    s->x = x1;
    s->P_mech = (s->E[TERM_mech] - e_mech0) / h;
    s->P_elec = (s->E[TERM_elec] - e_elec0) / h;
    if (s->outside || !(0.0 <= x1 && x1 <= stroke && 0.0 <= x0 && x0 <= stroke)) {
        stop_events(a, &log, x0, x1);
    }
    return log.count;

failed:
    *s = saved;
    textlog_open(&log, msg, msg_size);
    textlog_add(&log, "step h = %g s refused by the absorber: a regime's update matrix is not finite"
             " (check L_i, h_max and R_load against the other parameters)", py_fmt(h));
    return -1;
}

/* ------------------------------------------------------------------ outputs */

/* Absorber.stored_energy: 0.5 M0 u**2 + 0.5 k_c de de + 0.5 L_i i**2 + end stops */
double absorber_stored_energy(const Absorber *a) {
    const SpEhsaParams *p = &a->p;
    const AbsorberState *s = &a->s;
    double d = s->d, hb = a->hb;
    double de = d > hb ? d - hb : (d < -hb ? d + hb : 0.0);
    return 0.5 * a->M0 * py_square(s->u) + 0.5 * p->k_c * de * de + 0.5 * p->L_i * py_square(s->i)
           + endstop_energy(s->x, p->stroke, p->k_stop);
}

/* Absorber.loss_energy: sum over LOSS_TERMS (3.11 sum: from 0.0, left to right) */
double absorber_loss_energy(const Absorber *a) {
    const double *E = a->s.E;
    return 0.0 + E[TERM_gear] + E[TERM_fric] + E[TERM_machine] + E[TERM_copper] + E[TERM_diode]
           + E[TERM_belt] + E[TERM_stop];
}

/* Absorber.force_output */
double absorber_force_output(const Absorber *a, int output_mode) {
    const AbsorberState *s = &a->s;
    if (output_mode == 0) {
        return s->F_end;
    }
    if (output_mode == 2 && s->has_F_mean_prev) {
        return 2.0 * s->F_mean - s->F_mean_prev;
    }
    return s->F_mean;
}

/* Absorber.terminal_voltage */
double absorber_terminal_voltage(const Absorber *a) {
    const SpEhsaParams *p = &a->p;
    const AbsorberState *s = &a->s;
    double emf = p->K_gen * a->G * s->u;
    RegimeKey key;
    if (a->mode == 2) {
        if (s->i == 0.0) {
            return emf;
        }
        return copysign(s->v_bus + a->Vd, s->i);
    }
    key = regime(a, s->d, s->u, s->i, s->v, 0.0);
    return (resistance(a, key, s->R_load) - p->R_i) * s->i;
}
