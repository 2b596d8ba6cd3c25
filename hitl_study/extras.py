"""Optional parts of the install (pip "extras") and the one line that names a missing one.

The core install (study, surveys, analysis) runs without them; ``hitl_study[all]`` is what
``make demo`` installs (docs/architecture.md, "Install").
"""

from __future__ import annotations

# top-level module -> the extra that installs it
EXTRA_OF_MODULE = {
    "pybullet": "sim",
    "rtbdata": "sim",
    "trimesh": "sim",
    "fast_simplification": "sim",
    "torch": "policy",
    "diffusers": "policy",
    "zarr": "policy",
    "fpsample": "policy",
    "pygame": "gamepad",
    "ray": "ray",
    "openpyxl": "xlsx",
}


def missing_extra(exc: ModuleNotFoundError) -> str | None:
    """The one-line message for a module of an extra that is not installed (None: not one).

    Examples
    --------
    >>> missing_extra(ModuleNotFoundError("No module named 'pybullet'", name="pybullet"))
    "pybullet is not installed: this needs the 'sim' extra, pip install 'hitl_study[sim]'"
    """
    module = (exc.name or "").split(".")[0]
    extra = EXTRA_OF_MODULE.get(module)
    if extra is None:
        return None
    return f"{module} is not installed: this needs the '{extra}' extra, pip install 'hitl_study[{extra}]'"
