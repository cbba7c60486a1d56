"""REPORT.md of a verification run: when, with what, a summary table, and a section per case
with its runs, checks, figures and convergence study."""

import datetime
import os
import platform
import subprocess
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from .. import __version__
from .cases import CASES


def commit():
    """The git commit of the source tree igcbsph runs from, with '+changes' where it differs from
    it; None outside a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=here, capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here, capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + (" +changes" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def fmt(value, unit=""):
    if value is None:
        return "-"
    if unit == "%":
        return f"{100 * value:.3g} %"
    if value == 0:
        return "0"
    if abs(value) >= 1e-3 and abs(value) < 1e4:
        return f"{value:.4g}"
    return f"{value:.2e}"


def cell(text):
    """Text for a markdown table cell: | would end the cell."""
    return str(text).replace("|", "\\|")


def state(outcome):
    if outcome.passed:
        return "pass"
    return "**FAIL** (expected)" if outcome.failed_as_expected else "**FAIL**"


def worst(outcome):
    """The check closest to (or furthest past) its bound: (check, value / bound)."""
    scored = [(c, c.value / c.bound if c.bound else (0.0 if c.value == 0 else float("inf"))) for c in outcome.checks]
    return max(scored, key=lambda s: s[1]) if scored else (None, None)


def write(out, outcomes, level, wall_time, jobs):
    out = Path(out)
    made_at = commit()
    lines = [
        "# igcbsph verification report",
        "",
        f"- level: **{level}** (`igcbsph verify{' --quick' if level == 'quick' else ''}`)",
        f"- made: {datetime.datetime.now().astimezone().strftime('%Y-%m-%d %H:%M %Z')}, igcbsph {__version__}"
        + (f", commit {made_at}" if made_at else ""),
        f"- machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
        + (f", {jobs} case(s) at a time" if jobs else ""),
        f"- wall time: {wall_time / 60:.1f} min" if wall_time is not None
        else f"- wall time: {sum(o.wall_time for o in outcomes) / 60:.1f} min, the cases' times summed (rebuilt from the saved outcomes)",
        f"- result: {sum(o.passed for o in outcomes)} of {len(outcomes)} cases pass",
    ]
    if level == "quick":
        full_only = [n for n, spec in CASES.items() if not spec.quick]
        lines += [f"- at the full level only, not run here: {', '.join(full_only)}"] if full_only else []
    missing = [n for n, spec in CASES.items() if (spec.quick or level == "full") and n not in {o.name for o in outcomes}]
    if missing:
        lines += [f"- not in this report (not run, or run with `--only` and not yet added): {', '.join(missing)}"]
    lines += [
        "",
        "Each check is a measured value against a bound; it passes when the value is at most the bound.",
        "The bounds are the tolerances the validation asks for against each reference, the same at both",
        "levels. The quick level runs a case coarser only where its errors there still sit within those",
        "bounds; the convergence studies below show the errors falling with l0, so a quick pass is the",
        "stricter test of the two at that spacing. A case whose errors do not sit within its bounds at a",
        "cheaper spacing (the wall pressure of the dam break against a wall, the sinking disk's rest) runs",
        "at the full spacing at both levels. A `-` marks a check made at the full level only",
        "(convergence). Every run's case file is linked: `igcbsph run CASE_FILE` reruns it.",
        "",
        "## Summary",
        "",
        "| case | reference | closest check | value | bound | result | wall time |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for o in outcomes:
        c, _ = worst(o)
        anchor = o.name.replace("_", "-")
        if c is None:
            lines.append(f"| [{o.title}](#{anchor}) | {cell(o.reference)} | {cell(o.error or 'no check')} | - | - | {state(o)} | {o.wall_time:.0f} s |")
        else:
            lines.append(f"| [{o.title}](#{anchor}) | {cell(o.reference)} | {cell(c.what)} | {fmt(c.value, c.unit)} | {fmt(c.bound, c.unit)} "
                         f"| {state(o)} | {o.wall_time:.0f} s |")
    for o in outcomes:
        lines += section(o, out)
    (out / "REPORT.md").write_text("\n".join(lines) + "\n")
    convergence_figures(out, outcomes)
    return out / "REPORT.md"


def section(o, out):
    lines = ["", f'<a id="{o.name.replace("_", "-")}"></a>', "", f"## {o.title}", ""]
    doc = " ".join((CASES[o.name].function.__doc__ or "").split())
    lines += [doc, "", f"Reference: {o.reference}.", ""]
    if o.error:
        lines += [f"**The case did not finish:** {o.error}", ""]
    if o.known_failure:
        lines += [f"Expected to fail on the current defaults: {o.known_failure}.", ""]
    if o.runs:
        lines += ["| run | l0 [m] | particles | steps | wall time | case file |", "| --- | --- | --- | --- | --- | --- |"]
        for r in o.runs:
            path = Path(r.case_file)
            rel = os.path.relpath(path, out)
            lines.append(f"| {cell(r.label)} | {r.spacing:g} | {r.particles} | {r.steps} | {r.wall_time:.1f} s | [{path.name}]({rel}) |")
        lines.append("")
    if o.checks:
        lines += ["| check | value | full bound | quick bound | result |", "| --- | --- | --- | --- | --- |"]
        for c in o.checks:
            lines.append(f"| {cell(c.what)} | {fmt(c.value, c.unit)} | {fmt(c.full, c.unit)} | {fmt(c.quick, c.unit)} | "
                         f"{'pass' if c.passed else '**FAIL**'} |")
        lines.append("")
    for v in o.convergence:
        lines += [f"Convergence of the {cell(v.measure)}: observed order {v.order:.2f}.", "",
                  "| l0 [m] | " + " | ".join(f"{s:g}" for s in v.spacings) + " |",
                  "| --- |" + " --- |" * len(v.spacings),
                  "| error | " + " | ".join(fmt(e) for e in v.errors) + " |", ""]
    for n in o.notes:
        lines += [n, ""]
    for f in o.figures + ([f"{o.name}-convergence.png"] if o.convergence else []):
        lines += [f"![{f}](figures/{f})", ""]
    return lines


def convergence_figures(out, outcomes):
    """A log-log plot of each case's convergence studies, with the observed order."""
    for o in outcomes:
        if not o.convergence:
            continue
        fig, ax = plt.subplots(figsize=(5, 3.5))
        for v in o.convergence:
            s, e = np.array(v.spacings), np.array(v.errors)
            ax.loglog(s, e, "o-", label=f"{v.measure} (order {v.order:.2f})")
        ax.set(xlabel="l0 [m]", ylabel="error", title=f"{o.title}: convergence")
        ax.legend(fontsize=7)
        (out / "figures").mkdir(parents=True, exist_ok=True)
        fig.savefig(out / "figures" / f"{o.name}-convergence.png", dpi=120)
        plt.close(fig)
