"""Writing an experiment's folder so that nothing half-written ever appears under its name.

Everything is written into a hidden staging folder next to ``DIR/NAME`` and moved into place
with one rename when the run has finished; an interrupted run leaves at most the staging folder,
which the next run removes. An existing non-empty ``DIR/NAME`` is refused unless overwrite=True.

A run holds ``DIR/.NAME.lock`` (an OS file lock, released even if the process dies) from the
moment it enters until its folder is in place, so two runs into the same ``DIR/NAME`` cannot
share, delete or half-replace each other's staging: the second is refused (``OutputBusy``)
before it simulates anything. A ``DIR`` that cannot hold the results (a file, no permission) is
refused then too (``OutputError``).
"""
import json
import os
import shutil
from pathlib import Path

import numpy as np

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: an exclusive-create lock file instead
    fcntl = None


class OutputError(OSError):
    """``--out`` cannot take this run's results; the message says why and what to do."""


class OutputExists(OutputError, FileExistsError):
    pass


class OutputBusy(OutputError):
    """Another run is writing the same ``DIR/NAME`` right now."""


class _Lock:
    """An exclusive, non-blocking lock on ``path`` (created if absent, removed on release)."""

    def __init__(self, path, what):
        self.path = path
        while True:
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT | (0 if fcntl else os.O_EXCL), 0o644)
            except FileExistsError:     # no fcntl: the file itself is the lock
                fd = None
            if fd is None or not self._lock(fd):
                raise OutputBusy(f"another run is writing {what} (process {_holder(path)}, lock {path}); "
                                 f"wait for it to finish or choose another --out"
                                 + ("" if fcntl else f" (if no run is going, delete {path})"))
            try:   # the previous holder may have removed the file between our open and our lock
                same = os.path.samestat(os.fstat(fd), os.stat(path))
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self.fd = fd

    @staticmethod
    def _lock(fd):
        if fcntl is None:
            return True
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            os.close(fd)
            return False

    def release(self):
        if fcntl is None:
            os.close(self.fd)
        try:
            os.unlink(self.path)       # before unlocking: a waiter then finds the file gone and retries
        except FileNotFoundError:
            pass
        if fcntl is not None:
            os.close(self.fd)


def probe_writable(folder):
    """Refuse (``OutputError``, naming the folder) a folder in which a new file cannot be made: the
    permission bits, an immutable or read-only mount, a full disk, all found by making one (and
    removing it) before a run rather than when its results are written."""
    probe = Path(folder) / f".write-probe-{os.getpid()}"
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600))
    except OSError as e:
        raise OutputError(f"cannot write in {folder}: {e.strerror or e}") from None
    try:
        os.unlink(probe)
    except OSError as e:
        raise OutputError(f"cannot remove files in {folder}: {e.strerror or e}") from None


def _holder(path):
    try:
        return Path(path).read_text().strip() or "?"
    except OSError:
        return "?"


class ExperimentOutput:
    def __init__(self, root, name, overwrite=False):
        self.root = Path(root)
        self.final = self.root / name
        self.stage = self.root / f".{name}.partial"
        self.overwrite = overwrite
        self._refuse_existing()

    def _refuse_existing(self):
        if self.root.exists() and not self.root.is_dir():
            raise OutputError(f"--out {self.root} is a file, not a folder; choose a folder for the results")
        final = self.final
        if final.exists() and (not final.is_dir() or any(final.iterdir())) and not self.overwrite:
            raise OutputExists(f"{self.final} exists and is not empty; pass --overwrite (overwrite=True) "
                               f"to replace it, or choose another --out")

    def __enter__(self):
        """Claim ``DIR/NAME``: lock it, re-check it under the lock, start an empty staging folder."""
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            self._lock = _Lock(self.root / f".{self.final.name}.lock", self.final)
        except OutputError:
            raise
        except OSError as e:
            self._refuse_existing()     # the clearer reason (a file in the way), if it is that
            where = f" ({e.filename})" if e.filename else ""
            raise OutputError(f"cannot write results under --out {self.root}: {e.strerror or e}{where}; "
                              f"choose a writable folder") from e
        try:
            self._refuse_existing()     # again: another run may have finished into it meanwhile
            if self.stage.exists():     # left by an interrupted run: nobody else holds the lock
                shutil.rmtree(self.stage)
            self.stage.mkdir()
        except BaseException:
            self._lock.release()
            raise
        return self

    def __exit__(self, exc_type, exc, tb):
        try:
            return self._finish(exc_type)
        finally:
            self._lock.release()

    def _finish(self, exc_type):
        if exc_type is not None:
            shutil.rmtree(self.stage, ignore_errors=True)
            return False
        if self.final.exists():
            old = self.root / f".{self.final.name}.old"
            shutil.rmtree(old, ignore_errors=True)
            os.replace(self.final, old)
            os.replace(self.stage, self.final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            try:
                os.replace(self.stage, self.final)
            except OSError as e:   # something other than a run (which would hold the lock) filled it
                raise OutputExists(f"{self.final} appeared during the run and is not empty; this run's "
                                   f"results are in {self.stage}: move them before the next run") from e
        return False

    @property
    def path(self):
        """Where files go while the run is in progress (moved to ``final`` on success)."""
        return self.stage

    def save_case(self, case, arrays):
        tmp = self.stage / f".{case}.npz.tmp"
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, self.stage / f"{case}.npz")

    def save_json(self, name, obj):
        tmp = self.stage / f".{name}.tmp"
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_jsonable) + "\n")
        os.replace(tmp, self.stage / name)


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x)}")
