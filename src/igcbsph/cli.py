"""The command line: igcbsph run | check | defaults | plot | verify. Errors reach the user as one line."""

import argparse
import shlex
import sys
from pathlib import Path

from . import __version__, config, example
from .errors import CaseError, RunFailure

DEFAULT_CASE = "cylinder_drop.toml"


def parser():
    ap = argparse.ArgumentParser(prog="igcbsph", description="2D stabilized ISPH with finite-element mesh walls (IGCB).")
    ap.add_argument("--version", action="version", version=f"igcbsph {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a case")
    run.add_argument("case", nargs="?", help=f"case file (default: the packaged {DEFAULT_CASE})")
    run.add_argument("--out", help="output folder (default: out/CASE_NAME)")
    run.add_argument("--quiet", action="store_true", help="no progress lines")
    run.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")
    run.add_argument("--resume", metavar="OUT", help="continue the run in OUT from its last checkpoint")
    run.add_argument("--max-wall-time", type=float, metavar="SECONDS",
                     help="checkpoint and stop cleanly after this much wall-clock time")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a case-file key by its dotted path")
    check = sub.add_parser("check", help="validate a case and print a summary")
    check.add_argument("case")
    check.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    sub.add_parser("defaults", help="print a fully commented case file")
    plot = sub.add_parser("plot", help="PNG figures of a run's results")
    plot.add_argument("out", help="output folder of a run")
    plot.add_argument("--times", type=float, nargs="+", metavar="T", help="snapshot times [s] (default: four, 0.5 s apart)")
    plot.add_argument("--movie", metavar="FILE", help="also write an animation (.mp4 or .gif)")
    plot.add_argument("--dest", metavar="DIR", help="folder for the figures (default: OUT/figures)")
    verify = sub.add_parser("verify", help="run the verification cases against their references and write REPORT.md")
    verify.add_argument("--quick", action="store_true", help="coarse resolution: a few minutes")
    verify.add_argument("--only", nargs="+", metavar="NAME", help="these cases only (default: all)")
    verify.add_argument("--out", default="verification", help="folder of the report and its runs (default: verification)")
    verify.add_argument("--jobs", type=int, default=1, metavar="N",
                        help="cases run at once, each on one thread (default 1: one case at a time on every thread)")
    verify.add_argument("--list", action="store_true", help="list the cases and exit")
    verify.add_argument("--report", action="store_true",
                        help="run nothing: write REPORT.md again from the outcomes saved in --out (after cases rerun with --only)")
    return ap


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        if args.command == "defaults":
            sys.stdout.write(config.defaults_text())
            return 0
        if args.command == "check":
            return cmd_check(args)
        if args.command == "plot":
            return cmd_plot(args)
        if args.command == "verify":
            return cmd_verify(args)
        return cmd_run(args)
    except CaseError as exc:
        print(f"igcbsph: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except RunFailure as exc:
        print(f"igcbsph: run failed: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("igcbsph: interrupted", file=sys.stderr)
        return 130


def load_case(args):
    return config.load(Path(args.case) if args.case else example(DEFAULT_CASE), args.set)


def cmd_check(args):
    from .setup.build import build_model
    from .setup.checks import check_time_step, check_wall_condition, time_step_limits

    cfg = load_case(args)
    model = build_model(cfg)
    lim = time_step_limits(cfg, model)
    c = model.c
    print(f"case       {cfg.case.name}: {cfg.case.description}")
    print(f"particles  {model.particles.n} fluid, l0 = {c.l0:g} m, r_e = {c.r_e:g} m, kernel {cfg.kernel.type}")
    print(f"steps      {int(round(cfg.time.end / cfg.time.dt))} of dt = {cfg.time.dt:g} s to {cfg.time.end:g} s")
    for name in ("cfl", "viscous"):
        ok = "ok" if cfg.time.dt <= lim[name] else "EXCEEDED"
        scale = f"; velocity scale {lim['velocity_scale']:.3g} m/s" if name == "cfl" else ""
        print(f"dt limit   {name:8s} {lim[name]:.3g} s  ({ok}{scale})")
    sys.stdout.flush()
    check_time_step(cfg, lim, _StderrLog())  # the error `run` would give, or its warning
    check_wall_condition(cfg, _StderrLog())
    return 0


class _StderrLog:
    def warning(self, msg):
        print(f"igcbsph: warning: {msg}", file=sys.stderr)


def cmd_plot(args):
    from .plot import make_figures

    for path in make_figures(Path(args.out), times=args.times, movie=args.movie, dest=args.dest and Path(args.dest)):
        print(path)
    return 0


def cmd_verify(args):
    from . import plot

    plot._require_matplotlib()
    from . import verify
    from .verify.cases import CASES

    if args.list:
        for name, spec in CASES.items():
            print(f"{name:<22} {spec.title}{'' if spec.quick else ' (full level only)'}")
        return 0
    if args.report:
        outcomes = verify.rebuild(Path(args.out))
        print(f"{sum(o.passed for o in outcomes)} of {len(outcomes)} cases pass; report: {Path(args.out) / 'REPORT.md'}")
        return 0 if all(o.passed for o in outcomes) else 1
    names = args.only or list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise CaseError(f"verify --only: no case {', '.join(unknown)} (there are: {', '.join(CASES)})")
    if args.jobs < 1:
        raise CaseError(f"verify --jobs {args.jobs}: must be at least 1")
    level = "quick" if args.quick else "full"
    if args.quick:
        skipped = [n for n in names if not CASES[n].quick]
        names = [n for n in names if CASES[n].quick]
        for n in skipped:
            print(f"{n}: full level only, not run with --quick")
        if not names:
            raise CaseError(f"verify --quick: {', '.join(skipped)} run(s) at the full level only")
    print(f"igcbsph {__version__} verify: {len(names)} case(s) at the {level} level -> {args.out}", flush=True)
    outcomes = verify.run(names, args.quick, Path(args.out), jobs=args.jobs, stream=sys.stdout)
    passed = sum(o.passed for o in outcomes)
    print(f"{passed} of {len(outcomes)} cases pass; report: {Path(args.out) / 'REPORT.md'}")
    return 0 if passed == len(outcomes) else 1


def cmd_run(args):
    from .run.simulation import Simulation

    cfg = load_case(args)
    if args.max_wall_time is not None and args.max_wall_time <= 0:
        raise CaseError(f"--max-wall-time {args.max_wall_time:g}: must be > 0 seconds")
    out = None
    if args.resume:
        out = Path(args.resume)
        if args.out and Path(args.out).resolve() != out.resolve():
            raise CaseError(f"--out {args.out} and --resume {args.resume} name different folders")
    elif args.out:
        out = Path(args.out)
    sim = Simulation(cfg, out, quiet=args.quiet, resume=bool(args.resume), max_wall_time=args.max_wall_time,
                     overwrite=args.overwrite)
    out = sim.out
    if not args.quiet:
        where = f"from step {sim.model.step} " if args.resume else ""
        print(f"igcbsph {__version__}: {cfg.case.name}, {sim.model.particles.n} particles {where}-> {out}")
    stats = sim.run()
    if stats.status == "completed":
        if not args.quiet:
            print(f"done: {stats.steps} steps in {stats.wall_time:.1f} s; results in {out}")
        return 0
    how = "at the wall-clock limit" if stats.status == "stopped" else "on request"
    again = ["igcbsph", "run", *([args.case] if args.case else []), "--resume", str(out), *(f"--set={x}" for x in args.set)]
    print(f"igcbsph: stopped {how} after step {stats.steps}; continue with: {shlex.join(again)}", file=sys.stderr)
    return 0 if stats.status == "stopped" else 128 + int(sim.stop_signal)


if __name__ == "__main__":
    sys.exit(main())
