"""A command's output directory: checked before the command runs, cleaned up if it fails.

`check_output_dir` rejects an `--out` that names a file or cannot be created,
before any work is done. `output_guard` removes, when the command fails,
everything the failed run wrote: the directory itself if the run created it,
else the files and directories it added or changed, so nothing left in `--out`
can be taken for the failed run's output (files of an earlier run that the
failed run did not touch stay as they were).
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

from drake_dcm.validation import ConfigError, show
from drake_dcm.yaml_input import check_path_text


def check_output_dir(out: str | Path, name: str = "--out") -> Path:
    """`out` as a Path if it is or can be created as a writable directory."""
    path = Path(check_path_text(name, str(out)))
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{name} = {show(str(out))}: is a file, must be a directory")
    parent = path
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError(f"{name} = {show(str(out))}: cannot be created: {str(parent)!r} is a "
                          "file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"{name} = {show(str(out))}: cannot be created or written: "
                          f"{str(parent)!r} is not writable")
    return path


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """(mtime, size) of every file and directory under `root`, by relative path."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for entry in (*dirnames, *filenames):
            p = Path(dirpath, entry)
            with contextlib.suppress(OSError):
                st = p.lstat()
                out[str(p.relative_to(root))] = (st.st_mtime_ns, st.st_size)
    return out


@contextlib.contextmanager
def output_guard(out: str | Path | None) -> Iterator[None]:
    """Run the body; if it raises, remove what it wrote into `out` (then re-raise)."""
    if out is None:
        yield
        return
    root = Path(out)
    top = root  # the outermost directory the run may create
    while not top.parent.exists() and top.parent != top:
        top = top.parent
    before = _snapshot(root) if root.is_dir() else None
    try:
        yield
    except BaseException:
        if before is None:
            if top.exists():
                shutil.rmtree(top, ignore_errors=True)
        else:
            _remove_new_entries(root, before)
        raise


def _remove_new_entries(root: Path, before: dict[str, tuple[int, int]]) -> None:
    """Remove the files under `root` that are not in `before` or changed since, then the
    directories that are new and left empty."""
    after = _snapshot(root)
    changed = [rel for rel, stat in after.items() if before.get(rel) != stat]
    for rel in sorted(changed, key=lambda r: r.count(os.sep), reverse=True):
        p = root / rel
        with contextlib.suppress(OSError):
            if p.is_dir() and not p.is_symlink():
                if rel not in before:
                    shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink()
