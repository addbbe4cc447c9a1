"""Writing a command's output files whole or not at all."""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterator

WRITING: set[str] = set()
"""The partial files being written now: a signal handler that ends the
process at once (chain-bag's) removes them with :func:`remove_partials`."""


def remove_partials() -> None:
    for partial in list(WRITING):
        with contextlib.suppress(OSError):
            os.unlink(partial)


@contextlib.contextmanager
def output_file(path: str) -> Iterator[str]:
    """A name to write ``path`` under: a partial file beside it, moved onto
    ``path`` when the block ends without error and removed otherwise, so
    that a full disk or a failed plot leaves no truncated file that looks
    whole.  A path that is not a regular file (``/dev/stdout``) is written
    directly.  A write error names ``path``."""
    try:
        special = not stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        special = False
    folder, name = os.path.split(path)
    stem, ext = os.path.splitext(name)
    # The extension stays last: matplotlib takes the format from it.
    partial = path if special else os.path.join(folder, f".{stem}.partial{ext}")
    if not special:
        WRITING.add(partial)
    try:
        yield partial
        if not special:
            os.replace(partial, path)
    except BaseException as exc:
        if not special:
            with contextlib.suppress(OSError):
                os.unlink(partial)
        if isinstance(exc, OSError):
            raise OSError(exc.errno, exc.strerror, path) from None
        raise
    finally:
        WRITING.discard(partial)
