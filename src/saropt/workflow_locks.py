"""Keep a running workflow's lock when a second Snakemake invocation in the same folder ends.

Snakemake 9.17.0 moved its persistence into backends; since then the file backend's
``unlock()`` (run by EVERY invocation when it ends, even "Nothing to be done" on another
target) removes the whole ``.snakemake/locks`` folder, the locks of other running
invocations included (``FilePersistence._delete_locks`` ends in ``shutil.rmtree`` of the
lock folder; up to 9.16.3 ``unlock()`` removed only the invocation's own lock files and only
``--unlock`` removed the folder). A first run then loses its lock: the same command started
again is not refused, and the two runs delete each other's temporary files. Checked in the
wheels of 9.16.3 (own files only), 9.17.0, 9.20.0, 9.24.0, 9.26.0 and 9.27.2 (the folder).

:func:`keep_other_runs_locks` restores the 9.16 behaviour in the running process: ``unlock()``
removes this invocation's lock files, ``cleanup_locks()`` (``--unlock``) still removes all.
The Snakefile calls it before any rule runs; it does nothing where the backend differs.
"""

from __future__ import annotations

import os

#: marker set on the patched class, so a second call changes nothing
_PATCHED = "_saropt_keeps_other_runs_locks"


def keep_other_runs_locks() -> bool:
    """Patch Snakemake's file persistence (9.17+) so that ending an invocation removes only
    its own locks; returns whether the patch is in place."""
    try:
        from snakemake.persistence.file import FilePersistence
    except ImportError:  # Snakemake < 9.17: one persistence module, unaffected
        return False
    if getattr(FilePersistence, _PATCHED, False):
        return True
    if not hasattr(FilePersistence, "_delete_locks"):
        return False
    remove_all = FilePersistence._delete_locks

    def unlock(self) -> None:
        for lockfile in list(self._lockfile.values()):
            try:
                os.remove(lockfile)
            except FileNotFoundError:
                pass
        self._lockfile.clear()

    def cleanup_locks(self) -> None:
        remove_all(self)

    FilePersistence.unlock = unlock
    FilePersistence.cleanup_locks = cleanup_locks
    setattr(FilePersistence, _PATCHED, True)
    return True
