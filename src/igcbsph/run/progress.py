"""What a run tells its user while it goes: progress on the terminal and OUT/log.txt."""

import datetime
import json
import sys
import time
from pathlib import Path

from ..config.schema import to_dict


class RunLog:
    """OUT/log.txt: when and with what the run started, the resolved case, warnings, checkpoints
    and how it ended. Warnings also go to `stream` (stderr) as one line each."""

    def __init__(self, path: Path, append=False, stream=sys.stderr):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.fh = open(path, "a" if append else "w", buffering=1)
        self.stream = stream

    def _line(self, level, msg):
        stamp = datetime.datetime.now().isoformat(timespec="seconds")
        self.fh.write(f"{stamp} {level:7s} {msg}\n")

    def header(self, version, cfg, resumed=False):
        self._line("info", f"igcbsph {version} {'resumes' if resumed else 'starts'}: {' '.join(['igcbsph', *sys.argv[1:]])}")
        self.fh.write("resolved case:\n" + json.dumps(to_dict(cfg), indent=2, default=list) + "\n")

    def info(self, msg):
        self._line("info", msg)

    def warning(self, msg):
        self._line("warning", msg)
        if self.stream:
            self.stream.write(f"igcbsph: warning: {msg}\n")
            self.stream.flush()

    def error(self, msg):
        self._line("error", msg)

    def close(self):
        self.fh.close()


def duration(seconds):
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """Step, simulated time, steps per second, time left and the last Poisson iteration count:
    one line rewritten in place on a terminal (every `tty_every` s), plain lines otherwise
    (every `plain_every` s, for CI and batch logs, copied to the log file)."""

    def __init__(self, stream, n_steps, first_step, quiet=False, log=None, tty_every=0.5, plain_every=30.0):
        self.stream, self.n_steps, self.first = stream, n_steps, first_step
        self.quiet, self.log = quiet, log
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.every = tty_every if self.tty else plain_every
        self.t0 = self.t_last = time.perf_counter()
        self.t_log = self.t0
        self.width = 0

    def text(self, k, t, iterations, now):
        rate = (k - self.first) / max(now - self.t0, 1e-9)
        left = (self.n_steps - k) / rate if rate > 0 else float("inf")
        return (f"step {k}/{self.n_steps}  t = {t:.4g} s  {rate:.1f} steps/s  "
                f"left {duration(left) if left < 1e9 else '?'}  poisson {iterations} it")

    def update(self, k, t, iterations):
        now = time.perf_counter()
        last = k == self.n_steps
        if self.log and (now - self.t_log >= 60.0 or last):
            self.t_log = now
            self.log.info(self.text(k, t, iterations, now))
        if self.quiet or (now - self.t_last < self.every and not last):
            return
        self.t_last = now
        line = self.text(k, t, iterations, now)
        if self.tty:
            self.stream.write("\r" + line.ljust(self.width))
            self.width = len(line)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self):
        if self.tty and self.width and not self.quiet:
            self.stream.write("\n")
            self.stream.flush()
