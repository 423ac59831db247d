"""Tables derived from the configuration, kept on disk between runs (pure, no rclpy).

Some start-up work is the same every time for the same configuration: the chambers' solve
brackets, the simulated print's fast-path tables, the gesture library's solved oppositions, the
planner's slope tables. Each costs a tenth of a second or more, in every process that starts.
:func:`cached_arrays` computes such a table once and keeps it as an ``.npz`` file, named by a
digest of everything it is computed from:

* the inputs, as the caller passes them (any picklable objects: the model, the kinematics, the
  settings). They are pickled only to be hashed, never stored or loaded;
* the source of every ``osor_*`` package, so a changed computation never reads an old table.

So a file is only ever read for the very inputs and code that wrote it; a changed configuration
or calibration simply writes a new one. Reading never unpickles (``allow_pickle=False``), a file
that cannot be read is computed again and replaced, and a folder that cannot be written leaves the
result uncached: the cache only saves time, it never decides a value.

The folder is ``$OSOR_CACHE_DIR`` if set (empty: no cache), else ``$XDG_CACHE_HOME/osor`` or
``~/.cache/osor``. Its files may be deleted at any time.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import tempfile
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

CACHE_DIR_ENV = "OSOR_CACHE_DIR"
#: The packages whose source is part of every key.
SOURCE_PACKAGES_PREFIX = "osor_"


def cache_dir() -> Path | None:
    """Where tables are kept, or None when caching is off (``OSOR_CACHE_DIR`` set empty)."""
    override = os.environ.get(CACHE_DIR_ENV)
    if override is not None:
        return Path(override) if override else None
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "osor"


@functools.cache
def source_digest() -> str:
    """Digest of every ``.py`` file of the installed ``osor_*`` packages, by path and content."""
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for package in sorted(p for p in root.iterdir() if p.is_dir() and p.name.startswith(SOURCE_PACKAGES_PREFIX)):
        for path in sorted(package.rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def table_key(name: str, *inputs: object) -> str:
    """The digest naming ``name``'s table for these inputs and this code."""
    digest = hashlib.sha256(name.encode())
    digest.update(source_digest().encode())
    digest.update(pickle.dumps(inputs, protocol=pickle.HIGHEST_PROTOCOL))
    return digest.hexdigest()[:40]


def cached_arrays(
    name: str, inputs: tuple[object, ...], compute: Callable[[], Mapping[str, np.ndarray]]
) -> dict[str, np.ndarray]:
    """``compute()``'s arrays, read from the cache if it holds them for ``inputs``, else computed
    and stored. ``compute`` must depend on nothing but ``inputs`` (and the code)."""
    folder = cache_dir()
    if folder is None:
        return dict(compute())
    path = folder / f"{name}-{table_key(name, *inputs)}.npz"
    try:
        with np.load(path, allow_pickle=False) as stored:
            return {key: stored[key] for key in stored.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):  # not there yet, or not whole: compute again
        pass
    arrays = {key: np.asarray(value) for key, value in compute().items()}
    _store(path, arrays)
    return arrays


def _store(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """Write atomically (another process may read or write the same table meanwhile); a folder
    that cannot be written leaves the table uncached."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".npz")
    except OSError:
        return
    try:
        with os.fdopen(handle, "wb") as file:
            np.savez(file, **arrays)
        os.replace(temporary, path)
    except OSError:
        Path(temporary).unlink(missing_ok=True)
