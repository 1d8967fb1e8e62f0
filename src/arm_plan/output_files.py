"""Output files you can trust: checked before any work, written all-or-nothing.

Rules (README "Output files"):

* **Checked first.** :func:`check_outputs` refuses, with one line naming the option and the path,
  a folder where a file is wanted, a file where a folder is wanted, a missing parent folder, a
  folder we cannot create files in, a file name or path longer than the system allows
  (``NAME_MAX``, ``PATH_MAX``: 255 and 4096 bytes on Linux), a device known to refuse every write
  (``/dev/full``), and two outputs that are the same file. Commands call it before they plan or
  render anything.
* **Regular files** are written to a temporary neighbour and renamed into place (a reader never
  sees half a file); new files get the usual ``0666 & ~umask`` permissions, an existing file keeps
  its mode.
* **Symbolic links** are followed: the link stays, its target is replaced.
* **Anything else** (``/dev/null``, a character device, a FIFO) and every path that names an
  open descriptor (``/dev/stdout``, ``/dev/fd/N``, ``/proc/self/fd/N``) is opened and written
  through (appending), never replaced or renamed over. A FIFO is opened without blocking: with no
  process reading it, the write is refused at once (start the reader first) instead of hanging.
* ``-`` means standard output, for the outputs that allow it (JSON and CSV).
* **All or nothing.** :func:`write_outputs` writes every regular output to its temporary file
  first, then writes through the non-regular ones, and only then renames: if one output fails, no
  regular output is left half-written or newly created.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import sys
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from arm_plan.errors import ArmPlanError

__all__ = [
    "STDOUT",
    "Output",
    "OutputError",
    "atomic_path",
    "atomic_write",
    "check_output",
    "check_outputs",
    "is_regular_output",
    "write_outputs",
]

#: The path that means standard output.
STDOUT = "-"

OutputKind = Literal["file", "folder"]


class OutputError(ArmPlanError, ValueError):
    """An output path that cannot be written; the message names the option and the path (exit 2)."""


@dataclass(frozen=True)
class Output:
    """One output of a command.

    Attributes:
        option: the option that named it, for messages (``"--out"``).
        path: the path as given; ``"-"`` is standard output when ``stdout`` is True.
        kind: ``"file"`` or ``"folder"`` (a folder that will receive files; created if missing).
        stdout: whether ``"-"`` (standard output) is allowed.
    """

    option: str
    path: str
    kind: OutputKind = "file"
    stdout: bool = False

    @property
    def is_stdout(self) -> bool:
        """True when this output is ``-``, standard output."""
        return self.stdout and self.path == STDOUT

    @property
    def reaches_stdout(self) -> bool:
        """True when this output ends up on standard output: ``-``, ``/dev/stdout``, or the very
        file standard output is redirected to (people's text then belongs on stderr)."""
        if self.is_stdout:
            return True
        if self.path == STDOUT:
            return False
        try:
            return os.path.samestat(os.stat(self.path), os.fstat(sys.stdout.fileno()))
        except (OSError, ValueError, AttributeError):
            return False


def is_regular_output(path: str) -> bool:
    """True when ``path`` would be written as a regular file (a regular file, a symbolic link to
    one, or nothing yet); False for a device, a FIFO, a socket, ``-`` or an open descriptor."""
    if path == STDOUT or _is_stream(path):
        return False
    return _is_regular_or_missing(_target(path))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _target(path: str) -> Path:
    """The file a path designates, symbolic links followed (a dangling link: the file it names)."""
    return Path(os.path.realpath(path))


#: Paths that name an open file of this process rather than a file to replace.
_STREAM_NAMES = ("/dev/stdout", "/dev/stderr")
_STREAM_PREFIXES = ("/dev/fd/", "/proc/self/fd/", "/proc/thread-self/fd/")


def _is_stream(path: str) -> bool:
    """``/dev/stdout``, ``/dev/fd/1``, ``/proc/self/fd/3``, ...: written through even when the
    descriptor is a regular file (replacing it would leave the open descriptor on a dead file)."""
    absolute = os.path.abspath(path)
    return (absolute in _STREAM_NAMES or absolute.startswith(_STREAM_PREFIXES)) and os.path.exists(path)


def _is_regular_or_missing(target: Path) -> bool:
    try:
        return stat.S_ISREG(target.stat().st_mode)
    except FileNotFoundError:
        return True


def _probe_folder(folder: Path, output: Output) -> None:
    """Fail unless a file can be created in ``folder`` (root ignores permission bits: try it)."""
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".arm-plan-probe.")
    except OSError as exc:
        raise OutputError(f"{output.option} {output.path}: cannot create files in folder {folder}: {exc.strerror}") from None
    os.close(fd)
    os.unlink(name)


def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            return candidate
    return Path("/")


#: Fallbacks where ``os.pathconf`` cannot say: the longest file name and path, in bytes (Linux's).
NAME_MAX = 255
PATH_MAX = 4096
#: Character devices (major, minor) that refuse every write: Linux's /dev/full.
_FULL_DEVICES = ((1, 7),) if sys.platform == "linux" else ()


def _limit(folder: Path, name: str, fallback: int) -> int:
    try:
        return int(os.pathconf(folder, name))
    except (OSError, ValueError):
        return fallback


def _check_length(output: Output) -> None:
    """Refuse a file name or path longer than the file system allows, naming the limit."""
    where = f"{output.option} {output.path[:60]}{'...' if len(output.path) > 60 else ''}"
    absolute = os.path.abspath(output.path)
    existing = _nearest_existing(Path(absolute))
    folder = existing if existing.is_dir() else existing.parent
    path_max = _limit(folder, "PC_PATH_MAX", PATH_MAX)
    if len(os.fsencode(absolute)) >= path_max:
        raise OutputError(f"{where}: the path is {len(os.fsencode(absolute)):,} bytes long, over the limit {path_max - 1:,}")
    name_max = _limit(folder, "PC_NAME_MAX", NAME_MAX)
    for part in Path(absolute).parts:
        if len(os.fsencode(part)) > name_max:
            raise OutputError(f"{where}: a file name of {len(os.fsencode(part)):,} bytes is over the limit {name_max} ({part[:20]}...)")


def check_output(output: Output) -> None:
    """Check one output before any work.

    Raises:
        OutputError: the path cannot receive this output; one line names the option and path.
    """
    try:
        _check_output(output)
    except OSError as exc:  # whatever else the system says about this path: one line
        raise OutputError(f"{output.option} {output.path[:60]}: {exc.strerror or exc}") from None


def _check_output(output: Output) -> None:
    where = f"{output.option} {output.path}"
    if output.path == "":
        raise OutputError(f"{output.option}: the path is empty")
    if output.path == STDOUT:
        if output.stdout:
            return
        raise OutputError(f"{where}: '-' (standard output) is only for the JSON and CSV outputs")
    _check_length(output)
    if output.kind == "file" and _is_stream(output.path):
        if not os.access(output.path, os.W_OK):
            raise OutputError(f"{where}: permission denied")
        return  # an open descriptor (/dev/stdout, ...): written through
    target = _target(output.path)
    if output.kind == "folder":
        existing = _nearest_existing(target)
        if not existing.is_dir():
            what = "is" if existing == target else f"is inside {existing}, which is"
            raise OutputError(f"{where} {what} a file, not a folder")
        _probe_folder(existing, output)
        return
    if output.path.endswith(os.sep) or target.is_dir():
        raise OutputError(f"{where} is a folder; give a file name")
    if os.path.exists(target) and not stat.S_ISREG(target.stat().st_mode):
        mode = target.stat().st_mode
        if stat.S_ISSOCK(mode):
            raise OutputError(f"{where} is a socket, which cannot be written as a file")
        if not os.access(target, os.W_OK):
            raise OutputError(f"{where}: permission denied")
        if stat.S_ISCHR(mode) and (os.major(target.stat().st_rdev), os.minor(target.stat().st_rdev)) in _FULL_DEVICES:
            raise OutputError(f"{where}: the device refuses every write (no space left on device)")
        return  # a device or a FIFO: written through
    folder = target.parent
    if not folder.exists():
        raise OutputError(f"{where}: folder {folder} does not exist")
    if not folder.is_dir():
        raise OutputError(f"{where}: {folder} is not a folder")
    _probe_folder(folder, output)


def _identity(output: Output) -> tuple[object, ...]:
    if output.is_stdout:
        with contextlib.suppress(OSError, ValueError):
            info = os.fstat(sys.stdout.fileno())
            return (info.st_dev, info.st_ino)
        return ("stdout",)
    target = _target(output.path)
    with contextlib.suppress(OSError):
        info = target.stat()
        return (info.st_dev, info.st_ino)
    return (str(target),)


def check_outputs(outputs: Iterable[Output | None], inputs: Mapping[str, str | None] | None = None) -> None:
    """Check every output (None entries are skipped), that no two are the same file, and that
    none is one of the command's ``inputs`` (label -> path, e.g. ``{"SCENARIO": "s.toml"}``).

    Raises:
        OutputError: see :func:`check_output`; or two outputs are the same file (or both stdout);
            or an output would overwrite an input.
    """
    seen: dict[tuple[object, ...], Output] = {}
    for output in outputs:
        if output is None:
            continue
        check_output(output)
        key = _identity(output)
        if key in seen:
            first = seen[key]
            raise OutputError(f"{output.option} {output.path} is the same file as {first.option} {first.path}")
        seen[key] = output
    for label, path in (inputs or {}).items():
        if path is None or not os.path.isfile(path):
            continue
        info = os.stat(path)
        output = seen.get((info.st_dev, info.st_ino))
        if output is not None:
            raise OutputError(f"{output.option} {output.path} would overwrite the input {label} {path}")


def _encode(data: str | bytes) -> bytes:
    return data.encode("utf-8") if isinstance(data, str) else data


def _write_through(target: Path, data: bytes) -> None:
    """Open and write: appending, so that a descriptor redirected to a file keeps what is already
    there (for a device or a FIFO appending is the same as writing)."""
    sys.stdout.flush()
    try:
        fd = os.open(target, os.O_WRONLY | os.O_APPEND | os.O_NONBLOCK)
    except OSError as exc:
        if exc.errno == errno.ENXIO:  # a FIFO nobody reads: refuse rather than wait forever
            raise OSError(exc.errno, "a FIFO that no process is reading (start the reader first)") from None
        raise
    os.set_blocking(fd, True)  # opened: now write all of it, waiting for a slow reader
    with open(fd, "ab") as stream:
        stream.write(data)


def _stage(target: Path, data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``target``, with the permissions ``target`` will get."""
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    temporary = Path(name)
    try:
        with os.fdopen(fd, "wb") as stream:
            stream.write(data)
        try:
            mode = stat.S_IMODE(target.stat().st_mode)
        except FileNotFoundError:
            mode = 0o666 & ~_umask()
        os.chmod(temporary, mode)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return temporary


def write_outputs(items: Sequence[tuple[Output, str | bytes]]) -> None:
    """Write several outputs all-or-nothing (see the module docstring for the rules).

    Regular targets are staged as temporary files first; then non-regular targets are written
    through and standard output is written; only then are the staged files renamed into place.

    Raises:
        OutputError: an output could not be written; no staged file is left behind.
    """
    staged: list[tuple[Path, Path, Output]] = []
    through: list[tuple[Path, bytes, Output]] = []
    to_stdout: list[str | bytes] = []
    current: Output | None = None
    try:
        for output, data in items:
            current = output
            if output.is_stdout:
                to_stdout.append(data)
                continue
            target = _target(output.path)
            if _is_stream(output.path):
                through.append((Path(output.path), _encode(data), output))
            elif _is_regular_or_missing(target):
                staged.append((_stage(target, _encode(data)), target, output))
            else:
                through.append((target, _encode(data), output))
        for target, payload, output in through:
            current = output
            _write_through(target, payload)
        for data in to_stdout:
            if isinstance(data, str):
                sys.stdout.write(data)
            else:
                sys.stdout.flush()
                sys.stdout.buffer.write(data)
            sys.stdout.flush()
        for temporary, target, output in staged:
            current = output
            os.replace(temporary, target)
    except BrokenPipeError:
        raise  # the reader went away (`arm-plan plan --out - | head`): not an output error
    except OSError as exc:
        where = "" if current is None else f"{current.option} {current.path}: "
        raise OutputError(f"cannot write {where}{exc.strerror or exc}") from None
    finally:
        for temporary, _, _ in staged:
            temporary.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_path(path: str | Path, option: str = "output") -> Iterator[Path]:
    """Yield a temporary path to write; on success its content lands in ``path`` by the rules above.

    A regular (or missing) target is replaced by a rename; a device or FIFO is written through.

    Raises:
        OutputError: the target cannot be written (its folder does not exist, ...).
    """
    output = Output(option, str(path))
    check_output(output)
    stream = _is_stream(str(path))
    target = Path(path) if stream else _target(str(path))
    regular = not stream and _is_regular_or_missing(target)
    folder = target.parent if regular else Path(tempfile.gettempdir())
    fd, name = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=target.suffix)
    os.close(fd)
    temporary = Path(name)
    try:
        yield temporary
        if regular:
            try:
                mode = stat.S_IMODE(target.stat().st_mode)
            except FileNotFoundError:
                mode = 0o666 & ~_umask()
            os.chmod(temporary, mode)
            os.replace(temporary, target)
        else:
            _write_through(target, temporary.read_bytes())
    except OSError as exc:
        raise OutputError(f"cannot write {option} {path}: {exc.strerror or exc}") from None
    finally:
        temporary.unlink(missing_ok=True)


def atomic_write(path: str | Path, data: str | bytes, option: str = "output") -> Path:
    """Write text (UTF-8) or bytes to ``path`` by the rules above; returns the path."""
    output = Output(option, str(path))
    check_output(output)
    write_outputs([(output, data)])
    return Path(path)
