"""Run one fuzz case against an FMU in a child process, and check what the host may rely on.

A *case* is plain data (JSON with NaN/Infinity), so that any failure can be replayed:

    {"fmu": "SpEhsa", "fmus": "fmus/native/fmi3", "params": {"L_i": 1e-300}, "start": {"x": 0.02},
     "ops": [{"op": "set", "values": {"x": 0.021}}, {"op": "step", "h": 0.001}, ...]}

``fmus`` names the build (a directory of FMUs, fmus/ when absent); the FMU's model
description says which FMI version drives it. The child (``python tests/fuzz_runner.py
--serve``, or ``--replay CASE.json`` by hand) loads the FMU through FMPy's ``FMU2Slave`` or
``FMU3Slave`` (``fuzz_host``: the same calls in either version), instantiates it with
logging on, sets the parameters and start values, initialises at the start time ``t0``,
runs the operations, and always ends with freeInstance (as FMPy and most hosts do, after a
failure too). The properties are the same for both versions; after every call it checks:

- **finite when OK**: after a doStep, a state restore or an initialisation that returned
  OK or Warning, every output (and calculated parameter) can be read with status OK and
  is finite;
- **passivity** (SpEhsa, ``efficiency_model`` 1): ``E_elec + E_stored <= E_mech`` within
  the round-off margin ``ENERGY_RTOL * (sum of |E_*| outputs + E_level) + ENERGY_ATOL``,
  E_level the energy in the stores (``_energy_level``). ``E_stored`` is the change of the
  stored energy since the start, so this says the electrical energy delivered never
  exceeds the work put in plus the energy stored at the start. (``efficiency_model`` 0 is the paper's eq. (4)-(6), documented to
  create energy when the rotor back-drives the belt; it is not checked.)
- **dissipation**: books only a loss or a load fills (``DISSIPATIVE``) never go below
  zero, within the same margin;
- **energy balance** (BatteryCircuit): ``E_in = E_batt + E_dump + E_aux + E_stored +
  E_loss`` within the same margin (the implicit midpoint rule closes it to round-off);
- **a refused call changes nothing**: a doStep or a state restore that returns Discard
  or Error leaves every output and the serialized FMU state (the full state blob) bit for
  bit as they were;
- **a fixed parameter stays fixed**: writing one after initialisation (FMI 2.0 allows it
  only before) changes no output and not the state blob, whatever it returns, and is not
  taken with OK in silence;
- **refusals are statuses**: doStep never returns Fatal (it can refuse with Discard or
  Error; Fatal means an exception escaped into pythonfmu), no call of an FMU not built
  with pythonfmu returns Fatal (the native FMUs refuse with Error and stay usable), and a
  communication point further than ``COMM_TOL`` from the FMU's time is not accepted;
- **doStep's outputs** (FMI 3.0): no early return, no event to handle, no request to
  terminate with OK, and ``lastSuccessfulTime`` the end of a step taken, inside a step
  refused with Discard (``step_output_faults``);
- **no silent refusal**: a call returning Discard, Error or Fatal has logged a message
  at Warning or above;
- **the call sequence holds**: after terminate the outputs are as before and readable,
  and a doStep is refused; a variable read or written through another type's function
  (fmi2SetInteger on a Real, fmi3SetInt32 on an Enumeration, which is an Int64 in FMI
  3.0, ...) is refused;
- **restores restore**: setFMUState of a state taken earlier (or of the current one,
  serialized and deserialized) gives back the outputs it was taken with; reset plus the
  same initialisation gives the first initialisation's outputs.

The parent side (``Pool``) keeps one child alive across cases for speed, starts a fresh
one after a crash, and turns a crash (the child dies) or a hang (no answer within the
timeout, in CPU seconds of the child) into a failure carrying the case. After fmi2Fatal,
pythonfmu 0.7.0's freeInstance released objects twice: so a child that saw
``MAX_SUSPECTS`` cases return Fatal is ended (``flush``, also at the end of each test),
a crash or hang on its way out is a failure, and it is blamed on the case among them
that does it alone in a fresh child. The child runs with glibc's malloc checking
(``libc_malloc_debug``, ``glibc.malloc.check=3``) when available, so heap corruption
aborts at the call that does it instead of some cases later.
"""

import gc
import json
import math
import os
import select
import subprocess
import sys
import tempfile
from pathlib import Path

from fuzz_host import DISCARD, ERROR, FATAL, OK, WARNING, open_instance

ROOT = Path(__file__).resolve().parent.parent
MODELS = ("SpEhsa", "BatteryCircuit", "RoadProfile", "Motorcycle4Dof")
#: the builds fuzzed, each a directory of FMUs: the Python FMUs (FMI 2.0) in fmus/ and the
#: native FMI 3.0 build, or the directories SPEHSA_FUZZ_FMUS lists (separated by
#: os.pathsep, relative to the working directory), e.g. fmus/native/fmi2; a native build
#: holds only some of the four models
DEFAULT_DIRS = ("fmus", "fmus/native/fmi3")
FMU_DIRS = tuple(Path(d).resolve() if "SPEHSA_FUZZ_FMUS" in os.environ else ROOT / d
                 for d in os.environ.get("SPEHSA_FUZZ_FMUS", os.pathsep.join(DEFAULT_DIRS)).split(os.pathsep)
                 if d)


def fmu_dir_label(d):
    """A directory of FMUs as a case names it: relative to the repository when inside it."""
    d = Path(d).resolve()
    try:
        return d.relative_to(ROOT).as_posix()
    except ValueError:
        return str(d)


def fmu_path(case):
    """The .fmu a case runs: its ``fmus`` directory (relative to the repository, or
    absolute; fmus/ when absent) and its ``fmu`` model name."""
    return (ROOT / case.get("fmus", "fmus") / f"{case['fmu']}.fmu").resolve()


#: (directory label, model) of every FMU fuzzed: in fmus/ all four must be there, in
#: another build those it has
TARGETS = tuple((fmu_dir_label(d), n) for d in FMU_DIRS for n in MODELS
                if fmu_dir_label(d) == "fmus" or (d / f"{n}.fmu").exists())

#: relative round-off margin of the energy checks: each substep adds a round-off of about
#: eps = 2.2e-16 of the energy held in the stores and of the books themselves, so 1e-9 of
#: them covers some 4e6 substeps of round-off adding up in one direction, and is far below
#: any physical error worth finding (issue-class defects were 1e-3 to 3.5x)
ENERGY_RTOL = 1e-9
#: absolute margin [J] for books that are all near zero
ENERGY_ATOL = 1e-12

#: a communication point further than this [s] from the FMU's time (the start time plus
#: the accepted steps) must be refused: the shifts drawn are 1e-3 s and more, or NaN
COMM_TOL = 1e-6

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


# ====================================================================== child side
_BLOBS = {}  # path of an .fmu -> the blob of a default instance of it


def _default_blob(path):
    """The state blob of an initialised instance of the .fmu at ``path`` (default
    parameters), b"" when there is none."""
    path = Path(path)
    if path not in _BLOBS:
        _BLOBS[path] = b""
        if path.exists():
            inst = open_instance(path, "foreign")
            inst.initialise_default()
            _BLOBS[path] = inst.blob() or b""
            inst.terminate()
            inst.free()
    return _BLOBS[path]


def _foreign_blob(path):
    """A state blob of another model (default parameters, initialised): of the same
    build when it has one, else of the Python FMUs."""
    path = Path(path)
    other = {"SpEhsa": "BatteryCircuit"}.get(path.stem, "SpEhsa")
    here = path.parent / f"{other}.fmu"
    return _default_blob(here if here.exists() else ROOT / "fmus" / f"{other}.fmu")


#: the build of the same models in the other FMI version (another GUID): FMI 2.0 -> the
#: native FMI 3.0 build, FMI 3.0 -> the native FMI 2.0 build
_OTHER_VERSION = {2: "fmus/native/fmi3", 3: "fmus/native/fmi2"}


def _other_version_blob(path, version):
    """A state blob of the same model built for the other FMI version (b"" if none is built)."""
    return _default_blob(ROOT / _OTHER_VERSION[version] / Path(path).name)


def _bad_blob(kind, good, inst):
    """A state blob that no FMU should take as valid, made from a good one of ``inst``."""
    if kind == "truncated":
        return good[: len(good) // 2]
    if kind == "empty":
        return b"\x00"
    if kind == "garbage":
        return bytes((7 * k + 13) % 256 for k in range(max(16, len(good))))
    if kind == "foreign":
        return _foreign_blob(inst.path)
    if kind == "other-version":
        return _other_version_blob(inst.path, inst.version) or good[: len(good) // 2]
    if kind.startswith("json:"):
        # valid JSON, every number of the physics replaced by the given value
        value = float(kind.split(":", 1)[1])
        try:
            state = json.loads(good.rstrip(b"\x00").decode())
        except Exception:
            return good[: len(good) // 2]

        def poison(x):
            if isinstance(x, bool):
                return x
            if isinstance(x, (int, float)):
                return value
            if isinstance(x, dict):
                return {k: poison(v) for k, v in x.items()}
            if isinstance(x, list):
                return [poison(v) for v in x]
            return x
        if "physics" in state:
            state["physics"] = poison(state["physics"])
        else:
            state = poison(state)
        return json.dumps(state).encode()
    raise ValueError(kind)


def _blob_diff(a, b):
    """A short description of how two state blobs differ (for the report)."""
    if a is None or b is None:
        return f"blob {'missing' if a is None else 'present'} before, {'missing' if b is None else 'present'} after"
    try:
        ja, jb = json.loads(a.rstrip(b"\x00")), json.loads(b.rstrip(b"\x00"))
    except Exception:
        return f"blobs differ ({len(a)} vs {len(b)} bytes)"
    diffs = []

    def walk(x, y, path):
        if isinstance(x, dict) and isinstance(y, dict):
            for k in sorted(set(x) | set(y), key=str):
                walk(x.get(k), y.get(k), f"{path}.{k}" if path else str(k))
        elif x != y and not (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y)):
            diffs.append(f"{path}: {x!r} -> {y!r}")
    walk(ja, jb, "")
    return "; ".join(diffs[:6]) + (f" (+{len(diffs) - 6} more)" if len(diffs) > 6 else "")


def _same(a, b):
    """Outputs identical, NaN equal to NaN."""
    if a.keys() != b.keys():
        return False
    for k in a:
        x, y = a[k], b[k]
        if x != y and not (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y)):
            return False
    return True


def _changed(a, b):
    return [f"{k}: {a[k]!r} -> {b.get(k)!r}" for k in a if not _same({k: a[k]}, {k: b.get(k)})][:6]


def _energy_level(name, params, start, out):
    """The energy [J] held in the stores the books are differences of: the round-off of the
    books scales with it, not with the (possibly tiny) books. SpEhsa: the drivetrain's
    kinetic energy at the start velocity plus the change since; BatteryCircuit: the two
    capacitors now. Parameters not given take the model description's start values."""
    def param(n, default):
        x = params.get(n, default)
        return abs(float(x)) if isinstance(x, (int, float)) and math.isfinite(x) else 0.0
    if name == "SpEhsa":
        v0 = start.get("v", 0.0)
        v0 = float(v0) if math.isfinite(float(v0)) else 0.0
        return 0.5 * abs(out.get("m_eq", 0.0)) * v0 * v0 + abs(out["E_stored"])
    if name == "BatteryCircuit":
        return (0.5 * param("C_bus", 0.1) * out["v_bus"] ** 2 + 0.5 * param("C_1", 2000.0) * out["v_1"] ** 2)
    return 0.0


#: books that only a dissipation (or a load) fills: never below zero, whatever the input.
#: SpEhsa's gear loss only with efficiency_model 1 (model 0 is the paper's, see above);
#: E_elec: resistors and a bridge onto a bus take energy, they never give it back
DISSIPATIVE = {"SpEhsa": ("E_elec", "E_fric", "E_copper"), "BatteryCircuit": ("E_in", "E_dump", "E_aux", "E_loss")}
DISSIPATIVE_MODEL_1 = ("E_gear", "E_loss")


def check_energy(name, params, start, out):
    """The energy properties of this FMU on one set of outputs: a list of reasons."""
    level = _energy_level(name, params, start, out)
    reasons = []
    books = [abs(x) for k, x in out.items() if k.startswith("E_") and isinstance(x, float)]
    margin = ENERGY_RTOL * (sum(books) + level) + ENERGY_ATOL
    model_1 = name == "SpEhsa" and int(params.get("efficiency_model", 1)) == 1
    for k in DISSIPATIVE.get(name, ()) + (DISSIPATIVE_MODEL_1 if model_1 else ()):
        if out[k] < -margin:
            reasons.append(f"dissipation: {k} = {out[k]!r} J < 0 (margin {margin:.3g} J)")
    if model_1:
        em, ee, es, el = out["E_mech"], out["E_elec"], out["E_stored"], out["E_loss"]
        if ee + es > em + margin:
            reasons.append(f"passivity: E_elec + E_stored = {ee + es!r} J > E_mech = {em!r} J"
                           f" (E_elec {ee!r}, E_stored {es!r}, E_loss {el!r}; margin {margin:.3g} J)")
    elif name == "BatteryCircuit":
        total = sum(out[k] for k in ("E_batt", "E_dump", "E_aux", "E_stored", "E_loss"))
        if abs(out["E_in"] - total) > margin:
            reasons.append(f"energy balance: E_in = {out['E_in']!r} J but E_batt + E_dump + E_aux + E_stored"
                           f" + E_loss = {total!r} J (difference {out['E_in'] - total:.3g} J, margin {margin:.3g} J)")
    return reasons


def step_output_faults(status, out, t_before, t_after):
    """What is wrong with the outputs of one doStep (FMI 3.0's four; FMI 2.0's doStep has
    none, ``out`` is empty): a list of reasons. After Error the outputs are undefined
    (FMI 3.0 fmi3Error); otherwise this FMU, instantiated without event mode and without
    early return, has no event to handle and never returns early, and the time it reports
    is the end of the step when it took the step (OK, Warning), within ``COMM_TOL``, and
    between the start and the end of the step when it refused it (Discard). It has no
    stop condition of its own, so it does not ask to end the simulation with OK."""
    if not out or status >= ERROR:
        return []
    reasons = []
    if out["earlyReturn"]:
        reasons.append("earlyReturn = true (the host did not allow an early return)")
    if out["eventHandlingNeeded"]:
        reasons.append("eventHandlingNeeded = true (the instance runs without event mode)")
    last = out["lastSuccessfulTime"]
    if status <= WARNING:
        if out["terminateSimulation"]:
            reasons.append("terminateSimulation = true")
        if not abs(last - t_after) <= COMM_TOL:
            reasons.append(f"lastSuccessfulTime = {last!r} s is not the end of the step {t_after!r} s")
    elif not min(t_before, t_after) - COMM_TOL <= last <= max(t_before, t_after) + COMM_TOL:
        reasons.append(f"lastSuccessfulTime = {last!r} s is outside the step [{t_before!r}, {t_after!r}] s")
    return reasons


def expand(ops):
    """The operations with each ``sine`` op written out as its set and step ops.

    ``{"op": "sine", "n": n, "h": h, "f": f, "wave": {name: [offset, amplitude]},
    "rates": {rate_input: signal}, "chord": bool}`` sets each signal to offset + amplitude
    sin(2 pi f t) and each rate input to the signal's derivative (the chord slope over the
    step when ``chord``), then steps h, n times.
    """
    out = []
    for op in ops:
        if op["op"] != "sine":
            out.append(op)
            continue
        h, w, waves = float(op["h"]), 2.0 * math.pi * float(op["f"]), op["wave"]
        for j in range(int(op["n"])):
            t0, t1 = j * h, (j + 1) * h
            values = {k: o + a * math.sin(w * t0) for k, (o, a) in waves.items()}
            for rate, sig in op.get("rates", {}).items():
                o, a = waves[sig]
                values[rate] = (a * (math.sin(w * t1) - math.sin(w * t0)) / h if op.get("chord")
                                else a * w * math.cos(w * t0))
            if values:
                out.append({"op": "set", "values": values, "sine": j})
            out.append({"op": "step", "h": h, "sine": j})
    return out


def run_case(case):
    """Run one case in this process; return {"violations": [...], "trace": [...]}.
    ``case["known"]`` lists defects already known in the build, each with its own
    reproducer, that are not reported (``"step-after-terminate"``: a doStep after
    terminate is taken)."""
    name = case["fmu"]
    params = dict(case.get("params", {}))
    start = dict(case.get("start", {}))
    inst = open_instance(fmu_path(case))
    trace, violations = [], []
    known = set(case.get("known", ()))  # defects of this build already known (not reported)

    def where(k, op):
        return f"op {k} {json.dumps(op, allow_nan=True)}"

    def logged_since(n):
        return [m for s, m in inst.log[n:] if s >= WARNING]

    def check_refusal_logged(k, op, status, n_log):
        if status >= DISCARD and not logged_since(n_log):
            violations.append(f"{where(k, op)}: returned {STATUS[status]} without a message")

    def check_unchanged(k, op, what, out0, blob0):
        """The outputs and the serialized state are as they were before the call."""
        _, out1 = inst.read_all()
        blob1 = inst.blob()
        if out0 is not None and out1 is not None and not _same(out0, out1):
            violations.append(f"{where(k, op)}: {what} changed outputs: " + "; ".join(_changed(out0, out1)))
        elif blob0 != blob1:
            violations.append(f"{where(k, op)}: {what} changed the FMU state: " + _blob_diff(blob0, blob1))

    def check_outputs(k, op, what):
        s, out = inst.read_all()
        if s > WARNING:
            violations.append(f"{where(k, op)}: {what} returned OK but the output getter {inst.getter_failed}"
                              f" returned {STATUS[s]}")
            return None
        bad = [f"{n} = {x!r}" for n, x in out.items() if isinstance(x, float) and not math.isfinite(x)]
        if bad:
            violations.append(f"{where(k, op)}: {what} returned OK with non-finite outputs: {', '.join(bad[:6])}")
            return out
        for reason in check_energy(name, params, start, out):
            violations.append(f"{where(k, op)}: {what}: {reason}")
        return out

    inst.instantiate()
    alive = True          # False after Fatal: only freeInstance is allowed
    stepping = False      # True while doStep may be called (initialised, no Error)
    failed = False        # True after a call returned Error in step mode: FMI allows the
    #                       host to restore an FMU state taken before (or reset, or free)
    terminated = False    # True after terminate returned OK: outputs are readable, no step
    t = float(case.get("t0", 0.0))
    saved = None          # (FMU state, outputs, time) of the last get_state
    init_out = None

    def initialise(k, op):
        nonlocal alive, stepping, init_out
        n_log = len(inst.log)
        s = inst.enter_initialization(t)
        for n, value in {**params, **start}.items():
            s = max(s, inst.set(n, value))
        s = max(s, inst.exit_initialization())
        trace.append((k, "init", STATUS[s]))
        check_refusal_logged(k, op, s, n_log)
        if s >= FATAL:
            alive = False
        elif s <= WARNING:
            stepping = True
            init_out = check_outputs(k, op, "initialisation")
        return s

    initialise(-1, {"op": "init"})
    for k, op in enumerate(expand(case.get("ops", []))):
        kind = op["op"]
        if not alive or inst.fatal:
            break
        if kind == "reset":
            s = inst.reset()
            trace.append((k, "reset", STATUS[s]))
            if s >= FATAL:
                alive = False
                continue
            if s <= WARNING:
                stepping = failed = terminated = False
                t = float(case.get("t0", 0.0))
                if saved is not None:  # an FMU state outlives a reset: the host frees it
                    inst.free_state(saved[0])
                saved = None
                before = init_out
                if initialise(k, op) <= WARNING and before is not None and init_out is not None:
                    if not _same(before, init_out):
                        violations.append(f"{where(k, op)}: after reset and the same initialisation the outputs"
                                          f" differ from the first: {'; '.join(_changed(before, init_out))}")
            continue
        if not stepping and not (kind == "set_state" and failed) and not (kind == "step" and terminated):
            continue  # not initialised, terminated or in Error: a host would only reset or free
            #           (or, after Error, restore a state taken before); after terminate, a
            #           doStep is tried, and must be refused
        if kind == "terminate":
            _, out0 = inst.read_all()
            s = inst.terminate()
            trace.append((k, "terminate", STATUS[s]))
            stepping = False
            alive = s < FATAL
            if s <= WARNING:
                # FMI allows reading the outputs after terminate: they are the last step's
                terminated = True
                _, out1 = inst.read_all()
                if out0 is not None and out1 is not None and not _same(out0, out1):
                    violations.append(f"{where(k, op)}: terminate changed outputs: "
                                      + "; ".join(_changed(out0, out1)))
            continue
        if kind in ("step", "set_param", "bad_blob", "wrong_type"):
            _, out0 = inst.read_all()
            blob0 = inst.blob()
            n_log = len(inst.log)
            if kind == "step":
                t_comm = t + float(op.get("shift", 0.0))
                s, step_out = inst.do_step(t_comm, float(op["h"]))
                what = f"doStep(t = {t_comm!r}, h = {op['h']!r})"
            elif kind == "set_param":
                s = inst.set(op["name"], op["value"])
                what = f"setting parameter {op['name']} = {op['value']!r} after initialisation"
            elif kind == "wrong_type":
                s, fname = inst.wrong_type(op["name"], op.get("value", 0.0), op.get("get", False))
                what = f"{fname} of {op['name']} (a {inst.vars[op['name']].type})"
            else:
                bad = _bad_blob(op["kind"], blob0 or b"{}", inst)
                s, st = inst.deserialize(bad)
                what = f"deSerializeFMUstate({op['kind']} blob)"
                if s <= WARNING:
                    s = inst.set_state(st)
                    what = f"setFMUstate({op['kind']} blob)"
                    if s < FATAL:
                        inst.free_state(st)
            trace.append((k, kind, STATUS[s]))
            check_refusal_logged(k, op, s, n_log)
            if kind == "step" and s >= FATAL:
                # doStep can refuse with a status (Discard, Error): Fatal is an escaped exception
                violations.append(f"{where(k, op)}: {what} returned Fatal: "
                                  + " | ".join(m[:200] for m in logged_since(n_log)))
            if kind == "step" and s <= WARNING and not abs(t_comm - t) <= COMM_TOL:
                violations.append(f"{where(k, op)}: {what} was accepted ({STATUS[s]}) at a communication"
                                  f" point {t_comm - t!r} s away from the FMU's time {t!r} s")
            if kind == "step" and terminated and s <= WARNING and "step-after-terminate" not in known:
                violations.append(f"{where(k, op)}: {what} after terminate was accepted ({STATUS[s]})")
            if kind == "wrong_type" and s <= WARNING:
                violations.append(f"{where(k, op)}: {what} was accepted ({STATUS[s]}): a variable is accessed"
                                  " through its own type only")
            if kind == "step":
                violations.extend(f"{where(k, op)}: {what} returned {STATUS[s]} but {reason}"
                                  for reason in step_output_faults(s, step_out, t, t_comm + float(op["h"])))
            if s >= FATAL:
                alive = False
                continue
            if s <= WARNING and kind == "set_param":
                # FMI 2.0 allows no write of a fixed parameter after initialisation: taken
                # without a word, or applied (now or at the next state restore), it is a defect
                if s == OK and not logged_since(n_log):
                    violations.append(f"{where(k, op)}: {what} returned OK without a message")
                check_unchanged(k, op, f"{what} ({STATUS[s]})", out0, blob0)
                continue
            if s <= WARNING:
                if kind == "step":
                    t = (t_comm if math.isfinite(t_comm) else t) + float(op["h"])
                check_outputs(k, op, what)
                continue
            # refused: nothing may have changed
            check_unchanged(k, op, f"{what} was refused ({STATUS[s]}) but", out0, blob0)
            if s == ERROR:
                stepping, failed = False, not terminated
            continue
        if kind == "set":
            n_log = len(inst.log)
            s = OK
            for n, value in op["values"].items():
                s = max(s, inst.set(n, value))
            trace.append((k, "set", STATUS[s]))
            check_refusal_logged(k, op, s, n_log)
            if s >= FATAL:
                alive = False
            elif s == ERROR:
                stepping, failed = False, True
            continue
        if kind == "get_state":
            s, st = inst.get_state()
            trace.append((k, "get_state", STATUS[s]))
            if s <= WARNING:
                _, out = inst.read_all()
                if saved is not None:
                    inst.free_state(saved[0])
                saved = (st, out, t)
            elif s >= FATAL:
                alive = False
            continue
        if kind in ("set_state", "roundtrip"):
            if kind == "set_state":
                if saved is None:
                    continue
                st, out_then, t_then = saved
            else:  # serialize the current state, deserialize it, set it: nothing changes
                s, st_now = inst.get_state()
                if s > WARNING:
                    continue
                _, out_then = inst.read_all()
                t_then = t
                s, b = inst.serialize(st_now)
                inst.free_state(st_now)
                if s > WARNING:
                    continue
                s, st = inst.deserialize(b)
                if s > WARNING:
                    violations.append(f"{where(k, op)}: the FMU refused its own serialized state ({STATUS[s]})")
                    continue
            s = inst.set_state(st)
            trace.append((k, kind, STATUS[s]))
            if kind == "roundtrip":
                inst.free_state(st)
            if s >= FATAL:
                alive = False
                continue
            if s <= WARNING:
                t = t_then
                stepping, failed = True, False  # the state restored was taken in step mode
                out = check_outputs(k, op, "setFMUState")
                if out is not None and out_then is not None and not _same(out_then, out):
                    violations.append(f"{where(k, op)}: after setFMUState the outputs differ from when the state"
                                      f" was taken: {'; '.join(_changed(out_then, out))}")
            continue
        raise ValueError(f"unknown op {kind!r}")

    if saved is not None and alive and not inst.fatal:
        inst.free_state(saved[0])
    # what every FMPy host does at the end, whatever happened before
    if alive and stepping and not inst.fatal:
        inst.terminate()
    inst.free()
    trace.append(("end", "freeInstance", "returned"))
    if inst.getter_failed and not any("getter" in v for v in violations):
        violations.append(f"{inst.getter_failed} failed (getters never fail: every output is a value)")
    if inst.fatal and not inst.may_return_fatal and "DoStep" not in inst.fatal:
        violations.append(f"{inst.fatal} returned Fatal: this FMU refuses with Error (or Discard) and stays"
                          " usable; Fatal is pythonfmu's way only")
    log = [f"{STATUS[s] if 0 <= s < 6 else s}: {m[:300]}" for s, m in inst.log][-8:]
    gc.collect()  # objects released twice show up here rather than some cases later
    return {"violations": violations, "trace": trace,
            "fatal": bool(inst.fatal), "log": log}


def run_repeated(case):
    """``run_case`` ``case["repeat"]`` times in this process (1 by default), one instance
    after the other; the violations of all runs (they share one interpreter). After a run
    that saw Fatal, a fresh instance (of the same build) with default parameters must still initialise and
    step with OK in this process (the canary of a damaged interpreter or heap)."""
    result = None
    for n in range(int(case.get("repeat", 1))):
        r = run_case(case)
        if result is None:
            result = r
        else:
            result["violations"] += [f"run {n + 1}: {v}" for v in r["violations"]]
            result["fatal"] = result["fatal"] or r["fatal"]
            result["log"] = r["log"]
        if r["fatal"]:
            canary = run_case({"fmu": case["fmu"], "fmus": case.get("fmus", "fmus"),
                               "ops": [{"op": "step", "h": 1e-3}]})
            bad = [f"{op} {s}" for _, op, s in canary["trace"] if s not in ("OK", "Warning", "returned")]
            if bad or canary["violations"]:
                result["violations"].append(
                    "after Fatal and freeInstance, a fresh default instance in the same process failed: "
                    + "; ".join(bad + canary["violations"]) + " | " + " | ".join(canary["log"]))
    return result


def _serve(fd_in, fd_out):
    """Answer one JSON case per line with one JSON result per line, until EOF."""
    rd = os.fdopen(fd_in, "r")
    wr = os.fdopen(fd_out, "w")
    for line in rd:
        case = json.loads(line)
        try:
            result = run_repeated(case)
        except Exception as e:  # a bug of the runner itself, not of the FMU
            result = {"error": f"{type(e).__name__}: {e}"}
        wr.write(json.dumps(result, allow_nan=True) + "\n")
        wr.flush()


# ===================================================================== parent side
def _child_env():
    env = dict(os.environ)
    debug = Path("/lib/x86_64-linux-gnu/libc_malloc_debug.so.0")
    if debug.exists() and sys.platform.startswith("linux"):
        env["LD_PRELOAD"] = (str(debug) + " " + env.get("LD_PRELOAD", "")).strip()
        env["GLIBC_TUNABLES"] = "glibc.malloc.check=3"
    # the FMU runs what it carries: nothing of the project's sources on the path
    env.pop("PYTHONPATH", None)
    return env


#: a case is a hang when its child has used ``timeout`` seconds of CPU without answering
#: (CPU, not wall time: the machine may be shared), or WALL_FACTOR times that of wall time
WALL_FACTOR = 10.0


def _cpu_seconds(pid):
    """User + system CPU time [s] of a running child (Linux /proc), None elsewhere."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


#: a child that saw this many cases return Fatal is ended (and its exit judged)
MAX_SUSPECTS = 8


class CaseFailed(AssertionError):
    """The child crashed, hung, or reported violations; the message carries the case."""


class Pool:
    """One reusable child process running cases; a fresh one after a crash or a hang.
    ``timeout``: CPU seconds a case may take."""

    def __init__(self, timeout=10.0):
        self.timeout = timeout
        self.proc = None
        self.cases_run = 0
        self.suspects = []  # cases since the child's start that returned Fatal (JSON)

    def _start(self):
        self.proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--serve"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     cwd=tempfile.gettempdir(), env=_child_env(), text=True, bufsize=1)

    def _discard(self):
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            err = ""
            try:
                _, err = self.proc.communicate(timeout=5)
            except Exception:
                pass
            self.proc = None
            return (err or "").strip().splitlines()[-5:]
        return []

    def run(self, case):
        """Result dict of ``case``; raises CaseFailed on a crash or hang."""
        if self.proc is None or self.proc.poll() is not None:
            self._discard()
            self._start()
        self.cases_run += 1
        line = json.dumps(case, allow_nan=True)
        try:
            self.proc.stdin.write(line + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            pass
        cpu0, wall = _cpu_seconds(self.proc.pid), 0.0
        while True:
            ready, _, _ = select.select([self.proc.stdout], [], [], 0.25)
            if ready:
                break
            wall += 0.25
            cpu = _cpu_seconds(self.proc.pid)
            used = (cpu - cpu0) if cpu is not None and cpu0 is not None else wall
            if used > self.timeout or wall > WALL_FACTOR * self.timeout:
                self._discard()
                raise CaseFailed(f"hang: no answer after {used:.1f} s of CPU ({wall:.0f} s)\n  case: {line}")
        answer = self.proc.stdout.readline()
        if not answer:
            self.proc.wait(timeout=5)
            code = self.proc.returncode
            tail = self._discard()
            sig = f"signal {-code}" if code is not None and code < 0 else f"exit status {code}"
            raise CaseFailed(f"crash: the host process died ({sig}); stderr: {' | '.join(tail)}\n  case: {line}")
        result = json.loads(answer)
        if result.get("fatal") or "error" in result:
            # after fmi2Fatal pythonfmu 0.7.0 may have corrupted the heap: the child is ended
            # after a few such cases, and a crash on its way out is blamed on them
            self.suspects.append(line)
            if "error" in result or len(self.suspects) >= MAX_SUSPECTS:
                self.flush()
        return result

    def _exit_code(self):
        """End the current child; its exit status (None: it hung on the way out)."""
        if self.proc is None:
            return 0
        try:
            self.proc.stdin.close()
        except (BrokenPipeError, OSError):
            pass
        try:
            code = self.proc.wait(timeout=WALL_FACTOR * self.timeout)
        except subprocess.TimeoutExpired:
            code = None
        self._discard()
        return code

    def flush(self):
        """End the child if any case since its start returned Fatal, and raise CaseFailed
        (with the case that does it alone, when one does) if it crashes or hangs on exit."""
        suspects, self.suspects = self.suspects, []
        if not suspects:
            return
        code = self._exit_code()
        if code == 0:
            return
        what = "hang" if code is None else (f"signal {-code}" if code < 0 else f"exit status {code}")
        alone = [c for c in suspects if self._fails_alone(c)] if len(suspects) > 1 else suspects
        if alone:
            raise CaseFailed(f"crash at exit after the case ({what})\n  case: {alone[0]}")
        raise CaseFailed(f"crash at exit ({what}) after these cases in one process, none alone:\n"
                         + "\n".join(f"  case: {c}" for c in suspects))

    def _fails_alone(self, line):
        """Whether the case (JSON) crashes a fresh child, or the child on its way out."""
        self._discard()
        try:
            self.run(json.loads(line))
        except CaseFailed:
            self.suspects = []
            return True
        self.suspects = []
        return self._exit_code() != 0

    def check(self, case):
        """Run ``case`` and raise CaseFailed unless every property held."""
        result = self.run(case)
        if "error" in result:
            raise CaseFailed(f"runner error {result['error']}\n  case: {json.dumps(case, allow_nan=True)}")
        if result["violations"]:
            raise CaseFailed("\n".join(result["violations"]) + f"\n  case: {json.dumps(case, allow_nan=True)}"
                             + "\n  log tail: " + " | ".join(result["log"]))
        return result

    def close(self):
        """End the child (without judging its exit: call ``flush`` first for that)."""
        if self.proc is not None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=10)
            except Exception:
                pass
            self._discard()


if __name__ == "__main__":
    if sys.argv[1:2] == ["--serve"]:
        # the protocol gets its own descriptors: whatever the FMU prints goes to stderr
        fd_out = os.dup(1)
        os.dup2(2, 1)
        _serve(0, fd_out)
    elif sys.argv[1:2] == ["--replay"]:
        arg = sys.argv[2]
        case = json.loads(arg if arg.lstrip().startswith("{") else Path(arg).read_text())
        pool = Pool()
        try:
            result = pool.check(case)
            print("every property held; trace:", " ".join(f"{k}:{op}={s}" for k, op, s in result["trace"]))
        except CaseFailed as e:
            sys.exit(str(e))
        finally:
            pool.close()
    else:
        sys.exit("usage: fuzz_runner.py --serve | --replay CASE.json|'{...}'")
