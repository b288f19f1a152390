/* fmu_src/sp_ehsa/endstop.py in C, operation for operation (Python's max/min keep
 * their first argument unless the second is strictly greater/smaller: py_max,
 * py_min; see absorber.c for the rest of the mirroring rules). */
#include <math.h>

#include "endstop.h"
#include "pymath.h"

/* _pos_linear_integral: integral over [0, h] of max(0, f), f linear f0 -> f1 */
static double pos_linear_integral(double f0, double f1, double h) {
    double pos, neg;
    if (f0 >= 0.0 && f1 >= 0.0) {
        return 0.5 * (f0 + f1) * h;
    }
    if (f0 <= 0.0 && f1 <= 0.0) {
        return 0.0;
    }
    if (f0 > 0.0) {
        pos = f0;
        neg = f1;
    } else {
        pos = f1;
        neg = f0;
    }
    return 0.5 * pos * h * pos / (pos - neg);
}

/* _one_stop: impulse, damper loss, rubber-relaxation loss and end force of one
 * stop over a step with penetration p0 + pdot t */
static void one_stop(double p0, double pdot, double h, double k, double c,
                     double *impulse, double *damper, double *relax, double *f_end) {
    double ta, tb, pa, pb, fa, fb, dt, push;
    *impulse = *damper = *relax = *f_end = 0.0;
    /* contact interval [ta, tb] of p > 0 within [0, h] */
    if (pdot == 0.0) {
        if (p0 <= 0.0) {
            return;
        }
        ta = 0.0;
        tb = h;
    } else {
        double t0 = -p0 / pdot;
        if (pdot > 0.0) {
            ta = py_max(0.0, t0);
            tb = h;
        } else {
            ta = 0.0;
            tb = py_min(h, t0);
        }
        if (tb <= ta) {
            return;
        }
    }
    pa = p0 + pdot * ta;
    pb = p0 + pdot * tb;
    fa = k * pa + c * pdot;
    fb = k * pb + c * pdot;
    dt = tb - ta;
    *impulse = pos_linear_integral(fa, fb, dt);
    if (fa >= 0.0 && fb >= 0.0) {
        push = dt;
    } else if (fa <= 0.0 && fb <= 0.0) {
        push = 0.0;
    } else {
        push = dt * (fa > 0.0 ? fa : fb) / fabs(fa - fb);
    }
    *damper = c * pdot * pdot * push;
    if (pdot < 0.0 && k > 0.0) {
        double pz = py_min(pa, py_max(pb, -c * pdot / k));
        *relax = 0.5 * k * (pz * pz - pb * pb);
    }
    *f_end = tb == h ? py_max(0.0, fb) : 0.0;
}

/* endstop_step: the compression stop at penetration x0 - stroke, the top-out stop
 * at -x0; (i_c - i_e, d_c + r_c + d_e + r_e, f_c - f_e) */
void endstop_step(double x0, double v, double h, double stroke, double k, double c,
                  double *impulse, double *loss, double *f_end) {
    double i_c, d_c, r_c, f_c, i_e, d_e, r_e, f_e;
    one_stop(x0 - stroke, v, h, k, c, &i_c, &d_c, &r_c, &f_c);
    one_stop(-x0, -v, h, k, c, &i_e, &d_e, &r_e, &f_e);
    *impulse = i_c - i_e;
    *loss = d_c + r_c + d_e + r_e;
    *f_end = f_c - f_e;
}

/* endstop_energy: 0.5 k (x - stroke)**2 above the stroke, 0.5 k x x below 0 */
double endstop_energy(double x, double stroke, double k) {
    if (x > stroke) {
        return 0.5 * k * py_square(x - stroke);
    }
    if (x < 0.0) {
        return 0.5 * k * x * x;
    }
    return 0.0;
}
