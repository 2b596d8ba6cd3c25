"""Decimated visual meshes of the Gen3, generated once per machine and cached.

The rtb-data meshes of the arm hold 86,948 triangles; TinyRenderer's cost grows with the triangle
count (it rasterises every triangle twice, once for the shadow map), and the arm was ~90 % of a
camera frame's cost. :func:`decimated_mesh_path` reduces each visual mesh with fast-simplification's
quadric edge collapse and writes the result to a user cache folder, keyed by the source file's
SHA-256 and the decimation parameters. Only the visual meshes are replaced; the collision
geometry stays the full mesh (:func:`hitl_study.sim.assets.fixed_gen3_urdf_text`).

Why generated and cached rather than shipped: the meshes are Kinova's (kortex_description, which
rtb-data redistributes without its licence file), so shipping derived files would mean carrying
their licence and keeping a second copy in step with the pinned rtb-data; generating them takes
~2 s per machine, and the key (source hash + parameters + fast-simplification and trimesh versions) makes a
changed source or a changed decimator produce new files instead of silently reusing old ones.

How far: the decimator stops by its error threshold, not by a triangle count. fast-simplification
stops collapsing edges once the quadric error passes ``1e-9 (iteration + 3) ** agg`` in the mesh's
squared units; with ``agg = 2`` and coordinates scaled by :data:`ERROR_SCALE` it stops near 2 mm,
which leaves 14,594 triangles (17 %), every point of them within 2.4 mm of the full surface
(sampled; tests/sim/test_meshes.py checks the camera's arm points against 3 mm).
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from importlib import metadata
from pathlib import Path

import numpy as np

#: the ways to draw the arm: the decimated meshes (the default everywhere) or rtb-data's own
ARM_MESHES = ("decimated", "full")
DEFAULT_ARM_MESHES = "decimated"

AGGRESSIVENESS = 2.0  # fast-simplification's ``agg``: how fast its error threshold grows
ERROR_SCALE = 0.4  # coordinates are multiplied by this while decimating (sets where it stops)
MIN_TRIANGLES = 100  # the target count; the error threshold stops it long before
CACHE_ENV = "HITL_STUDY_CACHE_DIR"


def check_arm_meshes(arm_meshes: str) -> str:
    """Return ``arm_meshes`` if it is one of :data:`ARM_MESHES`, else raise ``ValueError``."""
    if arm_meshes not in ARM_MESHES:
        raise ValueError(f"unknown arm_meshes {arm_meshes!r}; expected one of {', '.join(ARM_MESHES)}")
    return arm_meshes


def cache_dir() -> Path:
    """Folder of the generated meshes.

    Returns
    -------
    Path
        ``$HITL_STUDY_CACHE_DIR/meshes`` when set, else ``$XDG_CACHE_HOME/hitl_study/meshes``
        (``~/.cache/hitl_study/meshes`` without it).
    """
    root = os.environ.get(CACHE_ENV)
    if root:
        return Path(root) / "meshes"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "hitl_study" / "meshes"


@functools.lru_cache(maxsize=1)
def decimation_key() -> str:
    """The parameters and the versions of the decimator and the loader that, with the source hash,
    name a cached mesh."""
    versions = "-".join(f"{name}{metadata.version(name)}" for name in ("fast-simplification", "trimesh"))
    return f"agg{AGGRESSIVENESS}-scale{ERROR_SCALE}-min{MIN_TRIANGLES}-{versions}"


def decimate(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quadric edge-collapse decimation of one mesh (see the module notes for how far).

    Parameters
    ----------
    vertices : ndarray, (V, 3) float
        Metres.
    faces : ndarray, (F, 3) int

    Returns
    -------
    vertices : ndarray, (V', 3) float
    faces : ndarray, (F', 3) int
    """
    import fast_simplification

    v, f = fast_simplification.simplify(np.asarray(vertices, float) * ERROR_SCALE,
                                        np.asarray(faces), target_count=MIN_TRIANGLES,
                                        agg=AGGRESSIVENESS)
    return v / ERROR_SCALE, f


def load_mesh(path: Path):
    """A mesh file as a ``trimesh.Trimesh`` (duplicate STL vertices merged)."""
    import trimesh

    return trimesh.load_mesh(str(path), force="mesh")


@functools.lru_cache(maxsize=64)
def _file_digest(path: str, size: int, mtime_ns: int) -> str:
    """SHA-256 of a file, remembered per (path, size, mtime): a scene reset rebuilds the URDF."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def decimated_mesh_path(source: Path) -> Path:
    """The decimated copy of a visual mesh, generated on first use.

    Parameters
    ----------
    source : Path
        An STL file (rtb-data's).

    Returns
    -------
    Path
        A binary STL in :func:`cache_dir`, named ``<stem>-<sha256 of source, 16>-<key hash>.stl``
        (in ``$TMPDIR/hitl_study_meshes`` when the cache folder cannot be written). Written to a
        temporary name and renamed, so parallel workers never read half a file.
    """
    source = Path(source)
    stat = source.stat()
    digest = _file_digest(str(source.resolve()), stat.st_size, stat.st_mtime_ns)[:16]
    key = hashlib.sha256(decimation_key().encode()).hexdigest()[:8]
    path = cache_dir() / f"{source.stem}-{digest}-{key}.stl"
    fallback = Path(tempfile.gettempdir()) / "hitl_study_meshes" / path.name
    for done in (path, fallback):
        if done.exists():
            return done
    import trimesh

    mesh = load_mesh(source)
    vertices, faces = decimate(mesh.vertices, mesh.faces)
    data = trimesh.Trimesh(vertices, faces, process=False).export(file_type="stl")
    try:
        return _write_once(path, data)
    except OSError:  # a read-only cache folder: the temporary folder instead
        return _write_once(fallback, data)


def _write_once(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary name, so a reader never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)
    return path


def triangle_count(path: Path) -> int:
    """Triangles in a binary STL file (from its header, without loading it)."""
    with open(path, "rb") as fh:
        fh.seek(80)
        return int(np.frombuffer(fh.read(4), dtype="<u4")[0])
