"""Files written whole or not at all: under a temporary name beside the final one, renamed
when complete, so that a crash or Ctrl-C never leaves a file cut short under its final name
(a reader sees the previous version, or none)."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path


@contextlib.contextmanager
def written_whole(path):
    """A temporary path to write ``path``'s content to; renamed to ``path`` when the block
    ends, removed if it raises. The name holds the process id: two processes that write the
    same file do not share it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.part")
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    tmp.replace(path)
