"""The state each physics class declares for FMU get/set state is the state its steps write.

Each physics class declares its state once (``STATE``) and its slave saves that:
``getattr(physics, name)`` for each declared name, through the JSON of the state blob,
restored with ``setattr`` on a freshly built object (``fmi.state.like`` puts the blob's
lists back into the physics' tuples). An attribute a step writes that is not declared
is lost on restore, silently until a round trip happens to pass through a state where it
matters. So for every physics class, over runs through its regimes:

- every attribute a step writes (an instance attribute whose value changes, or a new
  one) is declared, or is named below as not state with the reason; and, whether a run
  reaches it or not, every attribute a method assigns outside the set-up from the
  parameters (``__init__``, ``_derive``) is so too (read from the class's source);
- every declared name is readable and is written by a step or set at (re)start;
- the declaration is enough: a fresh object given the declared state of one half-way
  through a run, as the blob's bytes carry it, continues it bit for bit, every attribute
  (the caches apart) equal every 20 steps and at the end;
- each slave saves what its physics class declares.
"""

import ast
import inspect
import math
import textwrap

import pytest

from fmu_src.BatteryCircuit import BatteryCircuit
from fmu_src.Motorcycle4Dof import Motorcycle4Dof
from fmu_src.RoadProfile import RoadProfile
from fmu_src.SpEhsa import SpEhsa
from fmu_src.battery.circuit import Circuit
from fmu_src.battery.params import DEFAULTS as BATTERY
from fmu_src.fmi import state as fmu_state
from fmu_src.params_table import defaults
from fmu_src.road.params import TABLE as ROAD_TABLE
from fmu_src.road.profile import Road
from fmu_src.sp_ehsa.absorber import Absorber
from fmu_src.sp_ehsa.params import parameter_set
from fmu_src.vehicle.model import Motorcycle
from fmu_src.vehicle.params import TABLE as VEHICLE_TABLE

#: attributes a step writes that are not state, per class, each with the reason
NOT_STATE = {
    Motorcycle: {
        "_s": "cache behind the property s (declared; recomputed from y and u)",
        "_a_body": "cache behind the property a_body (declared)",
        "_P": "cache behind the property P (declared)",
        "_E0": "the energies at the step's start, read only by the property P (declared)",
        "_h": "the step length, read only by the property P (declared)",
    },
    Absorber: {
        "_impulse": "scratch of one step, zeroed at its start",
        "_tab_key": "which step length's update cache _tab is",
    },
    Circuit: {
        "_msgs": "scratch of one step (its event texts), emptied at its start",
        "_tau": "scratch of one step, zeroed at its start",
    },
    Road: {},
}
#: caches of parameter-derived updates: filled by steps, left out of the comparisons
CACHES = {
    Motorcycle: {"_acc", "_upd", "_pieces", "_a_rows"},
    Absorber: {"_cache", "_tab"},
    Circuit: {"_cache", "_rows_cache"},
    Road: set(),
}


def _data(v):
    """A comparable image of a value: floats by their bits, containers by their items,
    objects by their attributes, functions by name."""
    if isinstance(v, float):
        return ("f", v.hex())
    if isinstance(v, (bool, int, str)) or v is None:
        return v
    if isinstance(v, (tuple, list)):
        return (type(v).__name__, tuple(_data(x) for x in v))
    if isinstance(v, dict):
        return ("dict", tuple((k, _data(x)) for k, x in v.items()))
    if callable(v):
        return ("fn", getattr(v, "__qualname__", repr(v)))
    if hasattr(v, "__dict__"):
        return (type(v).__name__, _data(vars(v)))
    slots = getattr(type(v), "__slots__", None)
    if slots is not None:
        return (type(v).__name__, tuple(_data(getattr(v, n, None)) for n in slots))
    return repr(v)


def _image(obj, skip=(), mutable_only=False):
    """{attribute: _data(value)} of an object's instance attributes; ``mutable_only``:
    only the containers that can change in place (dicts, lists)."""
    return {k: _data(v) for k, v in vars(obj).items()
            if k not in skip and (not mutable_only or isinstance(v, (dict, list)))}


# ------------------------------------------------------------------ runs
def _vehicle_runs():
    """(params, steps): a step is a callable(model). Bumps with contact loss and stops
    in both rear modes, a rough random road with tangent slopes (road jumps), steps
    longer than h_max."""
    cases = [({"mode": 1, "speed": 50.0, "x_obstacle": 1.0, "bump_height": 0.12},
              {"rear_damper": 0, "rear_stops": 1}, 5e-4, 1600, True),
             ({"mode": 1, "speed": 30.0, "x_obstacle": 1.0}, {"rear_damper": 1}, 1e-3, 700, True),
             ({"mode": 0, "road_class": 4, "speed": 80.0, "ramp": 5.0}, {"rear_damper": 0}, 1e-3, 400, False),
             ({"mode": 2, "speed": 40.0, "x_obstacle": 1.0}, {"rear_damper": 1}, 4e-3, 150, False)]
    runs = []
    for road_p, veh_p, h, n, chord in cases:
        road = Road({**defaults(ROAD_TABLE), **road_p})
        pts = []
        for k in range(n + 1):
            road.at(k * h)
            pts.append((road.z_front, road.z_rear, road.dz_front, road.dz_rear))
        steps = []
        for k in range(n):
            zf, zr, dzf, dzr = pts[k]
            if chord:
                dzf, dzr = (pts[k + 1][0] - zf) / h, (pts[k + 1][1] - zr) / h

            def step(m, a=(zf, zr, dzf, dzr), h=h):
                m.step(*a, 1500.0 * m._kin[7] + 200.0, h)     # a damper-like F_shock
            steps.append(step)
        runs.append((Motorcycle, {**defaults(VEHICLE_TABLE), **veh_p}, steps))
    return runs


def _absorber_runs():
    """Load modes 0, 1 (R_load changing), 2 (bridge, v_bus changing), backlash with
    efficiency model 1 and K_i != K_gen, end-stop excursions both ways, steps longer
    than h_max."""
    base = parameter_set("motorcycle")
    cases = [({}, 1e-3, 0.03, 3.0), ({"load_mode": 1}, 1e-3, 0.02, 3.0),
             ({"load_mode": 2, "efficiency_model": 1, "backlash": 2e-4, "output_mode": 2}, 1e-3, 0.02, 1.5),
             ({"load_mode": 0, "output_mode": 1}, 5e-3, 0.025, 4.0)]
    runs = []
    for over, h, amp, freq in cases:
        p = {**base, **over}
        if p["load_mode"] == 2:
            p["K_i"] = 1.05 * p["K_gen"]
        n = int(round(0.8 / h))
        x = [0.02 + amp * math.sin(2 * math.pi * freq * k * h) for k in range(n + 1)]
        steps = []
        for k in range(n):
            R, vb = 2.0 + 8.0 * (k % 7) / 7.0, 12.0 + 2.0 * math.sin(k * h)

            def step(a, xk=x[k], vk=(x[k + 1] - x[k]) / h, R=R, vb=vb, h=h):
                a.step(xk, vk, R, vb, h)
            steps.append(step)
        runs.append((Absorber, p, steps))
    return runs


def _circuit_runs():
    """Cut-off, dump regulating and full, aux load with its disconnect, reconnect."""
    p = {**BATTERY, "soc0": 0.99, "Q_nom": 0.003, "P_aux_nom": 30.0, "V_rec": 13.9}
    h = 1e-3
    steps = [lambda c, i=60.0 * max(0.0, math.sin(2 * math.pi * k * h)) ** 3: c.step(i, h)
             for k in range(6000)]
    return [(Circuit, p, steps)]


def _road_runs():
    runs = []
    for mode in (0, 1, 2, 3):
        steps = [lambda r, t=k * 1e-3: r.step(t, 1e-3) for k in range(300)]
        runs.append((Road, {**defaults(ROAD_TABLE), "mode": mode, "speed": 40.0}, steps))
    return runs


DECLARED = {Motorcycle: Motorcycle.STATE, Absorber: Absorber.STATE, Circuit: Circuit.STATE,
            Road: Road.STATE}
RUNS = {Motorcycle: _vehicle_runs, Absorber: _absorber_runs, Circuit: _circuit_runs, Road: _road_runs}
CLASSES = list(RUNS)


def _written(cls, p, steps):
    """(object after the run, names of the instance attributes its steps write): those
    assigned during a step, and those changed in place (a dict's entries), the caches
    apart."""
    assigned = set()
    recording = []

    def setattr_(self, name, value):
        if recording:
            assigned.add(name)
        object.__setattr__(self, name, value)

    obj = type(cls.__name__, (cls,), {"__setattr__": setattr_})(p)
    skip = CACHES[cls]
    written = set()
    before = _image(obj, skip, mutable_only=True)
    for step in steps:
        recording.append(True)
        step(obj)
        recording.clear()
        after = _image(obj, skip, mutable_only=True)
        written |= {k for k, v in after.items() if before.get(k, ()) != v}
        before = after
    return obj, written | assigned


@pytest.mark.parametrize("cls", CLASSES, ids=[c.__name__ for c in CLASSES])
def test_every_attribute_a_step_writes_is_declared_state(cls):
    declared = set(DECLARED[cls])
    written = set()
    for _, p, steps in RUNS[cls]():
        written |= _written(cls, p, steps)[1]
    missing = written - declared - set(NOT_STATE[cls]) - CACHES[cls]
    assert not missing, f"{cls.__name__} steps write {sorted(missing)}, which its state does not declare"
    # the exceptions are real: each one is written (else it is a stale entry here)
    assert set(NOT_STATE[cls]) <= written | CACHES[cls], sorted(set(NOT_STATE[cls]) - written)


#: the methods that set up an object from its parameters: what they assign is fixed by
#: the parameters (a fresh object rebuilds it), not state
SETUP = {"__init__", "_derive"}


def _assigned(cls):
    """{attribute: methods} of the ``self.<attribute>`` assignments (plain, augmented,
    annotated, of an item or a slice of it) in the methods of ``cls`` outside SETUP."""
    found = {}
    for fn in ast.walk(ast.parse(textwrap.dedent(inspect.getsource(cls)))):
        if not isinstance(fn, ast.FunctionDef) or fn.name in SETUP:
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Assign):
                targets = node.targets
            elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
                targets = [node.target]
            else:
                continue
            for t in targets:
                for e in ast.walk(t):
                    if isinstance(e, ast.Attribute) and isinstance(e.value, ast.Name) and e.value.id == "self":
                        found.setdefault(e.attr, set()).add(fn.name)
    return found


@pytest.mark.parametrize("cls", CLASSES, ids=[c.__name__ for c in CLASSES])
def test_every_attribute_a_method_assigns_is_declared_state(cls):
    known = set(DECLARED[cls]) | set(NOT_STATE[cls]) | CACHES[cls]
    assigned = _assigned(cls)
    missing = {k: sorted(v) for k, v in assigned.items() if k not in known}
    assert not missing, f"{cls.__name__} assigns {missing} (attribute: methods), which its state does not declare"
    assert set(DECLARED[cls]) & set(assigned), "no declared attribute found assigned: the parse proves nothing"


@pytest.mark.parametrize("cls", CLASSES, ids=[c.__name__ for c in CLASSES])
def test_every_declared_name_is_state_the_object_has(cls):
    _, p, steps = RUNS[cls]()[0]
    fresh = _image(cls(p))
    obj, written = _written(cls, p, steps)
    for name in DECLARED[cls]:
        getattr(obj, name)          # readable (a property or an attribute)
        backing = [k for k in fresh if k == name or k.lstrip("_") == name or k.startswith(name + "_")]
        assert backing, f"{cls.__name__}.{name} is declared but is not an attribute the object keeps"
    assert len(set(DECLARED[cls])) == len(DECLARED[cls]), "a name is declared twice"
    assert written, "the run writes nothing: the test would prove nothing"


@pytest.mark.parametrize("cls", CLASSES, ids=[c.__name__ for c in CLASSES])
def test_the_declared_state_continues_a_run_bit_for_bit(cls):
    skip = CACHES[cls]
    seen = []
    for _, p, steps in RUNS[cls]():
        a = cls(p)
        half = len(steps) // 2
        for step in steps[:half]:
            step(a)
        b = cls(p)
        blob = fmu_state.from_bytes(fmu_state.to_bytes({n: getattr(a, n) for n in DECLARED[cls]}))
        for name in DECLARED[cls]:
            setattr(b, name, fmu_state.like(getattr(b, name), blob[name]))
        rest = steps[half:]
        for k, step in enumerate(rest):
            step(a)
            step(b)
            if k % 20 and k != len(rest) - 1:
                continue        # (a difference, once there, stays)
            ia, ib = _image(a, skip), _image(b, skip)
            diff = sorted(n for n in set(ia) | set(ib) if ia.get(n) != ib.get(n))
            assert not diff, f"{cls.__name__}: {diff} differ {k + 1} steps after the restore"
        seen.append(a)
    # the runs reach what they are there for (else the comparison proves less)
    COVERED[cls](seen)


@pytest.mark.parametrize("slave, cls", [(Motorcycle4Dof, Motorcycle), (SpEhsa, Absorber), (BatteryCircuit, Circuit),
                                        (RoadProfile, Road)],
                         ids=["Motorcycle4Dof", "SpEhsa", "BatteryCircuit", "RoadProfile"])
def test_each_slave_saves_the_state_its_physics_class_declares(slave, cls):
    assert slave.STATE is cls.STATE


COVERED = {
    Motorcycle: lambda ms: (ms[0].E["stop"] > 0.0 and ms[1].E["stop"] > 0.0 and ms[2].jumps > 0
                            and min(m.E["tyre"] for m in ms) > 0.0) or pytest.fail("runs miss stops or jumps"),
    Absorber: lambda abs_: (abs_[0].stop_hits > 0 and abs_[2].E_diode > 0.0)
    or pytest.fail("runs miss the end stops or the bridge"),
    Circuit: lambda cs: (cs[0].cutoffs > 0 and cs[0].E["aux"] > 0.0 and cs[0].E["dump"] > 0.0)
    or pytest.fail("run misses the cut-off, aux or dump"),
    Road: lambda rs: None,
}


def test_the_absorber_state_is_plain_numbers():
    """SpEhsa's fast doStep saves the state as the attrgetter's tuple, uncopied, and puts
    it back on a refusal: that is exact only if every declared value is a number (no
    container a step could change in place) read from a plain attribute (a property
    would build its value anew on every step's snapshot, as E did)."""
    props = {n for n in Absorber.STATE if isinstance(getattr(Absorber, n, None), property)}
    assert not props, f"properties in Absorber.STATE: {sorted(props)}"
    for _, p, steps in _absorber_runs():
        a = Absorber(p)
        for step in steps[:200]:
            step(a)
        kinds = {n: type(getattr(a, n)).__name__ for n in Absorber.STATE
                 if not isinstance(getattr(a, n), (bool, int, float, type(None)))}
        assert not kinds, kinds
