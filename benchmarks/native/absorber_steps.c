/* absorber_steps N [mode]: N steps of 1 ms of the bench sine (20 mm + 10 mm sin(2 pi t),
 * chord velocities, R_load 5 Ohm) through the native SpEhsa physics with the default
 * parameters (load_mode from the argument), after which it prints F and E_mech (so
 * that nothing is optimised away, and to compare platforms: the inputs use no libm)
 * and sizeof(Absorber).
 *
 * Per-step cost = difference of two runs' instruction counts over the difference of
 * their N (benchmarks/native/callgrind_absorber.py does that under callgrind), so the
 * start-up and the cache's first fills cancel out. */
#include <stdio.h>
#include <stdlib.h>

#include "absorber.h"

/* SPEHSA_DEFAULTS: the initializer of params.DEFAULTS, written by callgrind_absorber.py */
#include "defaults.h"
static const SpEhsaParams DEFAULTS = SPEHSA_DEFAULTS;

static Absorber absorber;

/* sin(2 pi t) for t in steps of 1 ms, from + and * alone (a Taylor polynomial on
 * [-pi/4, pi/4] after reduction by quarter periods, within 4e-15 of sin), so that every
 * platform's libm gives the physics the same inputs */
static double bench_sine(long k) {
    static const double pi = 3.14159265358979323846;
    long q = k % 1000, quarter = q / 250, r = q % 250;
    double y, y2, s, c;
    int use_cos = 0, neg = quarter >= 2;
    if (quarter % 2 == 1) {
        r = 250 - r;            /* sin(pi/2 + a) = sin(pi/2 - a) */
    }
    if (r > 125) {
        r = 250 - r;            /* sin(a) = cos(pi/2 - a) */
        use_cos = 1;
    }
    y = 2.0 * pi * (double)r / 1000.0;
    y2 = y * y;
    s = y * (1.0 - y2 / 6.0 * (1.0 - y2 / 20.0 * (1.0 - y2 / 42.0 * (1.0 - y2 / 72.0 * (1.0 - y2 / 110.0
        * (1.0 - y2 / 156.0 * (1.0 - y2 / 210.0 * (1.0 - y2 / 272.0))))))));
    c = 1.0 - y2 / 2.0 * (1.0 - y2 / 12.0 * (1.0 - y2 / 30.0 * (1.0 - y2 / 56.0 * (1.0 - y2 / 90.0
        * (1.0 - y2 / 132.0 * (1.0 - y2 / 182.0 * (1.0 - y2 / 240.0 * (1.0 - y2 / 306.0))))))));
    return (neg ? -1.0 : 1.0) * (use_cos ? c : s);
}

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 1000, k;
    SpEhsaParams p = DEFAULTS;
    double h = 1e-3, w = 2.0 * 3.14159265358979323846;   /* w: the start velocity only */
    char msg[512];
    if (argc > 2) {
        p.load_mode = atoi(argv[2]);
    }
    absorber_init(&absorber, &p);
    absorber_start(&absorber, 0.02, 0.01 * w, 5.0, 12.0);
    for (k = 0; k < n; k++) {
        double x0 = 0.02 + 0.01 * bench_sine(k);
        double x1 = 0.02 + 0.01 * bench_sine(k + 1);
        if (absorber_step(&absorber, x0, (x1 - x0) / h, 5.0, 12.0, h, msg, sizeof msg) < 0) {
            fprintf(stderr, "%s\n", msg);
            return 1;
        }
    }
    printf("F %.17g E_mech %.17g sizeof(Absorber) %zu sizeof(AbsorberState) %zu\n", absorber.s.F_out,
           absorber.s.E[TERM_mech], sizeof(Absorber), sizeof(AbsorberState));
    return 0;
}
