/* absorber_steps N [mode]: N steps of 1 ms of the bench sine (20 mm + 10 mm sin(2 pi t),
 * chord velocities, R_load 5 Ohm) through the native SpEhsa physics with the default
 * parameters (load_mode from the argument), after which it prints F and E_mech (so
 * that nothing is optimised away) and sizeof(Absorber).
 *
 * Per-step cost = difference of two runs' instruction counts over the difference of
 * their N (benchmarks/native/callgrind_absorber.py does that under callgrind), so the
 * start-up and the cache's first fills cancel out. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "absorber.h"

/* SPEHSA_DEFAULTS: the initializer of params.DEFAULTS, written by callgrind_absorber.py */
#include "defaults.h"
static const SpEhsaParams DEFAULTS = SPEHSA_DEFAULTS;

static Absorber absorber;

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 1000, k;
    SpEhsaParams p = DEFAULTS;
    double h = 1e-3, w = 2.0 * 3.14159265358979323846;
    char msg[512];
    if (argc > 2) {
        p.load_mode = atoi(argv[2]);
    }
    absorber_init(&absorber, &p);
    absorber_start(&absorber, 0.02, 0.01 * w, 5.0, 12.0);
    for (k = 0; k < n; k++) {
        double x0 = 0.02 + 0.01 * sin(w * (double)k * h);
        double x1 = 0.02 + 0.01 * sin(w * (double)(k + 1) * h);
        if (absorber_step(&absorber, x0, (x1 - x0) / h, 5.0, 12.0, h, msg, sizeof msg) < 0) {
            fprintf(stderr, "%s\n", msg);
            return 1;
        }
    }
    printf("F %.17g E_mech %.17g sizeof(Absorber) %zu sizeof(AbsorberState) %zu\n", absorber.s.F_out,
           absorber.s.E[TERM_mech], sizeof(Absorber), sizeof(AbsorberState));
    return 0;
}
