"""Static equilibrium on a flat road: axle loads, tyre deflections and spring preloads.

The static position is a parameter (the sags); the spring preloads are what makes it
the equilibrium. Loads are vertical; the fork carries its axial component:
wheel travel w_f = s cos(fork_angle) for a fork stroke s, so a fork force F_fork along
the axis gives F_fork / cos(fork_angle) at the wheel and the wheel rate is
k_fork / cos^2(fork_angle). The rear shock strokes x = w_r / leverage_ratio for a wheel
travel w_r; its force F gives F / leverage_ratio at the wheel.
"""

import math


class Statics:
    """Derived static quantities of a validated parameter mapping ``p``.

    Attributes (SI): ``a``, ``b`` [m] centre of gravity to front / rear axle;
    ``P_front``, ``P_rear`` [N] sprung load on each axle; ``F_fork0`` [N] fork force
    along its axis; ``F_spring0`` [N] rear spring force at the shock;
    ``F_tyre_front0``, ``F_tyre_rear0`` [N] tyre loads; ``d_tyre_front0``,
    ``d_tyre_rear0`` [m] tyre deflections; ``preload_front`` [m] fork spring
    compression at full extension; ``preload_rear`` [m] rear spring compression at
    full extension; ``k_wheel_front``, ``k_wheel_rear`` [N/m] wheel rates.
    """

    def __init__(self, p):
        g = p["g"]
        L = p["wheelbase"]
        self.b = p["cg_from_rear"]
        self.a = L - self.b
        W = p["m_body"] * g
        self.P_front = W * self.b / L
        self.P_rear = W * self.a / L
        self.cos_fork = math.cos(p["fork_angle"])
        R = p["leverage_ratio"]
        self.F_fork0 = self.P_front * self.cos_fork
        self.F_spring0 = self.P_rear * R
        self.F_tyre_front0 = self.P_front + p["m_wheel_front"] * g
        self.F_tyre_rear0 = self.P_rear + p["m_wheel_rear"] * g
        self.d_tyre_front0 = self.F_tyre_front0 / p["k_tyre_front"]
        self.d_tyre_rear0 = self.F_tyre_rear0 / p["k_tyre_rear"]
        self.preload_front = self.F_fork0 / p["k_fork"] - p["sag_front"]
        self.preload_rear = self.F_spring0 / p["k_rear"] - p["sag_rear"]
        self.k_wheel_front = p["k_fork"] / self.cos_fork ** 2
        self.k_wheel_rear = p["k_rear"] / R ** 2


def damping_ratio_rear(p, c_shock):
    """Damping ratio [1] of the rear suspension alone (sprung share of the rear axle on
    the wheel rate, tyre rigid) for a damper c_shock [N.s/m] at the shock."""
    st = Statics(p)
    m = st.P_rear / p["g"]
    R = p["leverage_ratio"]
    return (c_shock / R ** 2) / (2.0 * math.sqrt(st.k_wheel_rear * m))


def damping_ratio_front(p, c_fork):
    """Damping ratio [1] of the front suspension alone for a fork damper c_fork [N.s/m]."""
    st = Statics(p)
    m = st.P_front / p["g"]
    return (c_fork / st.cos_fork ** 2) / (2.0 * math.sqrt(st.k_wheel_front * m))


def cross_check(p):
    """Cross-parameter reasons to refuse ``p`` (each range is checked by the table)."""
    problems = []
    if p["cg_from_rear"] >= p["wheelbase"]:
        problems.append(f"cg_from_rear = {p['cg_from_rear']!r} m must be < wheelbase = {p['wheelbase']!r} m")
        return problems
    if p["sag_front"] >= p["fork_travel"]:
        problems.append(f"sag_front = {p['sag_front']!r} m must be < fork_travel = {p['fork_travel']!r} m")
    if p["sag_rear"] >= p["stroke_rear"]:
        problems.append(f"sag_rear = {p['sag_rear']!r} m must be < stroke_rear = {p['stroke_rear']!r} m")
    if problems:
        return problems
    st = Statics(p)
    if st.preload_front < 0.0:
        problems.append(
            f"k_fork = {p['k_fork']!r} N/m is too stiff for sag_front = {p['sag_front']!r} m: the static"
            f" fork force {st.F_fork0:.4g} N compresses it only {st.F_fork0 / p['k_fork']:.4g} m"
            " (the spring would need a negative preload)")
    if st.preload_rear < 0.0:
        problems.append(
            f"k_rear = {p['k_rear']!r} N/m is too stiff for sag_rear = {p['sag_rear']!r} m: the static"
            f" shock force {st.F_spring0:.4g} N compresses it only {st.F_spring0 / p['k_rear']:.4g} m"
            " (the spring would need a negative preload)")
    return problems
