"""Command line: ``python -m harness {build, reproduce, <scenario>} ...``."""

import argparse
import os
import sys
import time
from pathlib import Path

from harness import fmus, options, report, scenarios, sweep
from harness.errors import UserError
from harness.fmi_host import FmiError

DEFAULT_OUT = Path("results")


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage mistake reported in one line (``--help`` shows the usage)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _common(p):
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results directory (default: results)")
    p.add_argument("--quick", action="store_true", help="reduced lengths, for a fast check")
    p.add_argument("--jobs", type=options.COUNT, default=None, help="parallel processes (default: all cores)")
    p.add_argument("--resume", action="store_true",
                   help="take the runs already finished with the same inputs from OUT/cache/<scenario>/")
    p.add_argument("--native", action="store_true",
                   help="run SpEhsa and BatteryCircuit as the native (C, FMI 2.0) FMUs of fmus/native/fmi2/ "
                        "and the coupled system as systems/MotorcycleEhsaNative.ssp (default: the Python FMUs)")


def _results_dir(path):
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"--out {path}: cannot create the results directory ({e.strerror})") from None
    return path


def make_parser():
    """The argparse parser with one sub-command per scenario."""
    parser = _Parser(prog="harness", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build the FMUs into fmus/")
    b.add_argument("--model", action="append", help="build only this model (repeatable)")
    b.add_argument("--dest", type=Path, default=None, help="output directory (default: fmus/)")
    sub.add_parser("docs", help="regenerate every FMU's variable and parameter tables (README, docs/)")
    r = sub.add_parser("reproduce", help="run every scenario and write results/report.md")
    _common(r)
    for name in scenarios.ORDER:
        mod = scenarios.load(name)
        title = mod.TITLE.replace("%", "%%")  # argparse formats help with %
        p = sub.add_parser(name, help=title, description=title)
        _common(p)
        mod.add_arguments(p)
    return parser


def cache_dir(out, name):
    """Where scenario ``name`` keeps its finished runs (``harness.sweep.Store``)."""
    return Path(out) / "cache" / name


def _run_one(name, args):
    """Run one scenario in a sweep session (finished runs cached, ``--resume``); returns
    (section, [failed-run lines])."""
    mod = scenarios.load(name)
    _results_dir(args.out)
    fmus.set_variant("native" if args.native else "python")
    t0 = time.perf_counter()
    with sweep.session(cache_dir(args.out, name), resume=args.resume) as ses:
        sec = mod.run(args, args.out)
    sec.wall_time = time.perf_counter() - t0
    lines = [f"{name}: run {f.line()}" for _, f in ses.failures]
    if lines:
        sec.note(f"{len(lines)} run(s) failed; every other result is above. Failed: " + "; ".join(
            f.line() for _, f in ses.failures) + ". Run the command again with --resume to retry only them.")
    report.print_section(sec)
    report.write_rows_csv(sec, args.out / f"{name}_summary.csv")
    return sec, lines


def _report_failures(lines):
    """One line per failed run on stderr; the exit code (1 if any)."""
    for line in lines:
        print(f"harness: error: {line}", file=sys.stderr)
    return 1 if lines else 0


def main(argv=None):
    """Entry point; returns the exit code."""
    parser = make_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "build":
            from harness.build import MODELS, build_all
            models = args.model or list(MODELS)
            unknown = [m for m in models if m not in MODELS]
            if unknown:
                raise UserError(f"unknown model {unknown[0]!r}; known: {', '.join(MODELS)}")
            kw = {"models": models}
            if args.dest:
                kw["dest_dir"] = args.dest
            for path in build_all(**kw):
                print(path)
            from harness import native_build  # the C FMUs of the same models (docs/native.md)
            for path in native_build.build_all(args.dest / "native" if args.dest else native_build.OUT,
                                               [m for m in models if m in native_build.MODELS]):
                print(path)
            if not args.dest:  # the system file embeds the FMUs: keep it in step
                from harness import system
                for path in system.write():
                    print(path)
            return 0
        if args.command == "docs":
            from harness.docs import ROOT, update_all
            changed = update_all()
            print("updated: " + ", ".join(str(p.relative_to(ROOT)) for p in changed) if changed
                  else "docs tables already up to date")
            return 0
        if args.command == "reproduce":
            t0 = time.perf_counter()
            sections, failures = [], []
            for name in scenarios.ORDER:
                sub = make_parser().parse_args([name] + (["--quick"] if args.quick else [])
                                               + ["--out", str(args.out)]
                                               + (["--jobs", str(args.jobs)] if args.jobs else [])
                                               + (["--resume"] if args.resume else [])
                                               + (["--native"] if args.native else []))
                sec, lines = _run_one(name, sub)
                sections.append(sec)
                failures += lines
            path = report.write_report(sections, args.out, time.perf_counter() - t0, args.quick,
                                       scenarios.WITHOUT_RESULTS)
            print(f"\nreport: {path}  ({time.perf_counter() - t0:.1f} s)")
            return _report_failures(failures)
        sec, lines = _run_one(args.command, args)
        (args.out / f"{args.command}.md").write_text(report.section_markdown(sec, args.out))
        print(f"\nwritten: {args.out / (args.command + '.md')}")
        return _report_failures(lines)
    except UserError as e:
        print(f"harness: error: {e}", file=sys.stderr)
        return 2
    except FmiError as e:
        # mostly an FMU refusing a value the user chose (its message names the variable
        # and the value); HARNESS_DEBUG=1 shows the traceback of anything else
        if os.environ.get("HARNESS_DEBUG"):
            raise
        print("harness: error: " + " ".join(str(e).split()), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("harness: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
