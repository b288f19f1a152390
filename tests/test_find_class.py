"""The slave module's dictionary keeps a reference count that covers its references.

pythonfmu 0.7.0's ``findClass`` releases the module's dictionary once per
fmi2Instantiate without owning a reference (fmu_src/fmi/find_class.py). Measured here
in FMPy, for each of three instances: the references to the dictionary that the
garbage collector can see (from the module, the functions whose globals it is, ...)
minus its reference count, against the same measure of a module made here with a
function and a class (whose count is right: the measure's own offset). Equal means
no release is unowned; with the stock slaves the dictionary was 1, 2, 3 below.
"""

import subprocess
import sys
import textwrap

from harness.build import FMUS

CHILD = textwrap.dedent("""
    import gc, sys, types
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    def unowned(obj):
        # references seen from tracked objects minus the count (offset: this call's)
        gc.collect()
        seen = 0
        for r in gc.get_referrers(obj):
            seen += [x is obj for x in gc.get_referents(r)].count(True)
        return seen - sys.getrefcount(obj)

    control = types.ModuleType("control")
    exec("def f():\\n    pass\\nclass C:\\n    def g(self):\\n        pass\\n", control.__dict__)
    sys.modules["control"] = control
    d = extract(FMU, unzipdir=UNZIP)
    md = read_model_description(d)
    name = md.coSimulation.modelIdentifier
    kept = []
    for k in range(3):
        f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=name, instanceName=f"i{k}")
        f.instantiate()
        kept.append(f)
        print("unowned", unowned(sys.modules[name].__dict__) - unowned(sys.modules["control"].__dict__))
    for f in kept:
        f.freeInstance()
    gc.collect()
    print("freed")
""")


def test_find_class_release_is_balanced(tmp_path):
    for fmu in ("SpEhsa", "BatteryCircuit", "RoadProfile", "Motorcycle4Dof"):
        code = f"FMU = {str(FMUS / (fmu + '.fmu'))!r}\nUNZIP = {str(tmp_path / fmu)!r}\n" + CHILD
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr[-3000:]
        assert r.stdout.split("\n") == ["unowned 0"] * 3 + ["freed", ""], (fmu, r.stdout)
