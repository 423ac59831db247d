"""Whether a file a command will write can be written, found out before the work that produces it."""

from __future__ import annotations

import os
from pathlib import Path


def unwritable(path: Path) -> str:
    """Why ``path`` cannot be written ("" if it can)."""
    folder = path.parent
    if path.is_dir():
        return "it is a folder"
    if not folder.is_dir():
        return f"no folder {folder}"
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        return "not writable"
    return ""
