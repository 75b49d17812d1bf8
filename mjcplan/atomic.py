"""Outputs that are whole or absent: atomic writes, output locks, and signals that end a run cleanly.

**Atomic writes.** :func:`temp_path` names a temporary file beside its target (the same folder, so the
rename is atomic), unique to the process and the call: ``.plan.npz.4711-1f3a9c.partial.npz``; it keeps the
target's suffix, which writers that infer a format from the name need. :func:`atomic_write` yields such a
path and renames it onto the target when the block ends without an error; on any error, Ctrl-C included,
it removes it. Two writers of one target never share a temporary file, so neither can rename or delete
the other's: the last rename wins and each file is whole. Temporary files of that target left by a
process that no longer runs (killed with SIGKILL) are removed the next time it is written.

**Output locks.** :class:`OutputLock` takes an exclusive ``flock`` on a lock file beside each target
(``.plan.npz.lock``, holding the owner's pid) without waiting: a second run that would write the same
outputs gets :class:`OutputBusy`, one line naming the other process, before it starts any work. The kernel
drops the lock when its process ends, however it ends; the lock files are removed on release (a
SIGKILL leaves one, which the next run takes over). One lock per output file, not per folder, so two runs
of different tasks can share ``logs/``.

**Signals.** :func:`signals_as_interrupt` makes SIGTERM and SIGHUP raise :class:`Interrupted` (a
``KeyboardInterrupt``), as Ctrl-C does: the same cleanup runs for all three (partial files removed,
worker pools shut down), and a second signal during that cleanup is ignored.

:func:`check_output` refuses an output path that cannot be a file (a directory, a folder that is a file, a
name longer than the file system takes once the temporary name is added) before any work starts;
:func:`refuse_inputs` an output that is one of the command's inputs (by name, symbolic link or hard link:
writing it would replace the input) or another output.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import secrets
import signal
import threading
from pathlib import Path

from mjcplan.errors import Interrupted, OutputBusy, OutputError, ParameterError

PARTIAL = ".partial"


def temp_path(target) -> Path:
    """A unique temporary name beside ``target`` (see the module docstring)."""
    target = Path(target)
    return target.with_name(f".{target.name}.{os.getpid()}-{secrets.token_hex(3)}{PARTIAL}{target.suffix}")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temps(target) -> list[Path]:
    """Remove the temporary files of ``target`` whose process is gone; return them."""
    target = Path(target)
    removed = []
    if not target.parent.is_dir():
        return removed
    for candidate in target.parent.glob(f".{target.name}.*{PARTIAL}*"):
        owner = candidate.name[len(target.name) + 2 :].split("-", 1)[0]
        if owner.isdigit() and int(owner) != os.getpid() and not _pid_alive(int(owner)):
            with contextlib.suppress(OSError):
                candidate.unlink()
                removed.append(candidate)
    return removed


@contextlib.contextmanager
def atomic_write(target):
    """Yield a temporary path beside ``target``; rename it onto ``target`` when the block succeeds, remove it
    when it raises. Raises :class:`OutputError` (one line) when the target cannot be written."""
    target = Path(target)
    check_output(target)
    remove_stale_temps(target)
    tmp = temp_path(target)
    try:
        yield tmp
        os.replace(tmp, target)
    except OutputError:
        _unlink(tmp)
        raise
    except OSError as err:
        _unlink(tmp)
        raise OutputError(f"cannot write {target}: {err.strerror or err}: free some space or choose another output") from None
    except BaseException:
        _unlink(tmp)
        raise


def _unlink(path: Path) -> None:
    with contextlib.suppress(OSError):
        path.unlink()


def probe_writable(folder) -> Path:
    """Make ``folder`` (and its parents) and write and remove a file in it: an ``OSError`` now, before any
    work, instead of after it. The caller says in its own words what to do."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    probe = folder / f".mjcplan-{os.getpid()}.probe"
    probe.write_text("")
    probe.unlink()
    return folder


def check_output(target, what: str = "output") -> Path:
    """``target`` as a Path, if it can become a file: not a directory, not a device or pipe (``/dev/null``,
    ``/dev/stdout``: the rename that writes it whole would replace the device), not below a file, and names the file
    system takes (each folder's, the file's and the longer ones of its temporary and lock files beside
    it). Creates nothing."""
    target = Path(target)
    if os.path.isdir(target):  # (os.path's tests are False, never an OSError, for a name too long)
        raise ParameterError(f"{what} '{target}' is a directory: give a file name inside it, e.g. {target / ('out' + target.suffix)}")
    if os.path.exists(target) and not os.path.isfile(target):  # a device, a FIFO, a socket: a rename would replace it
        raise ParameterError(f"{what} '{target}' is not a regular file (a device, a pipe or a socket): give a file name")
    existing = Path(".")
    for parent in target.parents:
        if os.path.exists(parent):
            if not os.path.isdir(parent):
                raise ParameterError(f"{what} '{target}': '{parent}' is a file, not a folder")
            existing = parent
            break
    _check_name_lengths(target, existing, what)
    return target


PID_DIGITS = 7  # Linux's largest pid_max, 4194304, has 7 digits


def _check_name_lengths(target: Path, existing: Path, what: str) -> None:
    """Refuse a name the file system would refuse only when the output is written, after the work."""
    try:
        name_max = os.pathconf(existing, "PC_NAME_MAX")
        path_max = os.pathconf(existing, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    created = target.parts[len(existing.parts) :]  # the folders to make, and the file
    for part in created[:-1]:
        if len(os.fsencode(part)) > name_max:
            raise ParameterError(f"{what} '{target}': the folder name '{part[:24]}...' is {len(os.fsencode(part))} bytes, "
                                 f"the file system takes at most {name_max}: choose a shorter one")
    temporary = f".{target.name}.{'0' * PID_DIGITS}-{'0' * 6}{PARTIAL}{target.suffix}"  # temp_path's, at its longest
    longest = max(len(os.fsencode(temporary)), len(os.fsencode(OutputLock.lock_path(target).name)))
    extra = longest - len(os.fsencode(target.name))
    if longest > name_max:
        raise ParameterError(f"{what} '{target}': a name of {len(os.fsencode(target.name))} bytes, and writing it whole needs a "
                             f"temporary name {extra} bytes longer beside it; the file system takes at most {name_max}: "
                             f"choose a name of at most {name_max - extra} bytes")
    if len(os.fsencode(str(target.absolute()))) + extra >= path_max:
        raise ParameterError(f"{what} '{target}': the path is longer than the file system takes ({path_max} bytes): "
                             "choose a shorter one")


def same_file(a, b) -> bool:
    """Whether the paths ``a`` and ``b`` name one file: the same path once symbolic links are followed, or
    two hard links to one inode."""
    a, b = Path(a), Path(b)
    try:
        if a.resolve() == b.resolve():
            return True
    except (OSError, RuntimeError):  # a loop of links
        return False
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return False


def refuse_inputs(outputs, inputs) -> None:
    """Refuse, before any work, an output that is one of ``inputs`` (the same file by name, a symbolic link
    to it or a hard link to it: writing it would replace the input) or that is another output.
    ``outputs``: (path or None, what) pairs, ``what`` naming the option for the message."""
    named = [(Path(path), what) for path, what in outputs if path is not None]
    for path, what in named:
        for source in inputs:
            if same_file(path, source):
                how = ("is" if path.absolute() == Path(source).absolute() else
                       "is a link to" if path.resolve() == Path(source).resolve() else "is a hard link to")
                raise ParameterError(f"{what} '{path}' {how} the input '{source}': writing it would replace that input; "
                                     "choose another output")
    for k, (path, what) in enumerate(named):
        for other, other_what in named[k + 1 :]:
            if same_file(path, other) or path.absolute() == other.absolute():
                raise ParameterError(f"{what} and {other_what} name the same file '{path}': give each its own")


class OutputLock:
    """Exclusive locks on the outputs ``targets`` (see the module docstring); a context manager."""

    def __init__(self, targets, holder: str = "mjcplan"):
        self.targets = sorted({Path(t).resolve() for t in targets})
        self.holder = holder
        self._held: list[tuple[Path, int]] = []

    @staticmethod
    def lock_path(target) -> Path:
        target = Path(target)
        return target.with_name(f".{target.name}.lock")

    def acquire(self) -> "OutputLock":
        try:
            for target in self.targets:
                self._held.append(self._lock_one(target))
        except BaseException:
            self.release()
            raise
        return self

    def _lock_one(self, target: Path) -> tuple[Path, int]:
        path = self.lock_path(target)
        for _ in range(20):  # the lock file may be replaced by its releasing owner under us: retry
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as err:
                raise OutputError(f"cannot write to '{path.parent}': {err.strerror or err}: choose a writable output folder") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as err:
                owner = _read_owner(fd)
                os.close(fd)
                if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise OutputBusy(f"'{target}' is being written by another {owner or 'mjcplan run'}: wait for it to "
                                     "finish or choose another output") from None
                raise OutputError(f"cannot lock '{path}': {err.strerror or err}") from None
            try:
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # released and unlinked between our open and our lock: take the new file
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{self.holder} (pid {os.getpid()})\n".encode())
            remove_stale_temps(target)
            return path, fd
        raise OutputBusy(f"'{target}' is being locked and released by other runs in a loop: try again")

    def release(self) -> None:
        while self._held:
            path, fd = self._held.pop()
            with contextlib.suppress(OSError):
                os.unlink(path)  # while still holding the lock: see _lock_one for the other side
            os.close(fd)

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
        return False


def _read_owner(fd: int) -> str:
    try:
        return os.pread(fd, 200, 0).decode(errors="replace").strip()
    except OSError:
        return ""


# ---------------------------------------------------------------------------------------------- signals


TERMINATING = tuple(s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None)) if s is not None)


@contextlib.contextmanager
def signals_as_interrupt():
    """Within the block, SIGTERM and SIGHUP raise :class:`Interrupted` once (later ones are ignored, so the
    cleanup they start is not cut short). Outside the main thread, a no-op. The old handlers come back."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    raised = []

    def handler(signum, frame):
        if not raised:
            raised.append(signum)
            raise Interrupted(signum)

    previous = {s: signal.signal(s, handler) for s in TERMINATING}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def exit_code(interrupt: BaseException) -> int:
    """The shell's code for a run ended by a signal: 128 + its number (130 for Ctrl-C)."""
    return 128 + getattr(interrupt, "signum", signal.SIGINT)


def save_figure(fig, out, dpi: int = 100) -> Path:
    """A matplotlib figure written to ``out`` as a PNG, whole or not at all (:func:`atomic_write`), and closed."""
    import matplotlib.pyplot as plt

    out = Path(out)
    try:
        with atomic_write(out) as tmp:
            fig.savefig(tmp, dpi=dpi, format="png")
    finally:
        plt.close(fig)
    return out


def repair_jsonl_tail(path, whole_row) -> None:
    """Make a JSONL results file end with a newline before rows are appended: a last line that
    ``whole_row(line_bytes)`` accepts gets its newline, a torn one (or NUL bytes a crash left) is cut off.
    Otherwise the next row would be glued onto it and both lost."""
    path = Path(path)
    if not path.is_file():
        return
    with open(path, "r+b") as f:
        data = f.read()
        if not data or data.endswith(b"\n"):
            return
        start = data.rfind(b"\n") + 1
        if whole_row(data[start:]):
            f.write(b"\n")
        else:
            f.truncate(start)
