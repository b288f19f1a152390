"""Force elements of the pitch-plane model and the linear system of one regime.

Generalised coordinates q = (z, theta, z_wf, z_wr) [m, rad, m, m]: sprung-mass bounce at
its centre of gravity (up), pitch (nose down positive, small angle), front and rear
wheel centres (up), all measured from the static equilibrium on a flat road. The body
points above the axles move by z - a theta (front, a ahead of the CG) and z + b theta
(rear, b behind it).

Each element has a deflection (compression positive) that is affine in q and the road
heights, delta = off + g.q + r.z_road, and a force (pushing its ends apart positive)
f = k (delta - ref) + c d(delta)/dt while active. Its generalised force is -g f.
One-sided elements (tyres, stops) are active only while they push (or, for top-out
stops, pull). Gravity and the static forces of the nominal elements (tyres, springs)
cancel exactly by construction, so the equations are written for the deviations and
the nominal regime has no constant term: the static state is an exact fixed point.

Every element deflects as one of four measures (MEASURES): the front tyre, the rear
tyre, the fork stroke, the shock stroke (a stop shares g, r and off with its spring).
The forces therefore depend only on the deviations of the four measures from the
static state and their rates, y = (d_f, d_f', d_r, d_r', s, s', x, x') - static
(8 entries), and the system of one regime is written in y: z = (y, F_shock, 1) and
z' = G z, G constant per regime. The road heights and rates do not appear: they move
the vehicle as a rigid body, which deflects nothing (the road rate is held over a
communication step, so d(d_f')/dt = -z_wf'' exactly). q follows from y and the road
(model.Motorcycle.absolute_state); the 4 measures are independent, so y <-> q is one-to-one.
"""

from .statics import Statics

NQ = 4            # generalised coordinates
NY = 8            # deflection coordinates y (module doc)
NZ = 10           # z = (y, F_shock, 1)
COL_F = 8
COL_ONE = 9
MEASURES = ("tyre_front", "tyre_rear", "fork", "rear")   # y[2 i], y[2 i + 1]: measure i, its rate


class Element:
    """One force element: kinematic row ``g`` (4), road row ``r`` (2), stiffness ``k``
    [N/m], damping ``c_comp``/``c_ext`` [N.s/m] by direction, deflection at q = 0
    ``off`` [m], zero-force deflection ``ref`` [m], ``f_nominal`` [N], its static
    force if it is active in the static state (else None), and ``measure``, the index
    in MEASURES of the deflection it shares."""

    __slots__ = ("name", "measure", "g", "r", "k", "c_comp", "c_ext", "off", "ref", "f_nominal")

    def __init__(self, name, measure, g, r, k, c_comp, c_ext, off, ref, f_nominal=None):
        self.name = name
        self.measure = measure
        self.g = tuple(g)
        self.r = tuple(r)
        self.k = k
        self.c_comp = c_comp
        self.c_ext = c_ext
        self.off = off
        self.ref = ref
        self.f_nominal = f_nominal

    def damping(self, direction):
        """Damping [N.s/m] for a stroke direction (+1 compression, -1 extension)."""
        return self.c_comp if direction > 0 else self.c_ext


def build_elements(p, st=None):
    """The elements of a validated parameter mapping, by name."""
    st = st or Statics(p)
    a, b = st.a, st.b
    ic = 1.0 / st.cos_fork
    iR = 1.0 / p["leverage_ratio"]
    fork_g = (-ic, a * ic, ic, 0.0)
    rear_g = (-iR, -b * iR, 0.0, iR)
    zero2 = (0.0, 0.0)
    c_oil = (p["c_oil_comp"], p["c_oil_ext"]) if p["rear_damper"] == 1 else (0.0, 0.0)
    els = [
        Element("tyre_front", 0, (0.0, 0.0, -1.0, 0.0), (1.0, 0.0), p["k_tyre_front"],
                p["c_tyre_front"], p["c_tyre_front"], st.d_tyre_front0, 0.0, st.F_tyre_front0),
        Element("tyre_rear", 1, (0.0, 0.0, 0.0, -1.0), (0.0, 1.0), p["k_tyre_rear"],
                p["c_tyre_rear"], p["c_tyre_rear"], st.d_tyre_rear0, 0.0, st.F_tyre_rear0),
        Element("fork", 2, fork_g, zero2, p["k_fork"], p["c_fork_comp"], p["c_fork_ext"],
                p["sag_front"], -st.preload_front, st.F_fork0),
        Element("fork_bottom", 2, fork_g, zero2, p["k_stop_front"], p["c_stop_front"], p["c_stop_front"],
                p["sag_front"], p["fork_travel"]),
        Element("fork_top", 2, fork_g, zero2, p["k_stop_front"], p["c_stop_front"], p["c_stop_front"],
                p["sag_front"], 0.0),
        Element("rear", 3, rear_g, zero2, p["k_rear"], c_oil[0], c_oil[1],
                p["sag_rear"], -st.preload_rear, st.F_spring0),
        Element("rear_bottom", 3, rear_g, zero2, p["k_stop_rear"], p["c_stop_rear"], p["c_stop_rear"],
                p["sag_rear"], p["stroke_rear"]),
        Element("rear_top", 3, rear_g, zero2, p["k_stop_rear"], p["c_stop_rear"], p["c_stop_rear"],
                p["sag_rear"], 0.0),
    ]
    return {e.name: e for e in els}


def masses(p):
    """Diagonal of the mass matrix (m_body, J_body, m_wheel_front, m_wheel_rear)."""
    return (p["m_body"], p["J_body"], p["m_wheel_front"], p["m_wheel_rear"])


def active_elements(els, key):
    """(element, direction) pairs active in regime ``key`` and the nominal ones that are not.

    key = (tyre_front, tyre_rear, fork_direction, fork_stop, rear_direction, rear_stop):
    tyres 1 in contact / 0 off, directions +1 / -1, stops +1 bottom / -1 top / 0 free.
    """
    tf, tr, fdir, fstop, rdir, rstop = key
    on = [(els["fork"], fdir), (els["rear"], rdir)]
    off = []
    (on if tf else off).append((els["tyre_front"], 1))
    (on if tr else off).append((els["tyre_rear"], 1))
    if fstop:
        on.append((els["fork_bottom" if fstop > 0 else "fork_top"], 1))
    if rstop:
        on.append((els["rear_bottom" if rstop > 0 else "rear_top"], 1))
    return on, off


def accelerations(p, els, key, with_shock):
    """Rows of q'' = A z for regime ``key``: 4 rows over z = (y, F_shock, 1) (module doc).

    An active element of measure i pushes with f = k y[2i] + c y[2i+1] + k (off - ref)
    (its static force, if it has one, is balanced by gravity and left out);
    ``with_shock``: the F_shock input acts on the rear shock mounts.
    """
    m = masses(p)
    A = [[0.0] * NZ for _ in range(NQ)]
    on, off = active_elements(els, key)
    for e, direction in on:
        c = e.damping(direction)
        const = 0.0 if e.f_nominal is not None else e.k * (e.off - e.ref)
        j = 2 * e.measure
        for i in range(NQ):
            gi = e.g[i]
            if gi == 0.0:
                continue
            row = A[i]
            row[j] -= gi * e.k
            row[j + 1] -= gi * c
            row[COL_ONE] -= gi * const
    for e, _ in off:   # a nominal element that does not act loses its static force
        for i in range(NQ):
            A[i][COL_ONE] += e.g[i] * e.f_nominal
    if with_shock:
        g = els["rear"].g
        for i in range(NQ):
            A[i][COL_F] -= g[i]
    return [[v / m[i] for v in A[i]] for i in range(NQ)]


def generator_matrix(A_q, els):
    """The NZ x NZ matrix G with z' = G z for q'' = A_q z: each measure's deviation has
    its rate as derivative, each rate the measure's kinematic row times q'' (the road
    rate is constant over a piece); F_shock and 1 are constant."""
    G = [[0.0] * NZ for _ in range(NZ)]
    for i, name in enumerate(MEASURES):
        g = els[name].g
        G[2 * i][2 * i + 1] = 1.0
        G[2 * i + 1] = [sum(g[k] * A_q[k][j] for k in range(NQ)) for j in range(NZ)]
    return G


def rate_bound(p, els, names):
    """An upper bound [1/s] on |lambda| over the free motions of the elements ``names``
    acting together (any subset of them acts in some regime; the bound holds for each).

    The elements' forces are -g f with f = k g.q + c g.q', so M q'' + C q' + K q = 0 with
    K = sum k g g^T and C = sum c g g^T symmetric and positive semi-definite. For an
    eigenvector x, lambda^2 x*Mx + lambda x*Cx + x*Kx = 0: lambda is overdamped with
    |lambda| <= x*Cx / x*Mx <= rho(M^-1 C), or rings with |lambda|^2 = x*Kx / x*Mx <=
    rho(M^-1 K). Each spectral radius is at most the sum of its rank-one terms',
    k g^T M^-1 g and c g^T M^-1 g (the larger of a damper's two directions): a bound
    cheap enough for any parameter set, within 2 of the fastest mode for the defaults.
    """
    m = masses(p)
    k_sum = c_sum = 0.0
    for name in names:
        e = els[name]
        w = sum(gi * gi / mi for gi, mi in zip(e.g, m))
        k_sum += e.k * w
        c_sum += max(e.c_comp, e.c_ext) * w
    return max(c_sum, k_sum ** 0.5)
