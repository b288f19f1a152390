/* The battery circuit of Fig. 18 behind the bridge: state, stepping and energy
 * audit. The C image of fmu_src/battery/circuit.py, operation for operation, so that
 * it gives the Python's numbers to the last bit (the reasoning of the model is in the
 * Python module text; the C comments say how each function mirrors its Python).
 *
 *     i_in -> [C_bus] --+-- charge path R_s (BMS switch) -- battery (U_oc, R_0, R_1||C_1) -- aux load
 *                       +-- dump chopper (charge path open only)
 *
 * States v (bus), v_1 (polarisation), soc. Within a regime (charge path closed, aux
 * load on, chopper mode) the circuit is linear in s = (v, v_1) with w = (U_oc, i_in,
 * V_set) held, advanced by the implicit midpoint rule; a piece where the regime
 * changes or the controller switches is halved down to MAX_DEPTH.
 *
 * Memory: a Circuit holds no pointer and owns no memory; the caller allocates it
 * (sizeof(Circuit) = 19400 B on x86_64: the state 256 B, the update cache 17528 B,
 * the rows 1440 B, the parameters 144 B). Its parts:
 *   p      the parameters (set by circuit_init, fixed afterwards);
 *   Q .. rows  derived from p alone (circuit_init);
 *   s      the state proper: everything circuit.circuit_state_names() lists, the
 *          outputs included. Saving and restoring s (a plain struct copy) saves and
 *          restores the FMU state bit-exactly: s is all that a step reads or writes
 *          besides p, the derived values and the cache;
 *   cache  the implicit-midpoint updates, keyed by (base substep, depth, regime).
 *          Each entry is a pure function of its key and p, so a result never depends
 *          on what the cache holds: restoring s needs no cache work, and the cache
 *          need not be saved. circuit_cache_clear empties it (circuit_init does).
 * Instances are independent: no function keeps state outside its Circuit.
 *
 * Outputs of the FMU (circuit.py attribute -> field): v -> s.v (v_bus), v_t -> s.v_t
 * (v_batt), U -> s.U (u_oc), v1 -> s.v1 (v_1), soc -> s.soc, i_b -> s.i_b (i_batt),
 * i_dump, i_aux, V_set (v_set), E[k] -> s.E[TERM_k], P[k] -> s.P[TERM_k],
 * loss_energy() -> circuit_loss_energy (E_loss), stored_energy() - E_stored0
 * (E_stored), not closed (charge_open), aux_on, cutoffs; calculated parameters
 * circuit_h_couple_max, circuit_tau_bus.
 */
#ifndef BATTERY_CIRCUIT_H
#define BATTERY_CIRCUIT_H

#include <stddef.h>

#include "params.h"
#include "cell.h"

/* circuit.MAX_DEPTH: a piece is halved at most this many times */
#define CIRCUIT_MAX_DEPTH 8

/* regimes (charge path closed, aux load on, dump mode): index closed*6 + aux_on*3 + mode
 * (8 of the 12 occur: with the path closed the chopper is off) */
#define CIRCUIT_N_REGIMES 12

/* circuit_step refuses a step that needs more substeps of h_sub than this, where
 * the Python would run for hours or raise (h / h_sub overflowing): 1e7 substeps are
 * 5000 s at the default h_sub (0.5 ms), 1000 s at the smallest the documented
 * parameter ranges give (0.1 ms), and take about 1 s of CPU here (x86_64, measured;
 * about 4 times that where the BMS chatters between V_max and V_rec) */
#define CIRCUIT_MAX_SUBSTEPS 1e7

/* circuit.ENERGY_TERMS in order: the keys of E (energies since start [J]) and P
 * (means over the last step [W]) */
enum { TERM_in, TERM_batt, TERM_dump, TERM_aux, TERM_R_s, TERM_R_0, TERM_R_1, N_TERMS };

/* circuit.rows(key): the affine rows of one regime */
typedef struct {
    TerminalRows t;     /* v_t, i_c, i_aux, i_b over (v, v_1, U_oc) */
    double g_d, k_d;    /* "i_dump": i_dump = g_d v + k_d V_set */
    double g_s;         /* "g_s": charge-path conductance [S] */
} RegimeRows;

/* the state proper: circuit.circuit_state_names(), in that order */
typedef struct {
    double t;           /* time since start [s] */
    double v;           /* bus voltage [V] */
    double v1;          /* polarisation voltage [V] */
    double soc;         /* state of charge [1] */
    double i_in;        /* input current held over the last step [A] */
    int closed;         /* charge path closed (0/1) */
    int aux_on;         /* auxiliary load connected (0/1) */
    double V_set;       /* dump chopper setpoint [V] */
    long long cutoffs;  /* times the charge path has opened */
    long long steps;    /* communication steps taken */
    int soc_out;        /* soc outside [0, 1] after the last step (0/1) */
    double E[N_TERMS];  /* energies since start [J] */
    double E_stored0;   /* stored energy at start [J] */
    double P[N_TERMS];  /* mean powers over the last step [W] */
    double U;           /* outputs at the end of the step (_observe): U_oc [V], */
    double v_t;         /* terminal voltage [V], */
    double i_c;         /* charge path current [A], */
    double i_b;         /* battery current [A], */
    double i_aux;       /* aux load current [A], */
    double i_dump;      /* dump current [A], */
    int dump_mode;      /* chopper mode (DUMP_OFF, DUMP_REGULATING, DUMP_FULL) */
} CircuitState;

/* circuit._update's value: s1 = phi s0 + gam w */
typedef struct {
    double phi[2][2];
    double gam[2][3];
} CircuitUpdate;

/* two slots of base substep hs = h/n (a host alternating two step sizes keeps both);
 * per slot one entry per depth and regime, filled on first use */
#define CIRCUIT_CACHE_SLOTS 2
typedef struct {
    double hs[CIRCUIT_CACHE_SLOTS];
    int used[CIRCUIT_CACHE_SLOTS];
    int recent;         /* slot of the last step */
    unsigned char valid[CIRCUIT_CACHE_SLOTS][CIRCUIT_MAX_DEPTH + 1][CIRCUIT_N_REGIMES];
    CircuitUpdate upd[CIRCUIT_CACHE_SLOTS][CIRCUIT_MAX_DEPTH + 1][CIRCUIT_N_REGIMES];
} CircuitCache;

typedef struct {
    BatteryParams p;
    /* derived from p (circuit._derive) */
    double Q;           /* capacity [A.s] */
    double G_aux_on;    /* aux load conductance when on [S] */
    double h_sub;       /* internal substep limit [s] */
    int latch;          /* dump_latch == 1 */
    RegimeRows rows[CIRCUIT_N_REGIMES];
    CircuitState s;
    CircuitCache cache;
} Circuit;

/* Circuit(p): copy the parameters, derive, empty the cache, start(0). p must have
 * passed the range and cross checks of params.TABLE / params.cross_check. */
void circuit_init(Circuit *c, const BatteryParams *p);

/* Circuit.start: (re)start at rest with input i_in [A]; energies zero. */
void circuit_start(Circuit *c, double i_in);

/* Circuit.step: advance over one communication step h [s] with i_in [A] held.
 * Returns the number of event texts (0 normally); the texts, worded as the Python's,
 * go into msg joined by '\n' and NUL-terminated (msg may be NULL when msg_size is
 * 0); msg holds the first texts that fit whole (the rest are counted, not
 * written).
 * Events are rare in normal use; a BMS chattering between V_max and V_rec can give
 * up to two per accepted piece (tens per step, ~150 B each), so a glue buffer of
 * 16 kB holds the common cases and should say how many were not written.
 * Returns -1 and leaves the state untouched (msg: the reason) when h is not finite
 * and > 0 or needs more than CIRCUIT_MAX_SUBSTEPS substeps: the glue checks h
 * first, this only keeps the physics from dividing by zero or looping for ever. */
int circuit_step(Circuit *c, double i_in, double h, char *msg, size_t msg_size);

/* Circuit.stored_energy: energy in C_bus and C_1 [J]. */
double circuit_stored_energy(const Circuit *c);

/* Circuit.loss_energy: resistive losses since start [J] (R_s, R_0, R_1). */
double circuit_loss_energy(const Circuit *c);

/* Circuit.balance_residual: E_in - (E_batt + E_dump + E_aux + stored change +
 * losses) [J]; round-off only. */
double circuit_balance_residual(const Circuit *c);

/* empty the update cache (needed only when p changes: circuit_init does it) */
void circuit_cache_clear(Circuit *c);

/* calculated parameter h_couple_max = coupling.h_stable(R_src, C_bus) [s] */
double circuit_h_couple_max(const BatteryParams *p);

/* calculated parameter tau_bus = C_bus (R_s + R_0) [s], as the slave
 * (fmu_src/BatteryCircuit.py) computes it; the substep limit uses the smaller of
 * this and C_bus R_slope (circuit._derive) */
double circuit_tau_bus(const BatteryParams *p);

#endif /* BATTERY_CIRCUIT_H */
