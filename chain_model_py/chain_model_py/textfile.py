"""Reading a small text file that a user or a client names: bounded in size,
never blocking, strict about its encoding.

Parameter files and efficiency maps are read on the node's executor thread
(a parameter change names a new map), so a FIFO with no writer, a device
that never ends or a multi-gigabyte file must be refused, not read.
"""

from __future__ import annotations

import os
import stat

MAX_TEXT_FILE_BYTES = 1 << 20
"""Largest parameter file or efficiency map read, bytes (1 MiB: the shipped
parameter file is 3 kB, a 100 x 100 map about 100 kB)."""


class TextFileError(ValueError):
    """The file cannot be used; the message names the path and the cause, in one line."""


def read_text(path: str, what: str, limit_bytes: int = MAX_TEXT_FILE_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` (``what`` names it in errors).

    Raises TextFileError for a missing or unreadable path, anything but a
    regular file (directory, FIFO, device, socket), a file over
    ``limit_bytes`` and bytes that are not UTF-8.
    """
    try:
        # O_NONBLOCK: opening a FIFO that has no writer returns at once
        # instead of waiting for one; fstat then refuses it.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise TextFileError(f"{_shown(path)}: no such {what}") from None
    except (OSError, ValueError) as exc:
        raise TextFileError(f"{_shown(path)}: cannot read {what}: {_cause(exc)}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = "a directory" if stat.S_ISDIR(info.st_mode) else "not a regular file"
            raise TextFileError(f"{_shown(path)}: cannot read {what}: {kind}")
        if info.st_size > limit_bytes:
            raise TextFileError(f"{_shown(path)}: {what} is {info.st_size} bytes, over the limit of {limit_bytes}")
        chunks: list[bytes] = []
        size = 0
        # A file that grows while being read is held to the same limit.
        while size <= limit_bytes:
            chunk = os.read(fd, limit_bytes + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > limit_bytes:
            raise TextFileError(f"{_shown(path)}: {what} is over the limit of {limit_bytes} bytes")
    except OSError as exc:
        raise TextFileError(f"{_shown(path)}: cannot read {what}: {_cause(exc)}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise TextFileError(f"{_shown(path)}: {what} is not UTF-8 text (byte {exc.start}, line {line})") from None


def _cause(exc: BaseException) -> str:
    return getattr(exc, "strerror", None) or str(exc).splitlines()[0]


def _shown(path: str, limit: int = 200) -> str:
    """A path as it goes into a one-line message: a huge one is cut."""
    text = path.replace("\n", "\\n")
    return text if len(text) <= limit else text[:limit] + "..."
