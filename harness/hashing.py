"""Content hashes of files: what identifies a core binary, a config, an imported mesh."""

import hashlib
from pathlib import Path


def sha256_file(path: Path, extra: bytes = b"") -> str:
    """sha256 of a file's bytes (and of extra after them), lowercase hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for chunk in iter(lambda: file.read(1 << 22), b""):
            digest.update(chunk)
    digest.update(extra)
    return digest.hexdigest()
