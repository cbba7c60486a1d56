"""`igcbsph verify`: every verification case run, compared with its reference, and reported.

A case is a function of a Context (cases.py): it runs one or more packaged examples through
ctx.simulate, measures, and records checks (a value against the bound of the level it ran at,
quick or full), figures and convergence studies (core.py). run() runs the chosen cases, one
line each, and report.write() turns their outcomes into REPORT.md.
"""

import json
import multiprocessing
import os
import threading
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict
from pathlib import Path

import numba

from ..errors import CaseError, RunFailure
from . import report
from .cases import CASES
from .core import Check, Context, Convergence, Outcome
from .runner import Run

__all__ = ["CASES", "Check", "Context", "Convergence", "Outcome", "rebuild", "run", "run_case"]


def run_case(name, level, work):
    """One case to its outcome; a case that fails to run is an outcome with its error."""
    spec = CASES[name]
    outcome = Outcome(name, spec.title, spec.reference, level, known_failure=spec.known_failure, failing=list(spec.failing))
    t0 = time.perf_counter()
    try:
        spec.function(Context(outcome, work))
    except (RunFailure, CaseError) as exc:
        outcome.error = str(exc)
    except Exception as exc:  # a case that breaks is reported as failed, with where it broke
        where = traceback.extract_tb(exc.__traceback__)[-1]
        outcome.error = f"{type(exc).__name__}: {exc} ({Path(where.filename).name}:{where.lineno})"
    outcome.wall_time = time.perf_counter() - t0
    save_outcome(outcome, work)
    return outcome


def _worker(args):
    numba.set_num_threads(1)
    return run_case(*args)


def _exit_with(parent):
    """A worker ends when the verify process that started it does (killed, interrupted)."""

    def watch():
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def save_outcome(outcome, work):
    folder = Path(work) / "results"
    folder.mkdir(parents=True, exist_ok=True)
    data = asdict(outcome)
    data["runs"] = [{**vars(r), "case_file": os.path.relpath(r.case_file, work), "out": os.path.relpath(r.out, work)}
                    for r in outcome.runs]  # relative to the report's folder, which may move
    (folder / f"{outcome.name}.json").write_text(json.dumps(data, indent=1))


def load_outcome(path):
    """An outcome as save_outcome wrote it (paths relative to the report's folder, its parent's parent)."""
    data = json.loads(Path(path).read_text())
    work = Path(path).resolve().parent.parent
    runs = [Run(**{**r, "case_file": work / r["case_file"], "out": work / r["out"]}) for r in data.pop("runs")]
    checks = [Check(**c) for c in data.pop("checks")]
    convergence = [Convergence(**c) for c in data.pop("convergence")]
    if "failing" not in data and data["name"] in CASES:  # saved before outcomes kept it
        data["failing"] = list(CASES[data["name"]].failing)
    return Outcome(**data, runs=runs, checks=checks, convergence=convergence)


def rebuild(out):
    """REPORT.md again from the outcomes saved in out/results, in the cases' order: after cases
    were rerun one by one (--only), or to redraw the report. All must be of one level."""
    out = Path(out)
    saved = {p.stem: load_outcome(p) for p in sorted((out / "results").glob("*.json"))}
    if not saved:
        raise CaseError(f"{out / 'results'}: no saved outcomes to report")
    unknown = sorted(set(saved) - set(CASES))
    if unknown:
        raise CaseError(f"{out / 'results'}: outcomes of no known case: {', '.join(unknown)}")
    levels = {o.level for o in saved.values()}
    if len(levels) > 1:
        raise CaseError(f"{out / 'results'}: outcomes of both levels ({', '.join(sorted(levels))}); report one folder per level")
    outcomes = [saved[n] for n in CASES if n in saved]
    report.write(out, outcomes, levels.pop(), None, None)
    return outcomes


def run(names, quick, out, jobs=1, stream=None):
    """Run the cases `names` at the quick or full level into folder out, print one line per case
    and write out/REPORT.md; return the outcomes in the order of `names`."""
    level = "quick" if quick else "full"
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    outcomes = {}

    def show(o):
        outcomes[o.name] = o
        if stream is not None:
            state = "pass" if o.passed else ("FAIL (known)" if o.failed_as_expected else "FAIL")
            extra = f": {o.error}" if o.error else ""
            print(f"{o.name:<22} {state:<12} {len(o.runs):>2} run(s) {o.wall_time:8.1f} s{extra}", file=stream, flush=True)

    if jobs > 1 and len(names) > 1:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_exit_with, initargs=(os.getpid(),)) as pool:
            longest_first = sorted(names, key=lambda n: -CASES[n].minutes)
            futures = [pool.submit(_worker, (n, level, out)) for n in longest_first]
            for f in as_completed(futures):
                show(f.result())
    else:
        for n in names:
            show(run_case(n, level, out))
    ordered = [outcomes[n] for n in names]
    report.write(out, ordered, level, time.perf_counter() - t0, jobs)
    return ordered
