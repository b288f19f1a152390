"""RoadProfile: ISO 8608 spectrum, speed bump geometry, determinism, wheel delay,
exact derivatives, and the FMU through FMPy (parameters, instances, FMU state)."""

import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import welch

from fmu_src.road import iso8608, profile
from fmu_src.road.obstacles import CircularBump, Cleat
from fmu_src.road.params import BY_NAME, DEFAULTS, TABLE
from fmu_src.road.profile import Road
from harness.build import FMUS
from harness.fmi_host import FmiError, Slave
from harness.units import kmh_to_ms

FMU = FMUS / "RoadProfile.fmu"
OUTPUTS = ("z_front", "z_rear", "dz_front", "dz_rear", "s")


def params(**kw):
    p = dict(DEFAULTS)
    p.update(kw)
    return p


def run_physics(p, h, n):
    """Step a Road as the host does (t accumulated by +h); rows of the outputs."""
    r = Road(p)
    t = 0.0
    rows = []
    for _ in range(n):
        r.step(t, h)
        t += h
        rows.append([getattr(r, name) for name in OUTPUTS])
    return np.array(rows)


def run_fmu(p, h, n, name="road"):
    s = Slave(FMU, name, params=p)
    try:
        port = s.port(OUTPUTS)
        rows = []
        for _ in range(n):
            s.step(h)
            rows.append(port.get())
        return np.array(rows)
    finally:
        s.free()


# ------------------------------------------------------------------ ISO 8608 classes
def test_class_levels_and_slope():
    expected = [16e-6, 64e-6, 256e-6, 1024e-6, 4096e-6, 16384e-6, 65536e-6, 262144e-6]
    assert [iso8608.gd0(c) for c in range(1, 9)] == pytest.approx(expected, rel=1e-15)
    assert iso8608.gd(0.1, 2) == pytest.approx(64e-6, rel=1e-15)
    assert iso8608.gd(1.0, 2) == pytest.approx(64e-6 * 0.01, rel=1e-14)   # (n/n0)^-2
    with pytest.raises(ValueError, match="road_class"):
        iso8608.gd0(9)


def test_class_only_scales_the_road():
    """Same seed, class D = 4 x class B (amplitude ratio 2**(4-2)), to rounding."""
    b = profile.iso_grid(params(road_class=2, seed=3))
    d = profile.iso_grid(params(road_class=4, seed=3))
    assert np.allclose(np.array(d.z), 4.0 * np.array(b.z), rtol=1e-12, atol=1e-15)


# ------------------------------------------------------------------ spectrum
LONG = 10000.0           # m per profile
SEEDS = (1, 2, 3, 4)
SEG = 1000.0             # m, Welch segment: 1e-3 cycles/m bins, 19 segments per profile
DS = 0.05                # m, sampling step (Nyquist 10 cycles/m, > 3.5 n_max)
OCTAVES = [(0.011 * 2 ** i, 0.011 * 2 ** (i + 1)) for i in range(8)]   # 0.011 .. 2.816


@pytest.fixture(scope="module")
def long_profiles():
    """Four 10 km class-B profiles sampled every 5 cm through the interpolant."""
    out = []
    x = np.arange(0.0, LONG, DS)
    for seed in SEEDS:
        srf = profile.surface(params(seed=seed, length=LONG))
        out.append(np.array([srf.height_slope(v)[0] for v in x]))
    return out


def test_psd_matches_gd_per_octave(long_profiles):
    """Welch PSD averaged over 4 seeds x 10 km (76 half-overlapping 1 km Hann segments)
    is within +-10 % of Gd(n) in each octave of the ISO band.

    Why that much road: the lowest octave (0.011-0.022 cycles/m, wavelengths 45-91 m)
    needs 1 km segments to hold ~10 bins, and a single 10 km profile still scatters by
    up to 4 % there (measured over seeds 1-4; about 1 % above 0.044 cycles/m); the mean
    of four seeds scatters by ~2 %, so +-10 % is a safe bound on a correct synthesis
    and still fails a wrong spectrum (a factor 2 in Gd, as from a one- vs two-sided
    mix-up, or a waviness off by 0.1, which tilts the ratio by 1.7x across the band's
    2.4 decades). The two bins next to
    each band edge are left out: the Hann window leaks across the spectrum's cliff at
    n_min and n_max and half-fills them.
    """
    n = int(round(SEG / DS))
    psd = []
    for z in long_profiles:
        f, P = welch(z, fs=1.0 / DS, window="hann", nperseg=n, noverlap=n // 2, detrend="constant")
        psd.append(P)
    P = np.mean(psd, axis=0)
    df = f[1] - f[0]
    G = iso8608.gd(np.maximum(f, 1e-12), 2)
    lo_edge, hi_edge = 0.011 + 2 * df, 2.83 - 2 * df
    ratios = []
    for lo, hi in OCTAVES:
        m = (f >= max(lo, lo_edge)) & (f < min(hi, hi_edge))
        assert m.sum() >= 8
        ratios.append(P[m].mean() / G[m].mean())
    print("PSD / Gd per octave:", " ".join(f"{r:.3f}" for r in ratios))
    assert np.all(np.abs(np.array(ratios) - 1.0) < 0.10), ratios
    # and nothing outside the band (interpolation images are tiny)
    above = (f > 3.2) & (f < 9.0)
    assert P[above].mean() < 1e-3 * iso8608.gd(2.83, 2)


def test_period_variance_is_exact():
    """Over one period the grid's mean square equals sum_k A_k^2/2 (Parseval)."""
    p = params(seed=5)
    g = profile.iso_grid(p)
    period = p["length"] + p["wheelbase"]
    var = iso8608.synthesis_variance(2, period, 0.011, 2.83)
    z = np.array(g.z[:-1])
    assert np.mean(z * z) == pytest.approx(var, rel=1e-9)
    assert abs(np.mean(z)) < 1e-15
    # within a few per cent of the ISO band integral (Riemann sum on the harmonics)
    assert var == pytest.approx(iso8608.band_variance(2, 0.011, 2.83), rel=0.05)


def test_grid_matches_harmonic_sum():
    """Nodes are the exact harmonic sum; between them the cubic Hermite error is
    below 1e-4 of the rms (about (2 pi n_max dx)^4/384 at the top of the band; measured
    1.5e-5)."""
    p = params(seed=11)
    g = profile.iso_grid(p)
    period = p["length"] + p["wheelbase"]
    harm = iso8608.harmonics(2, 11, period, 0.011, 2.83)
    sigma = math.sqrt(iso8608.synthesis_variance(2, period, 0.011, 2.83))
    rng = np.random.default_rng(0)
    for j in rng.integers(0, g.n, 20):
        x = g.x0 + j * g.dx
        z, m = g.height_slope(x)
        zr, mr = iso8608.evaluate(harm, x)
        assert z == pytest.approx(zr, abs=1e-9 * sigma)
        assert m == pytest.approx(mr, abs=1e-10)
    worst = 0.0
    for x in rng.uniform(-p["wheelbase"], 1000.0, 200):
        worst = max(worst, abs(g.height_slope(x)[0] - iso8608.evaluate(harm, x)[0]))
    assert worst < 1e-4 * sigma


# ------------------------------------------------------------------ determinism
def test_seed_is_deterministic_and_pinned():
    """The phases come from random.Random(seed) (stable across Python versions and
    platforms for integer seeds); these values pin the synthesis (direct sum, so
    independent of the grid); the tolerance allows for libm rounding of cos/sin."""
    phi = iso8608.phases(1, 12)
    assert phi[1] == 2.0 * math.pi * 0.13436424411240122     # random.Random(1).random()
    harm = iso8608.harmonics(2, 1, 1001.4, 0.011, 2.83)
    assert harm[0][:2] == (12, pytest.approx(12 / 1001.4, rel=1e-15))
    assert harm[0][3] == phi[12]                              # phase of k drawn k-th
    z, m = iso8608.evaluate(harm, 12.345)
    assert z == pytest.approx(-0.005020184651684653, rel=1e-10)
    assert m == pytest.approx(-0.014673329379573493, rel=1e-10)
    a = run_physics(params(seed=42), 1e-3, 2000)
    b = run_physics(params(seed=42), 1e-3, 2000)
    assert np.array_equal(a, b)
    c = run_physics(params(seed=43), 1e-3, 2000)
    assert not np.allclose(a[:, 0], c[:, 0])
    assert abs(np.corrcoef(a[:, 0], c[:, 0])[0, 1]) < 0.9


def test_seed_independent_of_speed_and_grid():
    """The road is a function of position: the same seed at another speed or grid
    spacing is the same road (within the interpolation error)."""
    x = np.linspace(0.0, 300.0, 301)
    r1 = profile.surface(params(seed=9))
    r2 = profile.surface(params(seed=9, dx=0.02, speed=20.0))
    z1 = np.array([r1.height_slope(v)[0] for v in x])
    z2 = np.array([r2.height_slope(v)[0] for v in x])
    assert np.max(np.abs(z1 - z2)) < 1e-3 * np.std(z1)


# ------------------------------------------------------------------ wheels and derivatives
@pytest.mark.parametrize("mode", [0, 1, 2])
def test_rear_is_front_delayed(mode):
    p = params(mode=mode, speed=36.0, x_obstacle=1.0)      # 10 m/s, delay 0.13 s
    r = Road(p)
    assert r.delay == pytest.approx(0.13, rel=1e-15)
    for t in np.linspace(0.0, 1.0, 401):
        r.at(t)
        zf, dzf = r.z_front, r.dz_front
        r.at(t + r.delay)
        assert r.z_rear == pytest.approx(zf, rel=1e-9, abs=1e-12)
        assert r.dz_rear == pytest.approx(dzf, rel=1e-6, abs=1e-9)
    r.at(0.5)
    assert r.s == pytest.approx(5.0, rel=1e-15)


@pytest.mark.parametrize("mode,ramp", [(0, 0.0), (0, 20.0), (1, 0.0), (2, 0.0)])
def test_dz_is_time_derivative_of_z(mode, ramp):
    """dz against a central difference of z over 1 microsecond (1.7e-5 m at 60 km/h)."""
    p = params(mode=mode, ramp=ramp, seed=4, x_obstacle=0.5)
    r = Road(p)
    eps = 1e-6
    scale = 0.0
    worst = 0.0
    t_end = 2.0 if mode == 0 else (0.5 + r.wheelbase + 0.3) / r.V
    for t in np.linspace(1e-3, t_end, 997):
        r.at(t + eps)
        zp = (r.z_front, r.z_rear)
        r.at(t - eps)
        zm = (r.z_front, r.z_rear)
        r.at(t)
        for k, dz in enumerate((r.dz_front, r.dz_rear)):
            fd = (zp[k] - zm[k]) / (2 * eps)
            x = r.s - k * r.wheelbase
            if mode == 1 and min(abs(x - 0.5), abs(x - 0.8)) < 2 * eps * r.V:
                continue            # the bump's slope jumps at its edges
            scale = max(scale, abs(dz))
            worst = max(worst, abs(fd - dz))
    assert scale > 0.0
    assert worst < 1e-5 * scale


def test_ramp_starts_flat():
    r = Road(params(ramp=10.0, seed=2))
    assert (r.z_front, r.dz_front, r.z_rear, r.dz_rear) == (0.0, 0.0, 0.0, 0.0)
    r.at(20.0 / r.V)
    g = profile.iso_grid(params(ramp=10.0, seed=2))
    assert r.z_front == g.height_slope(20.0)[0]


def test_random_road_is_periodic_and_warns_beyond_length():
    p = params(length=200.0, seed=8)
    srf = profile.surface(p)
    period = 200.0 + p["wheelbase"]
    for x in (0.3, 17.0, 150.0):
        assert srf.height_slope(x + period)[0] == pytest.approx(srf.height_slope(x)[0], abs=1e-12)
    s = Slave(FMU, "wrap", params={"length": 200.0, "speed": 360.0})   # 100 m/s
    try:
        s.step(1.5)
        assert not [m for _, m in s.messages if "repeats" in m]
        s.step(1.0)
        assert [m for _, m in s.messages if "repeats" in m]
    finally:
        s.free()


# ------------------------------------------------------------------ obstacles
def test_speed_bump_geometry():
    """FOM/3053/2008 bump of the paper: circular arc, 300 mm chord, 75 mm high."""
    b = CircularBump(2.0, 0.300, 0.075)
    R = (0.15 ** 2 + 0.075 ** 2) / (2 * 0.075)
    assert b.radius == pytest.approx(0.1875, rel=1e-15)
    assert b.height_slope(2.15) == (pytest.approx(0.075, rel=1e-15), 0.0)
    x = np.linspace(1.9, 2.4, 5001)
    zs = np.array([b.height_slope(v) for v in x])
    inside = (x >= 2.0) & (x < 2.3)
    assert np.all(zs[~inside] == 0.0)
    assert zs[:, 0].max() == pytest.approx(0.075, rel=1e-6)
    nz = x[zs[:, 0] > 0.0]
    assert nz.min() == pytest.approx(2.0, abs=1e-4) and nz.max() == pytest.approx(2.3, abs=1e-4)
    # every point on the circle of radius R centred R - h below the crest
    u = x[inside] - 2.15
    assert np.allclose(u ** 2 + (zs[inside, 0] + R - 0.075) ** 2, R * R, rtol=0, atol=1e-15)
    # slope: exact derivative of the arc, 4/3 at the edges
    assert b.height_slope(2.0)[1] == pytest.approx(0.15 / 0.1125, rel=1e-12)
    assert b.height_slope(2.3 - 1e-12)[1] == pytest.approx(-0.15 / 0.1125, rel=1e-6)
    xi = x[inside][1:-1]
    fd = np.array([(b.height_slope(v + 1e-7)[0] - b.height_slope(v - 1e-7)[0]) / 2e-7 for v in xi])
    assert np.allclose(fd, [b.height_slope(v)[1] for v in xi], rtol=1e-5, atol=1e-6)
    # in the FMU parameters: the paper's numbers are the defaults
    assert (BY_NAME["bump_length"].value, BY_NAME["bump_height"].value) == (0.300, 0.075)


def test_bump_in_time_at_paper_speeds():
    """At 10/15/20 km/h the front wheel crosses 300 mm in 108/72/54 ms, then the rear
    wheel wheelbase/V later; the peak is 75 mm and dz = slope x V."""
    for kmh in (10.0, 15.0, 20.0):
        V = kmh_to_ms(kmh)
        r = Road(params(mode=1, speed=kmh))
        t = np.arange(0.0, 2.5, 1e-4)
        zf = []
        for tk in t:
            r.at(tk)
            zf.append((r.z_front, r.dz_front, r.z_rear))
        zf = np.array(zf)
        on = t[zf[:, 0] > 0.0]
        assert on[-1] - on[0] == pytest.approx(0.3 / V, abs=2e-4)
        assert zf[:, 0].max() == pytest.approx(0.075, rel=1e-3)
        assert zf[:, 1].max() == pytest.approx(4.0 / 3.0 * V, rel=1e-3)
        on_r = t[zf[:, 2] > 0.0]
        assert on_r[0] - on[0] == pytest.approx(r.wheelbase / V, abs=2e-4)


def test_cleat_geometry():
    c = Cleat(1.0, 0.1, 0.02)
    assert c.height_slope(1.05)[0] == pytest.approx(0.02, rel=1e-15)
    assert c.height_slope(0.999) == (0.0, 0.0) and c.height_slope(1.1) == (0.0, 0.0)
    z, m = c.height_slope(1.0)
    assert z == 0.0 and m == 0.0                     # C1 at the edges
    assert c.height_slope(1.025)[1] == pytest.approx(math.pi * 0.02 / 0.1, rel=1e-12)


def test_flat():
    r = Road(params(mode=3))
    r.at(3.0)
    assert (r.z_front, r.z_rear, r.dz_front, r.dz_rear) == (0.0, 0.0, 0.0, 0.0)
    assert r.s == pytest.approx(50.0, rel=1e-15)


# ------------------------------------------------------------------ the FMU
def test_table_provenance():
    for p in TABLE:
        assert p.source.startswith(("paper", "assumed", "derived")), p.name
        assert p.description and p.unit, p.name
        assert p.check(p.value) is None, p.name


def test_fmu_declares_its_outputs():
    """(Validator, units, state, instances: tests/test_fmu_contract.py, for every FMU.)"""
    with zipfile.ZipFile(FMU) as zf:
        md = zf.read("modelDescription.xml").decode()
    for name in OUTPUTS:
        assert f'name="{name}"' in md


@pytest.mark.parametrize("p", [
    {"seed": 7, "road_class": 3, "speed": 50.0},
    {"mode": 1, "speed": 15.0, "x_obstacle": 0.5},
    {"mode": 2, "speed": 30.0, "x_obstacle": 0.3},
])
def test_fmu_matches_physics(p):
    h, n = 1e-3, 1500
    fmu = run_fmu(p, h, n)
    ref = run_physics(params(**p), h, n)
    assert np.array_equal(fmu, ref)
    assert np.any(fmu[:, 0] != 0.0)


def test_fmpy_simulate_with_start_time():
    """Another host (fmpy.simulate_fmu), started at t = 1 s: s counts from the start."""
    from fmpy import simulate_fmu
    res = simulate_fmu(str(FMU), start_time=1.0, stop_time=1.5, step_size=1e-3, output_interval=0.1,
                       start_values={"speed": 36.0, "seed": 5}, output=["s", "z_front"])
    assert res["s"][0] == 0.0
    assert res["s"][-1] == pytest.approx(5.0, rel=1e-12)
    r = Road(params(speed=36.0, seed=5), t0=1.0)
    r.at(res["time"][-1])
    assert res["z_front"][-1] == pytest.approx(r.z_front, rel=1e-12, abs=1e-15)


def test_fmu_initial_outputs_and_calculated_parameters():
    s = Slave(FMU, "init", params={"speed": 72.0, "seed": 3})
    try:
        r = Road(params(speed=72.0, seed=3))
        assert s.get("z_front") == r.z_front and s.get("z_rear") == r.z_rear
        assert s.get("s") == 0.0
        assert s.get("delay") == pytest.approx(1.3 / 20.0, rel=1e-15)
        assert s.get("sigma_z") == pytest.approx(
            math.sqrt(iso8608.synthesis_variance(2, 1001.3, 0.011, 2.83)), rel=1e-12)
        assert s.get("dx_grid") == pytest.approx(1001.3 / 32768, rel=1e-15)
    finally:
        s.free()


@pytest.mark.parametrize("bad,needle", [
    ({"speed": -10.0}, "speed = -10.0"),
    ({"speed": 0.0}, "speed = 0.0"),
    ({"road_class": 9}, "road_class = 9"),
    ({"road_class": 0}, "road_class = 0"),
    ({"speed": float("nan")}, "speed = nan"),
    ({"wheelbase": float("nan")}, "wheelbase = nan"),
    ({"mode": 4}, "mode = 4"),
    ({"n_min": 3.0}, "n_min = 3.0"),
    ({"dx": 0.2}, "dx = 0.2"),
    ({"length": 50.0}, "length = 50.0"),
    ({"length": 1.0e6, "dx": 0.05}, "length = 1000000.0"),
    ({"mode": 1, "bump_height": 0.2}, "bump_height = 0.2"),
    ({"mode": 2, "cleat_height": -0.01}, "cleat_height = -0.01"),
])
def test_bad_parameters_refused(bad, needle):
    with pytest.raises(FmiError) as e:
        Slave(FMU, "bad", params=bad)
    assert needle in str(e.value)
    assert "refused" in str(e.value)


def test_docs_table_is_current():
    """docs/road.md's tables are generated (harness.docs); every variable is in them."""
    from harness import docs
    doc = (Path(__file__).resolve().parent.parent / "docs" / "road.md").read_text()
    for body in docs.fmu_blocks("RoadProfile").values():
        assert body in doc
    from fmu_src.RoadProfile import VARIABLES
    for v in VARIABLES:
        assert f"| `{v.name}` | {v.causality} | {v.unit} |" in doc, v.name
