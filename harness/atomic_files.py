"""Crash-safe file writes: a reader, or a sweep killed with -9, sees the old file or the
new one, never a half-written one."""

import os
from pathlib import Path


def atomic_write(path: Path, data: bytes | bytearray | memoryview) -> None:
    """Writes data to a temporary file beside path, syncs it, then renames it over path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(temporary, "wb") as file:
            file.write(data)
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
