"""End stops at x = 0 (full extension) and x = stroke (full compression).

Each is a bump rubber: a spring-damper that only pushes, F = max(0, k p + c dp/dt)
while the penetration p > 0. Over a communication step the stroke is linear in time,
x(t) = x_0 + v (t - t_k) (the absorber passes the belt clamp's path: its start point and
speed), so every integral below is exact.
"""


def _pos_linear_integral(f0, f1, h):
    """Integral over [0, h] of max(0, f) for f linear from f0 to f1."""
    if f0 >= 0.0 and f1 >= 0.0:
        return 0.5 * (f0 + f1) * h
    if f0 <= 0.0 and f1 <= 0.0:
        return 0.0
    # one zero crossing: only the positive triangle counts
    pos, neg = (f0, f1) if f0 > 0.0 else (f1, f0)
    return 0.5 * pos * h * pos / (pos - neg)


def _one_stop(p0, pdot, h, k, c):
    """Impulse [N.s], damper loss [J], rubber-relaxation loss [J] and end force [N]
    of one stop over a step with penetration p0 + pdot*t."""
    # contact interval [ta, tb] of p > 0 within [0, h]
    if pdot == 0.0:
        if p0 <= 0.0:
            return 0.0, 0.0, 0.0, 0.0
        ta, tb = 0.0, h
    else:
        t0 = -p0 / pdot  # where p = 0
        if pdot > 0.0:
            ta, tb = max(0.0, t0), h
        else:
            ta, tb = 0.0, min(h, t0)
        if tb <= ta:
            return 0.0, 0.0, 0.0, 0.0
    pa = p0 + pdot * ta
    pb = p0 + pdot * tb
    fa = k * pa + c * pdot
    fb = k * pb + c * pdot
    dt = tb - ta
    impulse = _pos_linear_integral(fa, fb, dt)
    # time with the rubber pushing (f > 0) inside the contact interval
    if fa >= 0.0 and fb >= 0.0:
        push = dt
    elif fa <= 0.0 and fb <= 0.0:
        push = 0.0
    else:
        push = dt * (fa if fa > 0.0 else fb) / abs(fa - fb)
    damper = c * pdot * pdot * push
    # while separating faster than the rubber recovers (k p + c dp/dt < 0) it no longer
    # pushes; the spring energy it gives up meanwhile is lost in its hysteresis
    relax = 0.0
    if pdot < 0.0 and k > 0.0:
        pz = min(pa, max(pb, -c * pdot / k))
        relax = 0.5 * k * (pz * pz - pb * pb)
    f_end = max(0.0, fb) if tb == h else 0.0
    return impulse, damper, relax, f_end


def endstop_step(x0, v, h, stroke, k, c):
    """End-stop contribution over one step of the stroke x0 + v t.

    Returns (impulse [N.s], loss [J], F_end [N]) with the sign of F: positive when
    the stop pushes the mounts apart (compression stop), negative at the top-out stop.
    """
    i_c, d_c, r_c, f_c = _one_stop(x0 - stroke, v, h, k, c)
    i_e, d_e, r_e, f_e = _one_stop(-x0, -v, h, k, c)
    return i_c - i_e, d_c + r_c + d_e + r_e, f_c - f_e


def endstop_energy(x, stroke, k):
    """Spring energy [J] stored in the stops at stroke x."""
    if x > stroke:
        return 0.5 * k * (x - stroke) ** 2
    if x < 0.0:
        return 0.5 * k * x * x
    return 0.0
