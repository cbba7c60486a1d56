"""Checkpoints: the state a step depends on, saved atomically and loaded back bit for bit.

A model is rebuilt from its case and then given the saved state: particle positions,
velocities, pressures and masses, every wall's and body's rigid state, the step and the time.
Everything else (neighbour lists, densities, ghost weights) is recomputed from the positions,
as the end of every step does. What is reused across steps is saved too: the matrix the
preconditioner was last built from (the hierarchy is rebuilt from it, deterministically) and
the coupling's Schur complement, so a resumed run takes the same steps as one that went on.
"""

import json
import os
from pathlib import Path

import numpy as np

from ..errors import CaseError

VERSION = 3  # 2: one rigid state per body (the part's); 3: the coupling's Schur complement as coupling_*
NAME = "checkpoint.npz"
# keys a resumed run may change: how far it goes and what it writes
RESUMABLE_CHANGES = ("time.end", "output.every", "output.checkpoint")


def save(path: Path, state: dict, case: dict, extra: dict):
    """Write a model's state() to path through a temporary file, synced, then renamed."""
    data = {
        "version": np.array(VERSION),
        "case": np.array(json.dumps(case, sort_keys=True)),
        "extra": np.array(json.dumps(extra)),
        **state,
    }
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, **data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _sync_folder(path.parent)


def _sync_folder(folder):
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def read(path: Path) -> dict:
    """The arrays of a checkpoint file, or a CaseError naming what is wrong with it."""
    if not path.exists():
        raise CaseError(f"{path}: no checkpoint to resume from")
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except (OSError, ValueError, EOFError) as exc:
        raise CaseError(f"{path}: unreadable checkpoint ({exc})") from None
    if int(data.get("version", -1)) != VERSION:
        raise CaseError(f"{path}: checkpoint format {int(data.get('version', -1))}, this igcbsph reads {VERSION}")
    return data


def check_case(data: dict, case: dict, path: Path):
    """A resumed run must be the same case; only RESUMABLE_CHANGES may differ."""
    saved = json.loads(str(data["case"]))
    case = json.loads(json.dumps(case))  # tuples as lists, as saved
    for dotted in _differences(saved, case):
        if dotted not in RESUMABLE_CHANGES:
            raise CaseError(f"{path}: the case differs from the checkpointed run at '{dotted}'; only "
                            f"{', '.join(RESUMABLE_CHANGES)} may change on resume")


def _differences(a, b, prefix=""):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            yield from _differences(a.get(k), b.get(k), f"{prefix}{k}.")
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for k, (x, y) in enumerate(zip(a, b)):
            yield from _differences(x, y, f"{prefix}{k}.")
    elif a != b:
        yield prefix.rstrip(".")


def restore(model, data: dict):
    """Give a freshly built model the checkpointed state; the extra dict saved with it."""
    model.restore(data)
    return json.loads(str(data["extra"]))
