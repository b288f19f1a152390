"""Mutation testing: ``python -m mutation.run [--list] [--only NAME ...] [--jobs N]``.

For every mutation of ``mutation.catalogue`` (or those named with --only): copy the
project to a scratch directory, apply the mutation there, rebuild the FMUs
(``python -m harness build``), then run the test files of the mutation's package
with the staleness tests left out:

1. the physics tests (everything but the regression pins), fastest file first, stopping
   at the first failure (``-x``): a failure is a kill;
2. if none fails, the regression pins alone: a failure there is "pin-only" (the bug is
   seen only as a difference from data the model generated earlier, so a physics test
   is missing); no failure is "survived".

The files run in the catalogue's order (fastest first). At the end, every test that
killed a mutation runs on an unmutated copy (one pytest run): one that fails there too
killed nothing; it is left out (and listed) and its mutations run again.

mutmut and cosmic-ray generate their own operator mutations of Python expressions
and run the tests in the process they mutated; neither takes a hand-written
catalogue of physics bugs, and neither rebuilds the FMUs between mutation and test
(most tests here load fmus/*.fmu, a separate copy of the physics). Hence this small
runner.

Cost on 2 cores: a build is about 5 s; a killed mutation usually stops within the
first file or two (tens of seconds to a few minutes); a surviving one runs its
package's whole selection (several minutes, the sp_ehsa one most). ``--jobs 2`` runs
two mutations at a time.
"""

import argparse
import concurrent.futures
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from mutation import catalogue
from mutation.catalogue import CATALOGUE, PINS, STALE, TESTS, CatalogueError

ROOT = Path(__file__).resolve().parent.parent
_IGNORE = {".git", ".venv", "results", "__pycache__", "build", ".pytest_cache", "sp_ehsa.egg-info"}

KILLED, PIN_ONLY, SURVIVED, TIMEOUT, ERROR = "killed", "pin-only", "survived", "timeout", "error"


# ------------------------------------------------------------------ scratch copies
def project_files(root=ROOT):
    """Relative paths of the project's files: git's tracked and untracked-but-not-ignored
    files where git is available, else a walk that skips venvs, caches and results."""
    try:
        out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=root,
                             capture_output=True, check=True).stdout.decode()
        files = [f for f in out.split("\0") if f and (Path(root) / f).is_file()]
        if files:
            return files
    except (OSError, subprocess.CalledProcessError):
        pass
    files = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d not in _IGNORE]
        for f in filenames:
            files.append(str((Path(dirpath) / f).relative_to(root)))
    return files


def scratch_copy(dest, root=ROOT):
    """Copy the project into ``dest`` (created); returns dest."""
    dest = Path(dest)
    for rel in project_files(root):
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(Path(root) / rel, target)
    return dest


def _env(where):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(where)   # the scratch copy shadows the editable install
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.pop("PYTEST_ADDOPTS", None)
    return env


# ------------------------------------------------------------------ pytest
def _nodeid(case):
    """pytest node id of a JUnit <testcase> (tests.test_x[.Class] + name)."""
    parts = case.get("classname", "").split(".")
    i = next((k for k, p in enumerate(parts) if p.startswith("test_")), len(parts) - 1)
    path = "/".join(parts[:i + 1]) + ".py"
    return "::".join([path] + parts[i + 1:] + [case.get("name", "")])


def read_junit(path):
    """[(nodeid, seconds, failed)] of a JUnit XML report (missing file: [])."""
    try:
        tree = ET.parse(path)
    except (OSError, ET.ParseError):
        return []
    out = []
    for case in tree.iter("testcase"):
        failed = any(c.tag in ("failure", "error") for c in case)
        out.append((_nodeid(case), float(case.get("time") or 0.0), failed))
    return out


def pytest(where, args, timeout, tag):
    """Run pytest in ``where``; returns (exit code or None on timeout, junit rows, output tail)."""
    report = Path(where) / f".junit_{tag}.xml"
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-o", "addopts=",
           "--basetemp", str(Path(where) / f".pytest_tmp_{tag}"), f"--junitxml={report}"] + args
    try:
        r = subprocess.run(cmd, cwd=where, env=_env(where), capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, read_junit(report), ""
    tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-15:])
    return r.returncode, read_junit(report), tail


def build(where, timeout, models=None):
    """Rebuild the FMUs (only ``models`` if given; the build is reproducible, so the
    others are those committed) and systems/ of the scratch copy; returns an error
    text or None."""
    extra = [a for m in (models or ()) for a in ("--model", m)]
    try:
        r = subprocess.run([sys.executable, "-m", "harness", "build"] + extra, cwd=where, env=_env(where),
                           capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"build timed out after {timeout} s"
    if r.returncode != 0:
        return "build failed: " + ((r.stderr or r.stdout).strip().splitlines() or ["?"])[-1]
    return None


def _in(nodeid, files):
    return nodeid.split("::")[0] in files


def selection(package, failing=()):
    """(test files in the catalogue's order, fastest first; physics deselections; pins)
    for a package; ``failing``: tests known to fail without any mutation."""
    files = [f"tests/{f}" for f in TESTS[package] if (ROOT / "tests" / f).exists()]
    failing = sorted(failing)
    pins = [p for p in PINS if _in(p, files) and p not in failing]
    drop = [n for n in list(STALE) + list(PINS) + failing if _in(n, files)]
    return files, drop, pins


def _deselect(nodeids):
    return [a for n in nodeids for a in ("--deselect", n)]


# ------------------------------------------------------------------ control copy
def failing_unmutated(nodeids, timeout, rebuild=True):
    """The tests among ``nodeids`` that fail on an unmutated copy (built here unless
    ``rebuild`` is False): they killed nothing. One pytest run for all of them."""
    nodeids = sorted(set(nodeids))
    if not nodeids:
        return set()
    with tempfile.TemporaryDirectory(prefix="spehsa_mutate_control_") as tmp:
        where = scratch_copy(Path(tmp) / "p")
        err = build(where, timeout) if rebuild else None
        if err:
            raise RuntimeError(f"unmutated copy: {err}")
        code, rows, tail = pytest(where, nodeids, timeout, "control")
    if code is None or code not in (0, 1):
        raise RuntimeError(f"unmutated copy: pytest exit {code}: {tail}")
    return {n for n, _, f in rows if f}


# ------------------------------------------------------------------ one mutation
def run_one(m, timeout, failing=(), keep=False, tests=None, rebuild=True):
    """Apply, rebuild and test one mutation (``failing``: tests left out because they
    fail without any mutation; ``tests``: run these instead of the package's files;
    ``rebuild`` False: keep the unmutated FMUs, for tests of the Python physics only);
    returns a result dict."""
    t0 = time.perf_counter()
    res = {"name": m.name, "package": m.package, "path": m.path, "bug": m.bug, "killer": None, "detail": ""}
    tmp = tempfile.mkdtemp(prefix=f"spehsa_mutate_{m.name}_")
    try:
        where = scratch_copy(Path(tmp) / "p")
        m.apply(where)
        err = build(where, timeout, catalogue.MODELS[m.package]) if rebuild else None
        if err:
            res.update(result=ERROR, detail=err)
            return res
        files, drop, pins = selection(m.package, failing)
        if tests:
            files, pins = list(tests), []
        code, rows, tail = pytest(where, ["-x"] + files + _deselect(drop), timeout, "physics")
        failed = [n for n, _, f in rows if f]
        res["tests_run"] = len(rows)
        if code is None:
            res.update(result=TIMEOUT, detail=f"physics tests ran over {timeout} s",
                       killer=rows[-1][0] if rows else None)
        elif code == 1 and failed:
            res.update(result=KILLED, killer=failed[0])
        elif code == 0:
            pcode, prow, ptail = pytest(where, ["-x"] + pins, timeout, "pins") if pins else (5, [], "")
            pfailed = [n for n, _, f in prow if f]
            if pcode == 1 and pfailed:
                res.update(result=PIN_ONLY, killer=pfailed[0])
            elif pcode in (0, 5):
                res.update(result=SURVIVED)
            else:
                res.update(result=ERROR, detail=f"pins: pytest exit {pcode}: {ptail}")
        else:
            res.update(result=ERROR, detail=f"pytest exit {code}: {tail}")
        return res
    except CatalogueError as e:
        res.update(result=ERROR, detail=str(e))
        return res
    finally:
        res["seconds"] = round(time.perf_counter() - t0, 1)
        if keep:
            res["scratch"] = tmp
        else:
            shutil.rmtree(tmp, ignore_errors=True)


def run_all(muts, jobs, timeout, keep, log, rounds=3, tests=None, rebuild=True):
    """Every mutation, then the confirmation of their killers on an unmutated copy; a
    mutation whose killer fails unmutated runs again without it. Returns (results,
    tests failing without any mutation)."""
    results = {}
    failing = set()
    todo = list(muts)
    for _ in range(rounds):
        with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
            futs = {pool.submit(run_one, m, timeout, failing, keep, tests, rebuild): m for m in todo}
            for fut in concurrent.futures.as_completed(futs):
                r = results[futs[fut].name] = fut.result()
                log(f"[{len(results)}/{len(muts)}] {r['name']}: {r['result']}"
                    f"{' by ' + r['killer'] if r['killer'] else ''} ({r['seconds']:.0f} s)"
                    + (f"\n    {r['detail']}" if r["detail"] else ""))
        killers = {r["killer"] for r in results.values() if r["result"] in (KILLED, PIN_ONLY) and r["killer"]}
        log(f"confirming {len(killers - failing)} killing tests on an unmutated copy ...")
        bad = failing_unmutated(killers - failing, timeout, rebuild)
        if not bad:
            break
        log("failing without any mutation (left out, their mutations run again): " + ", ".join(sorted(bad)))
        failing |= bad
        todo = [m for m in muts if results[m.name]["killer"] in bad]
    return [results[m.name] for m in muts], failing


# ------------------------------------------------------------------ report
def table(results):
    """The results as a fixed-width text table and the score line."""
    w = max(len(r["name"]) for r in results)
    lines = [f"{'mutation':<{w}}  {'package':<8}  {'result':<8}  {'s':>5}  caught by"]
    for r in results:
        by = r["killer"] or r.get("detail", "")[:100]
        lines.append(f"{r['name']:<{w}}  {r['package']:<8}  {r['result']:<8}  {r['seconds']:>5.0f}  {by}")
    n = len(results)
    count = {k: sum(r["result"] == k for r in results) for k in (KILLED, PIN_ONLY, SURVIVED, TIMEOUT, ERROR)}
    lines.append(f"score: {count[KILLED]}/{n} killed by a physics test"
                 f" ({count[PIN_ONLY]} pin-only, {count[SURVIVED]} survived, {count[TIMEOUT]} timed out,"
                 f" {count[ERROR]} errors)")
    return "\n".join(lines)


def make_parser():
    """The command line."""
    ap = argparse.ArgumentParser(prog="python -m mutation.run", description=__doc__.splitlines()[0])
    ap.add_argument("--list", action="store_true", help="list the catalogue and exit")
    ap.add_argument("--check", action="store_true",
                    help="only check that every snippet occurs exactly once in its file")
    ap.add_argument("--only", action="append", metavar="NAME",
                    help="run the mutations whose name contains NAME (repeatable)")
    ap.add_argument("--jobs", type=int, default=1, help="mutations run at a time (default 1)")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per build or pytest phase")
    ap.add_argument("--tests", nargs="+", metavar="NODEID",
                    help="run these tests instead of the package's files (does a new test kill it?)")
    ap.add_argument("--no-build", action="store_true",
                    help="do not rebuild the FMUs (for --tests that use the Python physics only)")
    ap.add_argument("--json", type=Path, help="also write the results to this JSON file")
    ap.add_argument("--keep", action="store_true", help="keep the scratch copies (their paths are in --json)")
    return ap


def main(argv=None):
    """Entry point; exit 0 when every selected mutation is killed by a physics test."""
    args = make_parser().parse_args(argv)
    problems = catalogue.check(ROOT)
    if problems:
        for p in problems:
            print(f"error: {p}", file=sys.stderr)
        return 2
    try:
        muts = catalogue.by_name(args.only)
    except CatalogueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.list:
        for m in muts:
            print(f"{m.name:<44} {m.package:<8} {m.path}\n    {m.bug}")
        return 0
    if args.check:
        print(f"{len(CATALOGUE)} mutations, every snippet occurs exactly once in its file")
        return 0
    if args.jobs < 1:
        print("error: --jobs must be >= 1", file=sys.stderr)
        return 2

    def log(msg):
        print(msg, flush=True)

    try:
        results, failing = run_all(muts, args.jobs, args.timeout, args.keep, log, tests=args.tests,
                                   rebuild=not args.no_build)
    except RuntimeError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print()
    if failing:
        print("tests that fail without any mutation (left out): " + ", ".join(sorted(failing)))
    print(table(results))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=1))
    return 0 if all(r["result"] == KILLED for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
