"""The coupled system of Section V: road, motorcycle and SP-EHSA, as an SSP 1.0 file.

``systems/MotorcycleEhsa.ssp`` (a zip: ``SystemStructure.ssd`` and the three FMUs under
``resources/``) is generated here from the FMUs in ``fmus/``, so it stays in step with
them (``python -m harness.system`` rewrites it; a test fails when it is stale).
``systems/MotorcycleEhsa.ssd`` is the same system description with the sources pointing
at ``../fmus/*.fmu``, for hosts that read a bare .ssd (libcosim) and for reading diffs.
``systems/MotorcycleEhsaNative.ssp`` is the same system with the native (C, FMI 2.0)
SpEhsa.fmu inside in place of the Python one (``harness.fmus``, variant "native"); the
harness reads it when that variant is on (``--native``).

What the SSP holds:

- three components, in the order a Gauss-Seidel master steps them: ``absorber``
  (SpEhsa.fmu) first, then ``bike`` (Motorcycle4Dof.fmu), then ``road``
  (RoadProfile.fmu), which has no inputs;
- seven connections: bike.x_shock/v_shock -> absorber.x/v, absorber.F -> bike.F_shock,
  road.z_front/z_rear/dz_front/dz_rear -> bike.z_road_*/dz_road_*;
- parameter values (inline ``ssv:ParameterSet`` per component): the road's wheelbase
  equal to the motorcycle's (read from Motorcycle4Dof's model description), a 15 m
  fade-in ``ramp``, the headline road (class B, 60 km/h, seed 1); the absorber's
  start ``x`` equal to the motorcycle's ``x_shock`` after its initialisation (the
  static sag, read by instantiating the motorcycle), start ``v`` 0, and
  ``output_mode`` 2, because the hosts that run an SSP as it is (libcosim, FMPy's
  ``simulate_ssp``) are Jacobi masters;
- a default experiment: start 0, stop 60 s (one Table I run per seed), and the 1 ms
  step in libcosim's fixed-step annotation, the only place SSP 1.0 has for a step size
  (each FMU's own DefaultExperiment says 1 ms too). FMPy's ``simulate_ssp`` reads none of
  it: called without arguments it runs 1 s at 10 ms (stop_time 1, step stop_time/100).

What reads it:

- ``load()`` (this module) parses the archive with FMPy's own SSD reader
  (``fmpy.ssp.ssd.read_ssd``, which validates it against the SSP 1.0 schema) and builds
  a ``harness.cosim.System`` in the component order, applying each component's
  parameter set and any overrides. The harness runs it Jacobi (``SCHEME``), as libcosim
  does; with ``scheme="gauss-seidel"`` (absorber first) the absorber's ``output_mode``
  becomes 1 (mean force over the step, the right output for a Gauss-Seidel master)
  unless told otherwise, the only value the loader changes on its own.
- libcosim (libcosimpy ``CosimExecution.from_ssp_file``) reads the .ssp or the .ssd
  directly (``tests/test_system.py`` runs it and compares the harvested power).
- FMPy's ``fmpy.ssp.simulation.simulate_ssp`` is not used: it sets every connected input
  to 0.0 before the first step (the absorber would see x = 0, full extension, against
  the motorcycle's 13.3 mm) and applies no parameter bindings of the file.

The road's derivative outputs are exact tangents; the motorcycle takes its road rates as
a first-order hold and books the O(h^2) mismatch as road work (one warning per run), see
docs/motorcycle.md. A master that wants chords would need a non-SSP connection.
"""

import atexit
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from harness.archive import zip_bytes
from harness import fmus
from harness.build import FMUS, ROOT
from harness.cosim import System
from harness.errors import UserError
from harness.fmi_host import Slave

SYSTEMS = ROOT / "systems"
SSP = SYSTEMS / "MotorcycleEhsa.ssp"
SSD = SYSTEMS / "MotorcycleEhsa.ssd"
SSP_NATIVE = SYSTEMS / "MotorcycleEhsaNative.ssp"
#: the SSP file of each FMU variant (``harness.fmus.VARIANTS``)
SSP_OF = {"python": SSP, "native": SSP_NATIVE}
NAME = "MotorcycleEhsa"

#: instance name -> FMU, in Gauss-Seidel order (absorber first)
COMPONENTS = (("absorber", "SpEhsa"), ("bike", "Motorcycle4Dof"), ("road", "RoadProfile"))

#: (start element, start connector, end element, end connector)
CONNECTIONS = (
    ("bike", "x_shock", "absorber", "x"),
    ("bike", "v_shock", "absorber", "v"),
    ("absorber", "F", "bike", "F_shock"),
    ("road", "z_front", "bike", "z_road_front"),
    ("road", "z_rear", "bike", "z_road_rear"),
    ("road", "dz_front", "bike", "dz_road_front"),
    ("road", "dz_rear", "bike", "dz_road_rear"),
)

STEP = 1e-3          # s, the default communication step (tests/test_system.py: 2 % against h/4)
START, STOP = 0.0, 60.0   # s, the default experiment: one Table I run per seed (docs/system.md)
#: the harness's master scheme. Jacobi with the absorber's extrapolated force
#: (output_mode 2, as in the SSP) is about 5x closer to the h -> 0 limit at 1 ms than
#: Gauss-Seidel with output_mode 1 (measured: mean power 0.1 % vs 0.6 % from h/4, see
#: docs/system.md), and it is what libcosim does with the same file.
SCHEME = "jacobi"
RAMP = 15.0          # m, fade-in of the random road from flat (RoadProfile `ramp`)
HEADLINE = {"mode": 0, "road_class": 2, "speed": 60.0, "seed": 1}   # paper V: class B, 60 km/h

_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}


def _model_description(model):
    from fmpy import read_model_description
    return read_model_description(str(fmus.path(model)))


def _variables(model):
    return {v.name: v for v in _model_description(model).modelVariables}


def default_parameters():
    """Parameter values of each component, derived from the FMUs themselves.

    The road's wheelbase is the motorcycle's; the absorber starts at the motorcycle's
    ``x_shock`` after initialisation (the road is flat at t = 0 thanks to the ramp)."""
    bike_vars = _variables("Motorcycle4Dof")
    wheelbase = float(bike_vars["wheelbase"].start)
    bike = Slave(fmus.path(fmus.MOTORCYCLE), "bike_statics")
    try:
        x0 = bike.get("x_shock")
    finally:
        bike.free()
    road = dict(HEADLINE, wheelbase=wheelbase, ramp=RAMP)
    return {
        "absorber": {"output_mode": 2, "x": x0, "v": 0.0},
        "bike": {"rear_damper": 0},
        "road": road,
    }


def _value_xml(var, value):
    if var.type == "Integer":
        return f'<ssv:Integer value="{int(value)}"/>'
    if var.type == "Boolean":
        return f'<ssv:Boolean value="{"true" if value else "false"}"/>'
    return f'<ssv:Real value="{float(value)!r}"/>'


def ssd_text(sources=None, params=None, step=STEP):
    """The SystemStructure.ssd text. ``sources`` maps instance name -> FMU URI (default
    ``resources/<Model>.fmu``); ``params`` per-instance values (default
    ``default_parameters()``)."""
    params = default_parameters() if params is None else params
    sources = sources or {n: f"resources/{m}.fmu" for n, m in COMPONENTS}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription xmlns:ssd="{_NS["ssd"]}" xmlns:ssc="{_NS["ssc"]}" '
             f'xmlns:ssv="{_NS["ssv"]}" xmlns:osp="{_NS["osp"]}" version="1.0" name="{NAME}">',
             f'  <ssd:System name="{NAME}" description='
             + quoteattr("SP-EHSA rear shock absorber on a flat 4-DOF motorcycle over a road "
                         "(paper Section V); generated by harness/system.py") + '>',
             '    <ssd:Elements>']
    for inst, model in COMPONENTS:
        variables = _variables(model)
        lines.append(f'      <ssd:Component name="{inst}" type="application/x-fmu-sharedlibrary" '
                     f'source={quoteattr(sources[inst])}>')
        lines.append('        <ssd:Connectors>')
        used = [(c[1], "output") for c in CONNECTIONS if c[0] == inst]
        used += [(c[3], "input") for c in CONNECTIONS if c[2] == inst]
        for name, kind in used:
            var = variables[name]
            assert var.causality == kind, (inst, name, var.causality)
            lines.append(f'          <ssd:Connector name="{name}" kind="{kind}"><ssc:Real/></ssd:Connector>')
        lines.append('        </ssd:Connectors>')
        values = params.get(inst) or {}
        if values:
            lines += ['        <ssd:ParameterBindings>',
                      '          <ssd:ParameterBinding>',
                      '            <ssd:ParameterValues>',
                      f'              <ssv:ParameterSet version="1.0" name="{inst}">',
                      '                <ssv:Parameters>']
            for name, value in values.items():
                if name not in variables:
                    raise KeyError(f"{model} has no variable {name!r}")
                lines.append(f'                  <ssv:Parameter name="{name}">'
                             f'{_value_xml(variables[name], value)}</ssv:Parameter>')
            lines += ['                </ssv:Parameters>',
                      '              </ssv:ParameterSet>',
                      '            </ssd:ParameterValues>',
                      '          </ssd:ParameterBinding>',
                      '        </ssd:ParameterBindings>']
        lines.append('      </ssd:Component>')
    lines += ['    </ssd:Elements>', '    <ssd:Connections>']
    for a, av, b, bv in CONNECTIONS:
        lines.append(f'      <ssd:Connection startElement="{a}" startConnector="{av}" '
                     f'endElement="{b}" endConnector="{bv}"/>')
    lines += ['    </ssd:Connections>', '  </ssd:System>',
              f'  <ssd:DefaultExperiment startTime="{START!r}" stopTime="{STOP!r}">',
              '    <ssd:Annotations>',
              '      <ssc:Annotation type="com.opensimulationplatform">',
              f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{step!r}"/></osp:Algorithm>',
              '      </ssc:Annotation>',
              '    </ssd:Annotations>',
              '  </ssd:DefaultExperiment>',
              '</ssd:SystemStructureDescription>', '']
    return "\n".join(lines)


def ssp_bytes(params=None, step=STEP):
    """The .ssp archive (deterministic: sorted entries, fixed timestamps; the FMUs
    inside are deflated already, so zlib's default level)."""
    entries = [("SystemStructure.ssd", ssd_text(params=params, step=step).encode())]
    entries += [(f"resources/{m}.fmu", fmus.path(m).read_bytes()) for _, m in COMPONENTS]
    return zip_bytes(entries, level=None)


def bare_ssd_text(params=None, step=STEP):
    """The same description with sources ../fmus/<Model>.fmu (next to systems/)."""
    return ssd_text(sources={n: f"../fmus/{m}.fmu" for n, m in COMPONENTS}, params=params, step=step)


def write(dest=SYSTEMS):
    """Write MotorcycleEhsa.ssp, MotorcycleEhsa.ssd and MotorcycleEhsaNative.ssp into
    ``dest``; returns the paths."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    params = default_parameters()
    ssp, ssd, native = dest / SSP.name, dest / SSD.name, dest / SSP_NATIVE.name
    with fmus.using("python"):
        ssp.write_bytes(ssp_bytes(params))
        ssd.write_text(bare_ssd_text(params))
    with fmus.using("native"):
        native.write_bytes(ssp_bytes(params))
    return ssp, ssd, native


def default_ssp():
    """The SSP file of the current FMU variant (``SSP_OF``)."""
    return SSP_OF[fmus.variant()]


# --- reading ------------------------------------------------------------------

_READ = {}


def read(ssp=None):
    """(components, connections, step) of an .ssp archive, parsed by FMPy's SSD reader
    (schema-validated): components a list of (name, FMU path in the extracted archive,
    {parameter: value}), connections a list of ("a.x", "b.y")."""
    from fmpy import extract
    from fmpy.ssp.ssd import read_ssd

    ssp = Path(ssp) if ssp is not None else default_ssp()
    if not ssp.is_file():
        raise UserError(f"no SSP file {ssp}: run `python -m harness.system` to generate it")
    key = (str(ssp.resolve()), ssp.stat().st_mtime_ns)
    if key in _READ:
        return _READ[key]
    ssd = read_ssd(str(ssp))
    root = extract(str(ssp), unzipdir=tempfile.mkdtemp(prefix="ssp_"))
    atexit.register(shutil.rmtree, root, ignore_errors=True)
    comps = []
    for c in ssd.system.elements:
        values = {}
        for b in c.parameterBindings:
            for pset in b.parameterValues:
                for p in pset.parameters:
                    values[p.name] = _parse(p.type, p.value)
        comps.append((c.name, Path(root) / c.source, values))
    conns = [(f"{c.startElement}.{c.startConnector}", f"{c.endElement}.{c.endConnector}")
             for c in ssd.system.connections]
    step = _step_of(ssp)
    _warn_if_stale(ssp, ssd)
    _READ[key] = (comps, conns, step)
    return _READ[key]


def _warn_if_stale(ssp, ssd):
    """One line on stderr when an FMU inside the archive differs from fmus/ (the run then
    uses the archive's FMUs, as any SSP host would). The native SSP is compared with the
    native FMUs."""
    import sys
    variant = next((v for v, p in SSP_OF.items() if p.name == ssp.name), "python")
    with zipfile.ZipFile(ssp) as zf, fmus.using(variant):
        for c in ssd.system.elements:
            model = Path(c.source).stem
            mine = fmus.path(model) if model in fmus.MODELS else FMUS / Path(c.source).name
            if mine.is_file() and zf.read(c.source) != mine.read_bytes():
                print(f"harness: warning: {c.source} in {ssp.name} differs from {mine.relative_to(ROOT)}: "
                      "run `python -m harness.system` to regenerate the SSP", file=sys.stderr)


def parameters(ssp=None):
    """{component: {parameter: value}} as the SSP file sets them."""
    return {name: dict(values) for name, _, values in read(ssp)[0]}


def _parse(kind, text):
    if kind == "Integer":
        return int(text)
    if kind == "Boolean":
        return text in ("true", "1")
    return float(text)


def _step_of(ssp):
    import xml.etree.ElementTree as ET
    with zipfile.ZipFile(ssp) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    el = root.find(".//{%s}FixedStepAlgorithm" % _NS["osp"])
    return float(el.get("baseStepSize")) if el is not None else STEP


def load(overrides=None, scheme=SCHEME, ssp=None):
    """A ``harness.cosim.System`` built from the SSP: components in the file's order,
    each with its parameter set updated by ``overrides[name]``; connections as in the
    file (``ssp`` default: ``default_ssp()``, the current FMU variant's). For ``scheme`` "gauss-seidel" the absorber's output_mode becomes 1 unless
    ``overrides`` sets it. The caller runs it (``sysm.run(t, h, scheme=scheme)``) and
    frees it (``with load(...) as sysm:``)."""
    overrides = {k: dict(v) for k, v in (overrides or {}).items()}
    comps, conns, _ = read(ssp)
    names = [c[0] for c in comps]
    unknown = set(overrides) - set(names)
    if unknown:
        raise KeyError(f"no component {sorted(unknown)[0]!r} in {ssp or default_ssp()}")
    if scheme == "gauss-seidel":
        overrides.setdefault("absorber", {}).setdefault("output_mode", 1)
    sysm = CoupledSystem(scheme)
    try:
        for name, path, values in comps:
            values = dict(values)
            values.update(overrides.get(name, {}))
            sysm.add(name, path, params=values)
        for a, b in conns:
            sysm.connect(a, b)
        _check_start(sysm)
    except Exception:
        sysm.free()
        raise
    return sysm


class CoupledSystem(System):
    """A ``System`` that remembers the scheme it was loaded for: ``run`` uses it (the
    absorber's output_mode depends on it, so another scheme is refused)."""

    def __init__(self, scheme):
        if scheme not in ("gauss-seidel", "jacobi"):
            raise ValueError(f"unknown scheme {scheme!r}")
        super().__init__()
        self.scheme = scheme

    def run(self, t_end, h, record=(), scheme=None, progress=None, **kw):
        if scheme is not None and scheme != self.scheme:
            raise ValueError(f"loaded for {self.scheme!r}, asked to run {scheme!r}")
        return super().run(t_end, h, record=record, scheme=self.scheme, progress=progress, **kw)


def _check_start(sysm):
    """The absorber must start where the motorcycle's shock is after initialisation."""
    x_bike = sysm.slaves["bike"].get("x_shock")
    x_abs = sysm.slaves["absorber"].get("x")
    if abs(x_bike - x_abs) > 1e-9:
        raise RuntimeError(f"absorber starts at x = {x_abs:.6g} m but the motorcycle's shock is at "
                           f"{x_bike:.6g} m after initialisation: regenerate the SSP "
                           "(python -m harness.system) or set absorber.x")


if __name__ == "__main__":
    for p in write():
        print(p)
