/* The SP-EHSA absorber: state, exact per-regime stepping and energy audit. The C
 * image of fmu_src/sp_ehsa/absorber.py, operation for operation, so that it gives
 * the Python's numbers to the last bit (the reasoning of the model is in the Python
 * module text; the C comments say how each function mirrors its Python).
 *
 *     d' = v - u                                 belt stretch
 *     M u' = F_b - B (K_i i + tau_f(G u))        drivetrain, eq. (4) inertia
 *     L_i i' = K_gen G u - R i - V_off           generator and load
 *     F_b = k_c (d - delta) + c_c (v - u)        belt (zero inside the backlash)
 *     F   = F_b + F_stop(x, v)                   force on the mounts
 *
 * Within one regime (polarity, friction band, power-flow direction, bridge
 * conduction, belt contact) the system is linear and is advanced exactly by a
 * matrix exponential; a piece whose regime changes is halved down to MAX_DEPTH.
 *
 * Memory: an Absorber holds no pointer and owns no memory; the caller allocates it
 * (sizeof(Absorber) = 75712 B on x86_64: the state 256 B, the update cache 75048 B).
 * Its parts:
 *   p      the parameters (set by absorber_init, fixed afterwards);
 *   G .. Ki  derived from p alone (absorber._derive);
 *   s      the state proper: everything Absorber.STATE lists, the
 *          outputs included. Saving and restoring s (a plain struct copy) saves and
 *          restores the FMU state bit-exactly: s is all that a step reads or writes
 *          besides p, the derived values and the cache;
 *   cache  the exact updates, keyed by (piece length h, R_load in load_mode 1,
 *          regime code), as the Python's dict of dicts. Each entry is a pure function
 *          of its key and p, so a result never depends on what the cache holds:
 *          restoring s needs no cache work, and the cache need not be saved.
 *          absorber_cache_clear empties it (absorber_init does).
 * Instances are independent: no function keeps state outside its Absorber.
 * Cost: about 540 instructions per 1 ms step of the bench sine once the cache holds
 * what the sine visits (benchmarks/native/callgrind_absorber.py); a cache miss costs
 * one 12 x 12 expm, about 200000.
 *
 * Outputs of the FMU (fmu_src/SpEhsa.py VARIABLES getter -> C):
 *   F -> s.F_out, F_end -> s.F_end, F_mean -> s.F_mean, F_stop -> s.F_stop,
 *   omega_gen -> G * s.u, u_gen -> absorber_terminal_voltage, i_gen -> s.i,
 *   i_dc -> fabs(s.i) if p.load_mode == 2 else 0, P_elec -> s.P_elec,
 *   P_mech -> s.P_mech, E_<k> -> s.E[TERM_<k>], E_loss -> absorber_loss_energy,
 *   E_stored -> absorber_stored_energy - s.E_stored0, d_belt -> s.d,
 *   stop_hits -> s.stop_hits; calculated parameters m_eq -> drivetrain_m_eq(p),
 *   c_eq_comp / c_eq_ext -> generator_c_eq(p, p.R_comp / p.R_ext).
 *
 * (TERM_* and N_TERMS are also the names native/battery/circuit.h uses: include
 * only one of the two in a translation unit.)
 */
#ifndef SP_EHSA_ABSORBER_H
#define SP_EHSA_ABSORBER_H

#include <stddef.h>

#include "params.h"
#include "drivetrain.h"
#include "generator.h"

/* absorber.MAX_DEPTH: regime changes located to h / 2**MAX_DEPTH */
#define ABSORBER_MAX_DEPTH 7

/* absorber.STIFF_PIECE: a piece longer than this many electrical time constants
 * may book its resistive energy from the loop's power balance (absorber._advance) */
#define ABSORBER_STIFF_PIECE 1.0
/* absorber.STIFF_EXCESS: ... where its trapezoid books more than this many times the
 * loop's power balance */
#define ABSORBER_STIFF_EXCESS 2.0
/* absorber.BELT_RESOLVE: a ringing belt mode caps the substep at this / omega_b */
#define ABSORBER_BELT_RESOLVE 2.0

/* regime codes, absorber._make_code: pol + 2 (band+1) + 6 fwd + 12 (cond+1) + 36 (bz+1) */
#define ABSORBER_N_CODES 108

/* absorber_step refuses a step that needs more substeps of h_max than this, where the
 * Python would loop for hours or raise (h / h_max overflowing in int(math.ceil(...))):
 * 1e7 substeps take about a second here */
#define ABSORBER_MAX_SUBSTEPS 1e7

/* absorber.ENERGY_TERMS in order ("mech", "elec") + LOSS_TERMS: the keys of E */
enum { TERM_mech, TERM_elec, TERM_gear, TERM_fric, TERM_machine, TERM_copper, TERM_diode,
       TERM_belt, TERM_stop, N_TERMS };

/* the state proper: Absorber.STATE, in that order */
typedef struct {
    double t;               /* time since start [s] */
    double d;               /* belt stretch [m] */
    double u;               /* pulley rim speed [m/s] */
    double i;               /* generator current [A] */
    double x;               /* stroke at the end of the last hold [m] */
    double v;               /* clamp speed of the last step [m/s] */
    long long steps;        /* communication steps since start */
    double F_mean;          /* mean force over the last step [N] */
    int has_F_mean_prev;    /* F_mean_prev is not None (0/1) */
    double F_mean_prev;     /* F_mean of the step before (when has_F_mean_prev) [N] */
    double F_end;           /* force at the end of the step [N] */
    double F_belt;          /* belt force at the end of the step [N] */
    double F_stop;          /* end-stop force at the end of the step [N] */
    double F_out;           /* F as output_mode has it [N] */
    double E[N_TERMS];      /* energies since start [J] (Python: E_mech, E_elec, ...) */
    double E_stored0;       /* stored energy at start [J] */
    double P_mech;          /* mean mechanical power over the last step [W] */
    double P_elec;          /* mean electrical power over the last step [W] */
    double P_elec_inst;     /* electrical power at the end of the last piece [W] */
    int outside;            /* the stroke is outside [0, stroke] (0/1) */
    long long stop_hits;    /* excursions out of the stroke */
    double R_load;          /* R_load held over the last step [Ohm] */
    double v_bus;           /* v_bus held over the last step [V] */
    double Voff;            /* V_off: v_bus + 2 V_f [V] */
} AbsorberState;

/* absorber._update's value: next-state rows P[r] and the impulse row imp, each
 * dotted with z = (d, u, i, v, 1, V_off), then the energy coefficients */
typedef struct {
    double P[3][6];
    double imp[6];
    double hdM;             /* (M[fwd] - M0) * 0.5 */
    double dfhh;            /* (B[fwd] / G - 1) * h/2 */
    double cf, t0;          /* friction_affine of the band */
    double R;               /* loop resistance of the regime [Ohm] */
    double RmRi;            /* R - R_i */
    double cchh;            /* c_c h/2 */
    double hh;              /* h/2 */
    double half_k;          /* k_c / 2 in contact, else 0 */
    double delta;           /* bz backlash/2: the spring's offset */
    int cond;               /* bridge conduction (-1, 0, 1) */
    int contact;            /* belt in contact (bz != 0) */
} AbsorberUpdate;

/* The Python's cache, a dict per step length (and R_load in load_mode 1) of dicts per
 * regime code, as tables of (h, R_load) whose slots per code index a pool of updates.
 * When the tables or the pool are full, everything is emptied (the Python empties its
 * cache at CACHE_LIMIT step lengths); a result never depends on that. */
#define ABSORBER_CACHE_TABLES 32
#define ABSORBER_CACHE_ENTRIES 256
typedef struct {
    double h;
    double R_load;                      /* 0 unless load_mode 1 */
    short entry[ABSORBER_N_CODES];      /* 1 + index into upd; 0: not computed yet */
} AbsorberCacheTable;

typedef struct {
    int n_tables;                       /* tables in use */
    int n_entries;                      /* updates in use */
    int recent[ABSORBER_MAX_DEPTH + 1]; /* the table of the last piece at each depth */
    AbsorberCacheTable table[ABSORBER_CACHE_TABLES];
    AbsorberUpdate upd[ABSORBER_CACHE_ENTRIES];
} AbsorberCache;

typedef struct {
    SpEhsaParams p;
    /* derived from p (absorber._derive) */
    double G;               /* gear ratio [rad/m] */
    double M0;              /* reflected mass, no stage factors [kg] */
    double M[2], B[2];      /* reflected mass and torque gain by forward (index 1) / backward (0) */
    int use_direction;      /* efficiency_model == 1 */
    int mode;               /* load_mode */
    int output_mode;
    int has_fric;           /* T_cu != 0 or f_vi != 0 */
    double hb;              /* backlash / 2 [m] */
    double eps;             /* omega_eps [rad/s] */
    double Vd;              /* 2 V_f [V] */
    double kc, cc;          /* k_c, c_c */
    double KgG;             /* K_gen G */
    double stroke;
    double h_max;           /* the internal substep: p.h_max, or BELT_RESOLVE / omega_b */
    double omega_b;         /* belt mode sqrt(k_c / min M) [rad/s] */
    double Ri;              /* R_i */
    double Li;              /* L_i */
    double stiff_hh;        /* STIFF_PIECE L_i / 2 */
    double half_M0, half_Li; /* M0 / 2, L_i / 2 */
    double dK;              /* K_i - K_gen */
    double Ki;              /* K_i */
    AbsorberState s;
    AbsorberCache cache;
} Absorber;

/* Absorber(p): copy the parameters, derive, empty the cache, start(0, 0, 5, 0).
 * p must have passed the range and cross checks of params.TABLE and the slave. */
void absorber_init(Absorber *a, const SpEhsaParams *p);

/* Absorber.start: (re)start at rest relative to the belt at stroke x [m], speed v
 * [m/s], with R_load [Ohm] and v_bus [V]; energies zero. */
void absorber_start(Absorber *a, double x, double v, double R_load, double v_bus);

/* Absorber.step: advance over one communication step h [s] with the first-order
 * hold x + v t and R_load, v_bus held. Returns the number of warning texts (0
 * normally, 1 when the stroke is left); the texts, worded as the Python's, go into
 * msg joined by '\n' and NUL-terminated (msg may be NULL when msg_size is 0); msg
 * holds the first texts that fit whole (the rest are counted, not written).
 * Returns -1 and leaves the state untouched (msg: the reason) where the Python
 * fails or would not finish: h not finite and > 0, more than ABSORBER_MAX_SUBSTEPS
 * substeps, or an update matrix that cannot be formed (not finite). The glue checks
 * h and the inputs first; this only keeps the physics from dividing by zero,
 * looping for ever or returning NaN silently. */
int absorber_step(Absorber *a, double x, double v, double R_load, double v_bus, double h,
                  char *msg, size_t msg_size);

/* Absorber.stored_energy: kinetic + belt spring + inductance + end-stop spring [J] */
double absorber_stored_energy(const Absorber *a);

/* Absorber.loss_energy: sum of the LOSS_TERMS energies [J] */
double absorber_loss_energy(const Absorber *a);

/* Absorber.terminal_voltage: generator terminal voltage [V] */
double absorber_terminal_voltage(const Absorber *a);

/* Absorber.force_output: F [N] as output_mode would give it */
double absorber_force_output(const Absorber *a, int output_mode);

/* empty the update cache (needed only when p changes: absorber_init does it) */
void absorber_cache_clear(Absorber *a);

/* calculated parameters: drivetrain_m_eq (drivetrain.h), generator_c_eq (generator.h) */

#endif /* SP_EHSA_ABSORBER_H */
