"""Reading input files with one-line errors, and writing output without leaving half-written files behind."""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from kickverify.errors import OutputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def read_toml(path: str | os.PathLike, error: type, what: str) -> dict:
    """The TOML file ``path`` as a dict; ``error`` (a KickverifyError class) with one line naming
    the problem when it is missing, a directory, unreadable or malformed (``what``: the kind of
    file, for the message)."""
    path = Path(path)
    if not path.exists():
        raise error(f"{what} file {path} not found; give the path of a {what} TOML file")
    if path.is_dir():
        raise error(f"{what} file {path} is a directory: give the path of a {what} TOML file")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: malformed TOML ({exc}); fix the syntax") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read ({exc})") from None


def check_writable_dir(out: str | os.PathLike) -> Path:
    """The directory ``out`` can be created or replaced; raises OutputError otherwise."""
    out = Path(out)
    parent = out.resolve().parent
    if out.exists() and not out.is_dir():
        raise OutputError(f"output {out} exists and is not a directory; choose another --out")
    if not parent.exists():
        raise OutputError(f"cannot write {out}: its parent {parent} does not exist; create it or choose another --out")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write {out}: {parent} is not writable; choose another --out")
    return out


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def staged_dir(out: str | os.PathLike):
    """Yield a temporary directory beside ``out``; on success it replaces ``out`` in one rename,
    on failure it is removed and ``out`` is left as it was."""
    out = check_writable_dir(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.resolve().parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700; give the directory the usual mode
    old = None
    if out.exists():
        old = out.resolve().parent / f".{out.name}.old.{os.getpid()}"
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def check_writable_file(path: str | os.PathLike) -> Path:
    path = Path(path)
    parent = path.resolve().parent
    if path.is_dir():
        raise OutputError(f"output {path} is a directory; give a file name")
    if not parent.exists():
        raise OutputError(f"cannot write {path}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write {path}: {parent} is not writable")
    return path


def _temporary_prefix(path: Path) -> str:
    return f".{path.name}."


def leftover_temporaries(path: str | os.PathLike) -> list[Path]:
    """The temporary files a :func:`write_atomic` of ``path`` that was killed before its rename
    left beside it (never renamed, so never read)."""
    path = Path(path)
    return sorted(path.parent.glob(_temporary_prefix(path) + "*"))


def write_atomic(path: str | os.PathLike, data: bytes | str) -> None:
    """Write a file via a temporary file and a rename."""
    path = check_writable_file(path)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(prefix=_temporary_prefix(path), dir=path.resolve().parent)
    try:
        with os.fdopen(fd, mode) as fh:
            fh.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
