"""The one way mjland writes a file: whole or not at all, with the user's umask.

Every writer (checkpoints, replay buffers, reports, cards, PNGs, videos) writes into a temporary
file in the target's folder, flushes it to disk and renames it over the target, so a crash or
a full disk never leaves a truncated file where a good one was expected.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

TEMPORARY = ".tmp"  # marks a file being written: .<name>.<random>.tmp<suffix>


class WriteError(OSError):
    """A file mjland could not write (a full disk, no permission); the target is unchanged."""


def _file_mode() -> int:
    # mkstemp creates files 0600; a finished file gets what open() would give it.
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yields a temporary path beside `path`; when the block succeeds it replaces `path`.

    The temporary file keeps the target's suffix (writers that infer the format from it, such
    as imageio and matplotlib, still do) and is removed if the block fails. Parent folders are
    created. An OSError on the way (a full disk) becomes a WriteError naming the target.
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        handle, name = tempfile.mkstemp(
            dir=target.parent, prefix=f".{target.name}.", suffix=f"{TEMPORARY}{target.suffix}"
        )
        os.close(handle)
    except OSError as error:
        raise WriteError(f"cannot write {target}: {error.strerror or error}") from error
    temporary = Path(name)
    try:
        yield temporary
        with open(temporary, "rb+") as written:
            os.fsync(written.fileno())
        os.chmod(temporary, _file_mode())
        os.replace(temporary, target)
    except OSError as error:
        if isinstance(error, WriteError):
            raise
        raise WriteError(f"cannot write {target}: {error.strerror or error}") from error
    finally:
        temporary.unlink(missing_ok=True)


def remove_leftovers(folder: str | os.PathLike[str]) -> list[Path]:
    """Removes the temporary files a killed writer left in a folder; returns what it removed."""
    leftovers = [p for p in Path(folder).glob(f".*{TEMPORARY}*") if p.is_file()]
    for path in leftovers:
        path.unlink(missing_ok=True)
    return leftovers


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Writes a text file atomically (see atomic_path); returns its path."""
    with atomic_path(path) as temporary:
        temporary.write_text(text)
    return Path(path)
