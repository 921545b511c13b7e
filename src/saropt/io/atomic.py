"""Atomic file output: nothing already written is lost or half-written.

Every writer in ``saropt.io`` writes to a temporary file in the destination folder and
renames it over the destination only when the write succeeded, so an interrupted or failed
job never leaves a file that Snakemake (or a user) could take as complete.
"""

from __future__ import annotations

import glob
import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator


#: mode of a new file before the umask, as open() creates it
NEW_FILE_MODE = 0o666


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it onto ``path`` on success.

    The temporary file keeps the destination's suffix (so drivers chosen by extension,
    e.g. GDAL or laspy's LAZ, behave the same). On any exception the temporary file is
    removed and the destination is left untouched; temporaries of the same destination that
    a killed run (SIGKILL, power loss) left behind are removed first.
    """
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    sfx = dest.suffix if suffix is None else suffix
    # a temporary file of this destination left by a killed run goes now (its name holds the
    # whole destination name, so no other file's temporary matches)
    for stale in dest.parent.glob(f".{glob.escape(dest.name)}.*.part{glob.escape(sfx)}*"):
        stale.unlink(missing_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=f".part{sfx}", dir=dest.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    os.chmod(tmp_path, NEW_FILE_MODE & ~_umask())  # mkstemp makes 0600: a plain open()'s mode
    try:
        yield tmp_path
        os.replace(tmp_path, dest)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    finally:
        # sidecars GDAL may have created next to the temporary file (e.g. .aux.xml)
        for side in tmp_path.parent.glob(tmp_path.name + ".*"):
            side.unlink(missing_ok=True)


@contextmanager
def scratch_folder(parent: str | os.PathLike, name: str) -> Iterator[Path]:
    """A temporary folder ``parent/.{name}.XXXX`` removed when the block ends; scratch folders
    of the same ``name`` that a killed run left behind are removed first."""
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    for stale in parent.glob(f".{glob.escape(name)}.*"):
        if stale.is_dir():
            shutil.rmtree(stale, ignore_errors=True)
    with tempfile.TemporaryDirectory(prefix=f".{name}.", dir=parent) as tmp:
        yield Path(tmp)


def write_json(path: str | os.PathLike, obj: Any) -> None:
    """Write ``obj`` as indented JSON, atomically. NaN is refused (it is not JSON)."""
    text = json.dumps(obj, indent=2, sort_keys=False, allow_nan=False, default=_to_builtin)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n")


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write a text file atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _to_builtin(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
