"""Integrity of a demonstration dataset: a SHA-256 per array, written with it and verified on load.

zarr reads a missing chunk file as the array's fill value, so a deleted chunk would silently train
a policy on zeros; a damaged chunk fails deep inside a codec. The writer therefore records, in the
group attribute ``checksums``, the SHA-256 of each array's values (its C-order bytes) and the
loader recomputes them, so either defect is one line naming the array (docs/policy.md).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import zarr

from hitl_study.errors import UserInputError
from hitl_study.policy import keys as K

BLOCK_BYTES = 64 * 2**20  # arrays are hashed in blocks of about this size, whatever their length


class ArrayDigests:
    """Running SHA-256 per array, fed with the blocks the writer appends along the step axis."""

    def __init__(self) -> None:
        self._digests: dict[str, "hashlib._Hash"] = {}

    def update(self, name: str, values: np.ndarray) -> None:
        # appending along axis 0 of C-order blocks gives the C-order bytes of the whole array
        self._digests.setdefault(name, hashlib.sha256()).update(np.ascontiguousarray(values).tobytes())

    def hexdigests(self) -> dict[str, str]:
        return {name: digest.hexdigest() for name, digest in sorted(self._digests.items())}


def array_sha256(array: zarr.Array) -> str:
    """SHA-256 of an array's values, read block by block along its first axis."""
    digest = hashlib.sha256()
    if array.ndim == 0 or array.shape[0] == 0:
        digest.update(np.ascontiguousarray(array[...]).tobytes())
        return digest.hexdigest()
    row_bytes = max(1, array.nbytes // array.shape[0])
    step = max(1, array.chunks[0] * max(1, BLOCK_BYTES // (row_bytes * array.chunks[0])))
    for start in range(0, array.shape[0], step):
        digest.update(np.ascontiguousarray(array[start:start + step]).tobytes())
    return digest.hexdigest()


def stored_arrays(root: zarr.Group) -> dict[str, zarr.Array]:
    """Every array of the dataset by its path (``data/point_cloud``, ``meta/episode_ends`` ...)."""
    return {name: member for name, member in root.members(max_depth=None)
            if isinstance(member, zarr.Array)}


def verify_checksums(root: zarr.Group, path: Path, expected: object) -> None:
    """Recompute every array's SHA-256 and compare with the ``checksums`` attribute.

    Raises
    ------
    UserInputError
        The attribute is missing or malformed, an array is missing or unlisted, cannot be read
        (a damaged chunk), or its values differ (a deleted or altered chunk).
    """
    if not isinstance(expected, dict) or not all(isinstance(v, str) for v in expected.values()):
        raise UserInputError("has no per-array checksums (attribute 'checksums')", path=path)
    arrays = stored_arrays(root)
    unlisted = sorted(set(arrays) - set(expected))
    if unlisted:
        raise UserInputError(f"array {unlisted[0]} has no checksum (added after writing?)", path=path)
    for name in sorted(expected):
        if name not in arrays:
            raise UserInputError(f"array {name} is missing", path=path)
        try:
            actual = array_sha256(arrays[name])
        except Exception as exc:  # noqa: BLE001 - codecs raise many types for a damaged chunk
            raise UserInputError(f"array {name} cannot be read (a damaged chunk: "
                                 f"{type(exc).__name__})", path=path) from None
        if actual != expected[name]:
            raise UserInputError(f"array {name} fails its SHA-256 check (a chunk was deleted or "
                                 "altered after writing)", path=path)
