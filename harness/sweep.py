"""Run many independent co-simulations (Table I cells x seeds) in parallel, survive the
ones that fail, and keep every finished run on disk.

``run(fn, tasks, jobs=None, scheduler=None)`` calls the top-level function ``fn`` on
every task (a dict, or any picklable value) and returns the results in task order:

- locally, in ``jobs`` worker processes (default: all cores; ``jobs=1`` runs in this
  process). The workers are started with the "spawn" method: every worker is a fresh
  interpreter that loads the FMUs itself (pythonfmu FMUs share one Python interpreter
  per process, so a worker runs one task, one set of instances, at a time);
- on a Dask distributed cluster when ``scheduler`` is given (an address such as
  ``tcp://10.0.0.5:8786``, or a ``distributed.Client`` / ``LocalCluster``). The workers
  need this project installed in the same version (``pip install -e .``); each task
  builds and frees its own instances in the worker process.

A task's result depends only on the task (the FMUs are deterministic), so the same
tasks give the same numbers locally, in one process, or on a cluster
(``tests/test_sweep.py``). Progress goes to stderr as a one-line bar (``\\r`` updates on
a terminal, a line every 10 % otherwise).

**Failures.** A task that raises, or whose worker dies (a crash inside an FMU, a
``kill -9``, the kernel's OOM killer), is run once more in a fresh worker: the dead
worker is detected through its process sentinel and replaced, and only its task is run
again; every other result is kept. A worker that saw its task raise is replaced too
(after an exception inside a pythonfmu FMU its interpreter may be damaged, see
docs/system.md). A task that fails twice comes back as a ``Failure`` in its place in
the results (its ``name``, from the task's inputs, and its ``reason``, one line); the
scenario marks it in its table and ``harness.cli`` prints one line per failed run and
exits 1. A ``UserError`` raised by a task (a mistake in what the user asked for, the same
for every run) is not retried: it ends the sweep and reaches the CLI as before. With ``jobs=1`` the task runs in this process: an exception is retried once
here; a crash ends the process (the runs finished before it are on disk, see below).
On Dask, ``client.map(..., retries=1)`` retries an exception once (on any worker) and
the scheduler reschedules the task of a dead worker (``allowed-failures``, default 3)
before it gives up with ``KilledWorker``; both come back as a ``Failure``.

**Resuming.** Inside ``with session(directory, resume=...)`` (the CLI opens one per
scenario, ``<out>/cache/<scenario>/``), each finished run is written to
``directory/<key>.pkl`` as it completes (failed runs are not), and with ``resume=True``
a task whose key is on disk is not run: its stored result is used, bit for bit (without
it, the runs stored there are removed first). The
key is a SHA-256 over the function's name, the task (every value, floats exactly) and
the content of everything the result depends on besides the task (``Store.depends``:
the FMUs in ``fmus/`` and ``fmus/native/``, the SSPs in ``systems/``, and the Python sources
of ``harness/`` and ``fmu_src/``; and the versions of Python, numpy, scipy, FMPy and
pythonfmu) and the FMU variant of the run (``harness.fmus.variant()``, which every worker
is given with its task), so a rebuilt FMU, an edited harness, an upgraded package or a
switch to the native FMUs never reuses a stale result.

``sem(values)`` is the standard error of the mean used to size the runs.
"""

import contextlib
import hashlib
import math
import os
import pickle
import signal
import sys
import time
import traceback
from collections import deque
from pathlib import Path

from harness import fmus
from harness.errors import UserError

#: attempts per task: the first, and one retry in a fresh worker
ATTEMPTS = 2


def sem(values):
    """Standard error of the mean of independent samples: s / sqrt(n), s the sample
    standard deviation (n - 1 in the denominator). NaN for fewer than two samples."""
    n = len(values)
    if n < 2:
        return math.nan
    m = sum(values) / n
    var = sum((v - m) ** 2 for v in values) / (n - 1)
    return math.sqrt(var / n)


def relative_sem(values):
    """sem / |mean| (NaN for a zero mean or fewer than two samples)."""
    n = len(values)
    m = sum(values) / n if n else math.nan
    return sem(values) / abs(m) if n >= 2 and m != 0 else math.nan


class Progress:
    """A progress bar on a stream (stderr by default)."""

    def __init__(self, total, label="runs", stream=None, width=30):
        self.total, self.label, self.width = total, label, width
        self.stream = stream if stream is not None else sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.done = 0
        self.t0 = time.perf_counter()
        self._last_decile = -1
        self._draw()

    def _line(self):
        frac = self.done / self.total if self.total else 1.0
        fill = int(round(frac * self.width))
        el = time.perf_counter() - self.t0
        eta = el / self.done * (self.total - self.done) if self.done else math.nan
        eta_txt = "--:--" if math.isnan(eta) else f"{int(eta) // 60:02d}:{int(eta) % 60:02d}"
        return (f"[{'#' * fill}{'.' * (self.width - fill)}] {self.done}/{self.total} {self.label}"
                f"  {int(el) // 60:02d}:{int(el) % 60:02d} elapsed, ETA {eta_txt}")

    def _draw(self):
        if self.tty:
            self.stream.write("\r" + self._line())
            self.stream.flush()
        else:
            decile = int(10 * self.done / self.total) if self.total else 10
            if decile != self._last_decile:
                self._last_decile = decile
                self.stream.write(self._line() + "\n")
                self.stream.flush()

    def update(self, n=1):
        self.done += n
        self._draw()

    def close(self):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def default_jobs():
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


# --- failures ---------------------------------------------------------------------

def describe(task):
    """A task's name for a message: its scalar inputs as ``key=value`` (a dict), else its
    repr, shortened."""
    if isinstance(task, dict):
        parts = []
        for k, v in task.items():
            if isinstance(v, bool) or v is None or isinstance(v, (int, str)):
                parts.append(f"{k}={v}")
            elif isinstance(v, float):
                parts.append(f"{k}={v:g}")
        return " ".join(parts) or repr(task)[:120]
    text = repr(task)
    return text if len(text) <= 120 else text[:117] + "..."


def _one_line(text, limit=300):
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def exception_reason(exc):
    """``Type: message`` of an exception, on one line."""
    msg = _one_line(exc)
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def death_reason(exitcode):
    """Why a worker process ended, from its exit code (negative: the signal)."""
    if exitcode is None:
        return "worker stopped answering"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"worker process died ({name})"
    return f"worker process exited with code {exitcode}"


class Failure:
    """A task that failed on every attempt, in its place in ``run``'s results.

    ``task``: its inputs; ``name``: them as text (``describe``); ``reason``: why the last
    attempt failed, one line; ``attempts``: how many were made; ``first``: the first
    attempt's reason when it differs."""

    def __init__(self, task, reason, attempts, first=None, name=None):
        self.task = task
        self.reason = reason
        self.attempts = attempts
        self.first = first if first != reason else None
        self.name = name if name is not None else describe(task)

    def line(self):
        """``<name> failed (<n> attempts): <reason>`` on one line."""
        text = f"{self.name} failed ({self.attempts} attempt{'s' if self.attempts != 1 else ''}): {self.reason}"
        return text + (f"; first attempt: {self.first}" if self.first else "")

    def __repr__(self):
        return f"Failure({self.line()!r})"


def failed(result):
    """True for a ``Failure`` in a result list."""
    return isinstance(result, Failure)


def value(result, key):
    """``result[key]``, NaN for a failed run (for sums, ratios and plots that show a gap)."""
    return math.nan if isinstance(result, Failure) else result[key]


# --- the store of finished runs ---------------------------------------------------------

def _root():
    return Path(__file__).resolve().parent.parent


def default_depends():
    """What a run's result depends on besides its task: the FMUs (Python and native), the SSPs, and the
    Python sources of the harness and of the physics (``fmu_src``, which the harness
    also imports)."""
    root = _root()
    files = sorted((root / "fmus").rglob("*.fmu")) + sorted((root / "systems").glob("*.ssp"))
    for pkg in ("harness", "fmu_src"):
        files += sorted((root / pkg).rglob("*.py"))
    return files


def _environment():
    """Python's version and those of the numerical packages a run uses."""
    from importlib import metadata
    parts = [sys.version]
    for pkg in ("numpy", "scipy", "fmpy", "pythonfmu"):
        try:
            parts.append(f"{pkg} {metadata.version(pkg)}")
        except metadata.PackageNotFoundError:
            parts.append(f"{pkg} -")
    return "\n".join(parts)


def _canonical(obj):
    """A deterministic text of a task: dict keys sorted, floats exact (hex), types
    tagged (1, 1.0 and True differ). Refuses what it cannot name exactly."""
    if obj is None or isinstance(obj, bool):
        return repr(obj)
    if isinstance(obj, int):
        return f"i{obj}"
    if isinstance(obj, float):
        return f"f{obj.hex()}"
    if isinstance(obj, str):
        return "s" + repr(obj)
    if isinstance(obj, (list, tuple)):
        return ("L[" if isinstance(obj, list) else "T[") + ",".join(_canonical(v) for v in obj) + "]"
    if isinstance(obj, dict):
        items = sorted((_canonical(k), _canonical(v)) for k, v in obj.items())
        return "D{" + ",".join(f"{k}:{v}" for k, v in items) + "}"
    item = getattr(obj, "item", None)       # numpy scalars
    if callable(item) and getattr(obj, "shape", None) == ():
        return _canonical(item())
    raise TypeError(f"cannot key a task holding a {type(obj).__name__}: {obj!r}")


class Store:
    """Finished runs on disk, one pickle per run under ``directory``, keyed by
    ``key(fn, task)`` (see the module docstring). ``depends``: the files whose content
    enters every key (default ``default_depends()``)."""

    def __init__(self, directory, depends=None):
        self.directory = Path(directory)
        self.depends = list(depends) if depends is not None else default_depends()
        self._digest = None
        self._warned = False

    def digest(self):
        """SHA-256 over the names and contents of ``depends`` and the versions of Python
        and of the packages the numbers go through (computed once)."""
        if self._digest is None:
            h = hashlib.sha256(_environment().encode())
            root = _root()
            for p in self.depends:
                p = Path(p)
                try:
                    name = p.resolve().relative_to(root).as_posix()
                except ValueError:
                    name = p.name
                h.update(name.encode() + b"\0")
                h.update(hashlib.sha256(p.read_bytes()).digest() if p.is_file() else b"missing")
            self._digest = h.hexdigest()
        return self._digest

    def key(self, fn, task):
        """The run's key: its function, its task, the FMU variant and ``digest()``."""
        text = (f"{fn.__module__}.{fn.__qualname__}\n{_canonical(task)}\n"
                f"fmus={fmus.variant()}\n{self.digest()}")
        return hashlib.sha256(text.encode()).hexdigest()

    def path(self, key):
        return self.directory / f"{key}.pkl"

    def load(self, key):
        """(True, result) for a run on disk, (False, None) otherwise (an unreadable file
        counts as absent: the run is done again)."""
        try:
            with open(self.path(key), "rb") as fh:
                rec = pickle.load(fh)
            return True, rec["result"]
        except (OSError, EOFError, pickle.UnpicklingError, KeyError, TypeError, AttributeError, ValueError):
            return False, None

    def clear(self):
        """Remove the stored runs (a sweep without --resume starts from nothing)."""
        for p in list(self.directory.glob("*.pkl")) + list(self.directory.glob(".*.tmp")):
            with contextlib.suppress(OSError):
                p.unlink()

    def save(self, key, fn, task, result):
        """Write the run atomically (a crash mid-write leaves no half file). A write that
        fails is warned about once and the sweep goes on (the result is still used)."""
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            tmp = self.directory / f".{key}.{os.getpid()}.tmp"
            with open(tmp, "wb") as fh:
                pickle.dump({"fn": f"{fn.__module__}.{fn.__qualname__}", "task": task, "result": result},
                            fh, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, self.path(key))
        except OSError as e:
            if not self._warned:
                self._warned = True
                print(f"harness: warning: cannot write finished runs to {self.directory} ({e.strerror}); "
                      "--resume will not find them", file=sys.stderr)


class Session:
    """What ``run`` does around the runs while it is active (``session()``): the store
    (or None), whether to resume from it, and the runs' bookkeeping: ``failures``
    (label, Failure) for the CLI, ``executed`` and ``reused`` counts."""

    def __init__(self, directory=None, resume=False, depends=None):
        self.store = Store(directory, depends) if directory is not None else None
        self.resume = bool(resume)
        self.failures = []
        self.executed = 0
        self.reused = 0


_SESSION = None


@contextlib.contextmanager
def session(directory=None, resume=False, depends=None):
    """Make every ``run`` inside the block write its finished runs to ``directory`` and,
    with ``resume``, take the runs already there (without it, the runs stored there are
    removed first). Yields the ``Session``."""
    global _SESSION
    ses = Session(directory, resume, depends)
    if ses.store is not None and not ses.resume:
        ses.store.clear()
    prev, _SESSION = _SESSION, ses
    try:
        yield ses
    finally:
        _SESSION = prev


# --- running ------------------------------------------------------------------------

def run(fn, tasks, jobs=None, scheduler=None, progress=True, label="runs", name=None):
    """``[fn(t) for t in tasks]``, in parallel, a ``Failure`` in place of a task that
    failed twice; see the module docstring. ``name(task)`` names a task in messages
    (default ``describe``)."""
    tasks = list(tasks)
    if scheduler is None:
        jobs = default_jobs() if jobs is None else int(jobs)
        if jobs < 1:
            raise UserError(f"--jobs {jobs} must be >= 1")
    ses = _SESSION if _SESSION is not None else Session()
    name = name or describe
    out = [None] * len(tasks)
    keys = [None] * len(tasks)
    todo = list(range(len(tasks)))
    if ses.store is not None:
        keys = [ses.store.key(fn, t) for t in tasks]
        if ses.resume:
            todo = []
            for i, k in enumerate(keys):
                hit, res = ses.store.load(k)
                if hit:
                    out[i] = res
                else:
                    todo.append(i)
            reused = len(tasks) - len(todo)
            ses.reused += reused
            if reused and progress:
                print(f"{label}: {reused} of {len(tasks)} finished runs taken from {ses.store.directory} (--resume)",
                      file=sys.stderr)
    if not todo:
        return out
    call = fmus.InVariant(fn, fmus.variant())   # the workers run in this process's variant

    bar = Progress(len(todo), label) if progress else None

    def finished(i, result):
        out[i] = result
        ses.executed += 1
        if isinstance(result, Failure):
            result.name = name(tasks[i])
            ses.failures.append((label, result))
        elif ses.store is not None:
            ses.store.save(keys[i], fn, tasks[i], result)
        if bar:
            bar.update()

    try:
        if scheduler is not None:
            _run_dask(call, tasks, todo, scheduler, finished)
        elif jobs == 1:
            _run_here(call, tasks, todo, finished)
        else:
            _run_local(call, tasks, todo, min(jobs, len(todo)), finished)
    finally:
        if bar:
            bar.close()
    return out


def _debug():
    return bool(os.environ.get("HARNESS_DEBUG"))


def _run_here(fn, tasks, todo, finished):
    """In this process: an exception is retried once (a crash ends the process)."""
    for i in todo:
        first = None
        for attempt in range(1, ATTEMPTS + 1):
            try:
                result = fn(tasks[i])
                break
            except UserError:
                raise
            except Exception as e:      # KeyboardInterrupt and SystemExit go through
                if _debug():
                    traceback.print_exc()
                reason = exception_reason(e)
                first = first or reason
                result = Failure(tasks[i], reason, attempt, first)
        finished(i, result)


def _serve(conn):
    """A worker's loop: receive (fn, task), send ("ok", result) or ("error", reason);
    None or a closed pipe ends it. Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        fn, task = msg
        try:
            reply = ("ok", fn(task))
        except UserError as e:
            reply = ("user", str(e))
        except BaseException as e:
            if _debug():
                traceback.print_exc()
            reply = ("error", exception_reason(e))
        try:
            conn.send(reply)
        except OSError:                 # the parent is gone
            return
        except Exception as e:          # an unpicklable result: pickling fails before writing
            conn.send(("error", f"the result cannot be sent back: {exception_reason(e)}"))


class _Worker:
    """One spawned worker process and its pipe; ``job`` is the (task index, attempt) it
    runs, ``used`` how many tasks it was given."""

    def __init__(self, ctx):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child,), daemon=True, name="sweep-worker")
        self.proc.start()
        child.close()
        self.job = None
        self.used = 0

    def give(self, fn, task, job):
        self.conn.send((fn, task))
        self.job = job
        self.used += 1

    def kill(self):
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        self.conn.close()

    def stop(self, timeout=5.0):
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.proc.join(timeout)
        self.kill()


def _run_local(fn, tasks, todo, jobs, finished):
    """A pool of ``jobs`` spawned workers, one task each at a time. A worker whose task
    raised or that died is replaced by a fresh one, and that task alone is given to a
    fresh worker once more (a retry is given only to a worker that has run nothing)."""
    import multiprocessing as mp
    from multiprocessing.connection import wait

    ctx = mp.get_context("spawn")
    pending = deque((i, 1) for i in todo)
    first = {}
    workers = [_Worker(ctx) for _ in range(jobs)]
    try:
        while pending or any(w.job for w in workers):
            for n, w in enumerate(workers):
                if w.job is not None or not pending:
                    continue
                pick = next((j for j in pending if j[1] == 1 or w.used == 0), None)
                if pick is None:
                    continue
                pending.remove(pick)
                try:
                    w.give(fn, tasks[pick[0]], pick)
                except (OSError, ValueError):   # died while idle: the task never started
                    pending.appendleft(pick)
                    w.kill()
                    workers[n] = _Worker(ctx)
            busy = [w for w in workers if w.job is not None]
            if not busy:
                # a worker replaced while idle takes its task on the next pass; otherwise
                # only retries are left and no fresh worker is idle (every retry comes with
                # its replacement, so this should not happen): make one rather than spin
                if not any(w.used == 0 for w in workers):
                    workers[0].kill()
                    workers[0] = _Worker(ctx)
                continue
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy]))
            for w in busy:
                if w.conn not in ready and w.proc.sentinel not in ready:
                    continue
                msg = None
                try:
                    if w.conn.poll():
                        msg = w.conn.recv()
                except (EOFError, OSError):
                    msg = None
                i, attempt = w.job
                w.job = None
                if msg is not None and msg[0] == "ok":
                    finished(i, msg[1])
                    continue
                if msg is not None and msg[0] == "user":
                    raise UserError(msg[1])
                if msg is None:
                    w.proc.join(5.0)
                    reason = death_reason(w.proc.exitcode)
                else:
                    reason = msg[1]
                w.kill()
                if attempt < ATTEMPTS:
                    first[i] = reason
                    pending.appendleft((i, attempt + 1))
                else:
                    finished(i, Failure(tasks[i], reason, attempt, first.get(i)))
                k = workers.index(w)
                if pending:
                    workers[k] = _Worker(ctx)
                else:
                    del workers[k]
    except BaseException:
        for w in workers:
            w.kill()
        raise
    for w in workers:
        w.stop()


def _run_dask(fn, tasks, todo, scheduler, finished):
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError:  # pragma: no cover - depends on the environment
        raise UserError("--scheduler needs the 'distributed' package (pip install distributed)") from None
    own = False
    if isinstance(scheduler, Client):
        client = scheduler
    else:
        try:
            client = Client(scheduler, timeout=30)
            own = True
        except OSError as e:
            raise UserError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    try:
        futures = client.map(fn, [tasks[i] for i in todo], pure=False, retries=ATTEMPTS - 1)
        index = {f.key: i for i, f in zip(todo, futures)}
        for f in dask_completed(futures):
            i = index[f.key]
            if f.status == "finished":
                finished(i, f.result())
            else:
                try:
                    exc = f.exception()
                except BaseException as e:      # cancelled
                    exc = e
                if isinstance(exc, UserError):
                    raise UserError(str(exc))
                reason = exception_reason(exc)
                if type(exc).__name__ == "KilledWorker":
                    reason = "worker process died on every attempt (Dask KilledWorker)"
                finished(i, Failure(tasks[i], reason, ATTEMPTS))
    finally:
        if own:
            client.close()
