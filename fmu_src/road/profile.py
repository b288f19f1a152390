"""The road seen by the two wheels: the surface (random ISO 8608 road or a feature)
and the wheel positions over time.

The random road is synthesised once, at initialisation, on a fine periodic grid
(``iso8608.synthesise_grid``: exact heights and slopes of the harmonic sum at the
nodes, one pure-Python FFT) and evaluated by cubic Hermite interpolation, whose
slope is the exact derivative of the interpolated height. A doStep then costs two
interpolations (front and rear wheel).

Positions: the front wheel is at s = V (t - t0) [m] (V = speed/3.6 m/s, t0 the start
time), the rear wheel at s - wheelbase, so the rear sees the front's road delayed by
wheelbase/V. The grid covers one period P = length + wheelbase from x = -wheelbase
(where the rear wheel starts) and repeats beyond.
"""

import math
from array import array

from . import iso8608
from .fft import next_power_of_two
from .obstacles import CircularBump, Cleat, Flat

MODES = {0: "random ISO 8608 road", 1: "circular speed bump", 2: "point obstacle (cleat)", 3: "flat"}
MAX_GRID = 2 ** 21       # points; at 2**21 synthesis takes about 8 s and 400 MB
_CACHE_SIZE = 4          # synthesised grids kept per process (shared by instances)
_cache = {}


class PeriodicHermite:
    """Cubic Hermite interpolant of periodic samples: z_j and slope_j at x0 + j dx.

    On [x_j, x_j+1], with theta = (x - x_j)/dx and g = dx * slope:
    z = z0 + theta (g0 + theta (c2 + theta c3)), c2 = 3 (z1 - z0) - 2 g0 - g1,
    c3 = g0 + g1 - 2 (z1 - z0); dz/dx = (g0 + theta (2 c2 + 3 theta c3)) / dx.
    Height and slope are continuous at the nodes (C1); the slope returned is the
    exact derivative of the height returned.
    """

    def __init__(self, x0, dx, z, slope):
        n = len(z)
        self.x0 = x0          # m
        self.dx = dx          # m
        self.n = n
        self.period = n * dx  # m
        self.z = array("d", z)
        self.z.append(z[0])
        self.g = array("d", [dx * m for m in slope])
        self.g.append(dx * slope[0])

    def height_slope(self, x):
        """(z [m], dz/dx [1]) at x [m] (any x: the samples repeat with the period)."""
        xi = (x - self.x0) / self.dx
        j = math.floor(xi)
        th = xi - j
        j %= self.n
        z0 = self.z[j]
        g0 = self.g[j]
        g1 = self.g[j + 1]
        d = self.z[j + 1] - z0
        c2 = 3.0 * d - 2.0 * g0 - g1
        c3 = g0 + g1 - 2.0 * d
        return (z0 + th * (g0 + th * (c2 + th * c3)),
                (g0 + th * (2.0 * c2 + 3.0 * th * c3)) / self.dx)


class IsoRoad:
    """The random ISO 8608 road: the periodic grid, faded in from flat over ``ramp`` [m].

    With ramp = 0 the grid is used everywhere (also behind the start, x < 0). With ramp > 0 the height is w(x) z(x), w = 0 for x <= 0, 1 for x >= ramp, and the
    C2 quintic 10 xi^3 - 15 xi^4 + 6 xi^5 (xi = x/ramp) between; its slope is
    w' z + w z'. Both wheels then start on z = 0.
    """

    def __init__(self, grid, ramp):
        self.grid = grid
        self.ramp = ramp

    def height_slope(self, x):
        """(z [m], dz/dx [1]) at x [m]."""
        if x >= self.ramp or self.ramp <= 0.0:
            return self.grid.height_slope(x)
        if x <= 0.0:
            return 0.0, 0.0
        z, m = self.grid.height_slope(x)
        xi = x / self.ramp
        w = xi * xi * xi * (10.0 + xi * (-15.0 + 6.0 * xi))
        dw = 30.0 * xi * xi * (1.0 - xi) * (1.0 - xi) / self.ramp
        return w * z, dw * z + w * m


def grid_size(length, wheelbase, dx):
    """(period P [m], points N, spacing P/N [m]) of the grid for a requested spacing dx [m]."""
    period = length + wheelbase
    n = next_power_of_two(max(2, math.ceil(period / dx - 1e-9)))
    return period, n, period / n


def cross_check(p):
    """Checks between parameters beyond each range (every value already inside its
    range); list of one-line reasons. Mode 0: the band n_min..n_max is a band, the
    grid resolves n_max (four points a wavelength), one period holds the longest
    wavelength 1/n_min, and the grid fits MAX_GRID. Mode 1: the bump is a circular arc
    up to a semicircle."""
    problems = []
    mode = int(p["mode"])
    if mode == 0:
        n_min, n_max = p["n_min"], p["n_max"]
        if not n_min < n_max:
            problems.append(f"n_min = {n_min!r} 1/m must be below n_max = {n_max!r} 1/m")
        if p["dx"] > 0.25 / n_max:
            problems.append(f"dx = {p['dx']!r} m is too coarse for n_max = {n_max!r} 1/m:"
                            f" must be <= 1/(4 n_max) = {0.25 / n_max:g} m")
        period = p["length"] + p["wheelbase"]
        if period * n_min < 1.0:
            problems.append(f"length = {p['length']!r} m is too short for n_min = {n_min!r} 1/m:"
                            f" length + wheelbase must be >= 1/n_min = {1.0 / n_min:g} m")
        elif not problems:
            n = grid_size(p["length"], p["wheelbase"], p["dx"])[1]
            if n > MAX_GRID:
                problems.append(f"length = {p['length']!r} m with dx = {p['dx']!r} m needs a"
                                f" grid of {n} points, more than {MAX_GRID}: shorten length or raise dx")
    elif mode == 1:
        if not p["bump_height"] < 0.5 * p["bump_length"]:
            problems.append(f"bump_height = {p['bump_height']!r} m must be below bump_length/2 ="
                            f" {0.5 * p['bump_length']!r} m (a circular arc up to a semicircle)")
    return problems


def _grid_key(p):
    return (int(p["road_class"]), int(p["seed"]), float(p["n_min"]), float(p["n_max"]),
            float(p["waviness"]), float(p["length"]), float(p["wheelbase"]), float(p["dx"]))


def iso_grid(p):
    """The synthesised periodic grid for parameters ``p``, cached per process.

    The grid is immutable once built, so instances with equal parameters share it
    (restoring an FMU state rebuilds the physics from the cache, not from scratch).
    """
    key = _grid_key(p)
    grid = _cache.get(key)
    if grid is None:
        period, n, dx = grid_size(p["length"], p["wheelbase"], p["dx"])
        harm = iso8608.harmonics(p["road_class"], p["seed"], period, p["n_min"], p["n_max"],
                                 p["waviness"])
        z, slope = iso8608.synthesise_grid(harm, period, -p["wheelbase"], n)
        grid = PeriodicHermite(-p["wheelbase"], dx, z, slope)
        while len(_cache) >= _CACHE_SIZE:
            del _cache[next(iter(_cache))]
        _cache[key] = grid
    return grid


def surface(p):
    """The road surface of parameters ``p``: an object with height_slope(x) -> (z, dz/dx)."""
    mode = int(p["mode"])
    if mode == 0:
        return IsoRoad(iso_grid(p), p["ramp"])
    if mode == 1:
        return CircularBump(p["x_obstacle"], p["bump_length"], p["bump_height"])
    if mode == 2:
        return Cleat(p["x_obstacle"], p["cleat_length"], p["cleat_height"])
    if mode == 3:
        return Flat()
    raise ValueError(f"mode = {mode!r} is not one of {sorted(MODES)}")


#: km/h per m/s: ``speed`` is in km/h (the paper's unit), the physics runs in m/s
KMH = 3.6


def rear_delay(p):
    """The rear wheel's delay [s] behind the front, wheelbase / V (0 standing still)."""
    return p["wheelbase"] * KMH / p["speed"] if p["speed"] > 0.0 else 0.0


class Road:
    """The two wheels on the road. ``p`` is a validated parameter mapping (params.TABLE).

    After ``at(t)`` (or ``step``): s [m] front-wheel distance, z_front, z_rear [m]
    road heights under the wheels, dz_front, dz_rear [m/s] their exact time
    derivatives (slope times V).
    """

    #: the attributes FMU get/set state saves and restores: what a step writes
    #: (tests/test_state_declarations.py holds it to that)
    STATE = ("t0", "t", "s", "z_front", "dz_front", "z_rear", "dz_rear")

    def __init__(self, p, t0=0.0):
        self.p = dict(p)
        self.V = p["speed"] / KMH                       # m/s
        self.wheelbase = p["wheelbase"]                 # m
        self.delay = self.wheelbase / self.V            # s
        self.mode = int(p["mode"])
        self.length = p["length"]                       # m
        self.surface = surface(p)
        self.t0 = t0
        self.at(t0)

    def at(self, t):
        """Move both wheels to time t [s] and evaluate the road under them."""
        V = self.V
        s = V * (t - self.t0)
        zf, mf = self.surface.height_slope(s)
        zr, mr = self.surface.height_slope(s - self.wheelbase)
        self.t = t
        self.s = s
        self.z_front = zf
        self.dz_front = mf * V
        self.z_rear = zr
        self.dz_rear = mr * V

    def step(self, t, h):
        """doStep from t over h [s]: the outputs at t + h."""
        self.at(t + h)

    def repeats(self):
        """True once the front wheel has passed the end of a random road's period."""
        return self.mode == 0 and self.s > self.length
