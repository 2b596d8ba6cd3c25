"""The PyBullet simulation: world, Gen3 robot + gripper, camera, tasks.

PyBullet prints its build time on stderr when first imported; that line would land in every CLI
command's output (and break one-line error messages), so the first import happens here with stderr
silenced at the file-descriptor level (the message comes from C code).
"""

from __future__ import annotations

import os
import sys


def _import_pybullet_quietly() -> None:
    if "pybullet" in sys.modules:
        return
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real stderr (embedded, captured)
        import pybullet  # noqa: F401
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        import pybullet  # noqa: F401
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


_import_pybullet_quietly()
