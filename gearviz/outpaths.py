"""Output paths of the command line, checked before any work starts (a one-line error, not a traceback)."""

from __future__ import annotations

import os
from pathlib import Path

from .errors import InputError, excerpt

__all__ = ["check_out_file", "check_out_dir"]


def _check_out_path(text: str, field: str) -> Path:
    if not isinstance(text, str) or not text.strip():
        raise InputError(field, "needs a path, got an empty one")
    if "\x00" in text:
        raise InputError(field, "a path cannot hold a NUL character")
    path = Path(text)
    try:
        name_max = os.pathconf(path.parent if str(path.parent) else ".", "PC_NAME_MAX")
    except OSError:
        name_max = 255
    if any(len(os.fsencode(part)) > name_max for part in path.parts):
        raise InputError(field, f"a name in {excerpt(text)} is longer than {name_max} bytes")
    if len(os.fsencode(text)) > 4000:
        raise InputError(field, f"the path {excerpt(text)} is too long")
    return path


def _writable_parent(path: Path, field: str) -> None:
    parent = path.parent
    for up in (parent, *parent.parents):
        if up.exists():
            if not up.is_dir():
                raise InputError(field, f"{up} is a file, so {path} cannot be created")
            break
    if not parent.exists():
        raise InputError(field, f"the folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(field, f"the folder {parent} is not writable")


def check_out_file(text: str, suffix: str, field: str = "--out") -> Path:
    """The output file ``text`` (``suffix`` added when missing), or :class:`InputError` before any work."""
    path = _check_out_path(text, field)
    if path.is_dir() or text.endswith(("/", os.sep)):
        raise InputError(field, f"{text} is a folder; give a file name such as {Path(text) / ('out' + suffix)}")
    if path.suffix != suffix:
        path = path.with_name(path.name + suffix)
    if path.name.startswith(".") and path.stem in ("", "."):
        raise InputError(field, f"{excerpt(text)} is not a file name")
    _writable_parent(path, field)
    if path.exists() and not os.access(path, os.W_OK):
        raise InputError(field, f"{path} exists and is not writable")
    return path


def check_out_dir(text: str, force: bool = False, field: str = "--out") -> Path:
    """The output folder ``text``: new, or empty, or (with ``force``) any writable folder."""
    path = _check_out_path(text, field)
    if path.exists():
        if not path.is_dir():
            raise InputError(field, f"{path} exists and is a file; give a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise InputError(field, f"the folder {path} is not writable")
        if not force and any(path.iterdir()):
            raise InputError(field, f"the folder {path} is not empty; give a new or empty folder, or --force to "
                                    "write into it")
        return path
    _writable_parent(path, field)
    return path
