"""Robot description: the rtb-data Gen3 URDF with its mesh names fixed, plus a generated gripper.

rtb-data 1.1.0 ships the Kinova Gen3 meshes as lowercase ``7dof/meshes/*.STL`` files, while its
``GEN3_URDF_V12.urdf`` names ``package://kortex_description/arms/gen3/meshes/<CamelCase>.STL`` files
that do not exist in the wheel. :func:`robot_urdf_path` rewrites those names to absolute paths of the
installed files and appends a parallel two-finger gripper (Robotiq 2F-85-like, 85 mm stroke), a tool
centre point link and a small "forearm marker" band behind the gripper, then caches the result. The
visual meshes are the decimated copies of :mod:`hitl_study.sim.meshes` unless the full ones are
asked for; the collision meshes are always rtb-data's own.
"""

from __future__ import annotations

import hashlib
import re
import tempfile
from importlib import resources
from pathlib import Path

from hitl_study.sim import meshes

# URDF mesh stem -> file in rtbdata/xacro/kortex_description/arms/gen3/7dof/meshes/
MESH_FILES = {
    "base_link": "base_link.STL",
    "Shoulder_Link": "shoulder_link.STL",
    "HalfArm1_Link": "half_arm_1_link.STL",
    "HalfArm2_Link": "half_arm_2_link.STL",
    "ForeArm_Link": "forearm_link.STL",
    "SphericalWrist1_Link": "spherical_wrist_1_link.STL",
    "SphericalWrist2_Link": "spherical_wrist_2_link.STL",
    "Bracelet_Link": "bracelet_with_vision_link.STL",
}

GEN3_DIR = ("xacro", "kortex_description", "arms", "gen3", "7dof")

# Gripper geometry (metres, kilograms), tool frame: z out of the flange, fingers slide along y.
PALM_SIZE = (0.045, 0.09, 0.06)  # x, y, z; the palm body between flange and fingers
COUPLING_LENGTH = 0.02  # flange adapter
FINGER_SIZE = (0.02, 0.012, 0.05)  # x (width across), y (thickness), z (length)
FINGER_TRAVEL = 0.0425  # each finger, so 85 mm between the pads fully open
FINGER_MASS = 0.08
PALM_MASS = 0.8
MARKER_RADIUS = 0.052
MARKER_LENGTH = 0.02
MARKER_OFFSET = -0.035  # along tool z from the flange: on the bracelet, just behind the gripper
TCP_OFFSET = COUPLING_LENGTH + PALM_SIZE[2] + 0.8 * FINGER_SIZE[2]  # between the finger pads

GRIPPER_LINKS = ("gripper_coupling", "gripper_palm", "left_finger", "right_finger")
FINGER_JOINTS = ("left_finger_joint", "right_finger_joint")
MARKER_LINK = "forearm_marker"
TCP_LINK = "tool_center_point"
EE_FLANGE_LINK = "EndEffector_Link"


def gen3_dir() -> Path:
    """Installed ``.../kortex_description/arms/gen3/7dof`` folder of rtb-data.

    Returns
    -------
    Path
        Folder holding ``urdf/GEN3_URDF_V12.urdf`` and ``meshes/*.STL``.
    """
    root = resources.files("rtbdata")
    return Path(str(root.joinpath(*GEN3_DIR)))


def _box_inertia(mass: float, size: tuple[float, float, float]) -> str:
    x, y, z = size
    ixx = mass * (y * y + z * z) / 12
    iyy = mass * (x * x + z * z) / 12
    izz = mass * (x * x + y * y) / 12
    return f'<inertia ixx="{ixx:.3e}" ixy="0" ixz="0" iyy="{iyy:.3e}" iyz="0" izz="{izz:.3e}"/>'


def _box_link(name: str, size, mass: float, rgba: str, origin_z: float = 0.0) -> str:
    s = " ".join(f"{v:.4f}" for v in size)
    return f"""
  <link name="{name}">
    <inertial><origin xyz="0 0 {origin_z:.4f}"/><mass value="{mass}"/>{_box_inertia(mass, size)}</inertial>
    <visual><origin xyz="0 0 {origin_z:.4f}"/><geometry><box size="{s}"/></geometry>
      <material name="{name}_mat"><color rgba="{rgba}"/></material></visual>
    <collision><origin xyz="0 0 {origin_z:.4f}"/><geometry><box size="{s}"/></geometry></collision>
  </link>"""


def gripper_urdf_fragment() -> str:
    """URDF links and joints of the gripper, marker and TCP, attached to ``EndEffector_Link``.

    Returns
    -------
    str
        XML to insert before ``</robot>``.

    Notes
    -----
    Each finger is a prismatic joint along the tool y axis, 0 (closed, pads touching) to
    ``FINGER_TRAVEL`` (open). The marker is visual only (no collision), so it never changes contacts.
    """
    coupling = (0.07, 0.07, COUPLING_LENGTH)
    half_pad = FINGER_SIZE[1] / 2
    parts = [
        _box_link("gripper_coupling", coupling, 0.1, "0.15 0.15 0.15 1", COUPLING_LENGTH / 2),
        _box_link("gripper_palm", PALM_SIZE, PALM_MASS, "0.2 0.2 0.2 1", PALM_SIZE[2] / 2),
        _box_link("left_finger", FINGER_SIZE, FINGER_MASS, "0.1 0.1 0.1 1", FINGER_SIZE[2] / 2),
        _box_link("right_finger", FINGER_SIZE, FINGER_MASS, "0.1 0.1 0.1 1", FINGER_SIZE[2] / 2),
        f"""
  <joint name="gripper_coupling_joint" type="fixed">
    <parent link="{EE_FLANGE_LINK}"/><child link="gripper_coupling"/><origin xyz="0 0 0"/>
  </joint>
  <joint name="gripper_palm_joint" type="fixed">
    <parent link="gripper_coupling"/><child link="gripper_palm"/>
    <origin xyz="0 0 {COUPLING_LENGTH:.4f}"/>
  </joint>
  <joint name="{FINGER_JOINTS[0]}" type="prismatic">
    <parent link="gripper_palm"/><child link="left_finger"/>
    <origin xyz="0 {half_pad:.4f} {PALM_SIZE[2]:.4f}"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="{FINGER_TRAVEL}" effort="100" velocity="0.2"/>
  </joint>
  <joint name="{FINGER_JOINTS[1]}" type="prismatic">
    <parent link="gripper_palm"/><child link="right_finger"/>
    <origin xyz="0 {-half_pad:.4f} {PALM_SIZE[2]:.4f}"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="{FINGER_TRAVEL}" effort="100" velocity="0.2"/>
  </joint>
  <link name="{MARKER_LINK}">
    <inertial><mass value="0.001"/><inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial>
    <visual><geometry><cylinder radius="{MARKER_RADIUS}" length="{MARKER_LENGTH}"/></geometry>
      <material name="marker_mat"><color rgba="1.0 0.45 0.0 1"/></material></visual>
  </link>
  <joint name="forearm_marker_joint" type="fixed">
    <parent link="{EE_FLANGE_LINK}"/><child link="{MARKER_LINK}"/>
    <origin xyz="0 0 {MARKER_OFFSET:.4f}"/>
  </joint>
  <link name="{TCP_LINK}">
    <inertial><mass value="0.001"/><inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial>
  </link>
  <joint name="tool_center_point_joint" type="fixed">
    <parent link="{EE_FLANGE_LINK}"/><child link="{TCP_LINK}"/>
    <origin xyz="0 0 {TCP_OFFSET:.4f}"/>
  </joint>
""",
    ]
    return "".join(parts)


def _visual_meshes(text: str, arm_meshes: str) -> str:
    """Point each ``<visual>`` mesh at its decimated copy (``arm_meshes="decimated"``)."""
    if meshes.check_arm_meshes(arm_meshes) == "full":
        return text

    def visual(block: re.Match) -> str:
        return re.sub(r'filename="([^"]+\.STL)"',
                      lambda m: f'filename="{meshes.decimated_mesh_path(Path(m.group(1)))}"',
                      block.group(0))

    return re.sub(r"<visual>.*?</visual>", visual, text, flags=re.S)


def fixed_gen3_urdf_text(with_gripper: bool = True, arm_meshes: str = meshes.DEFAULT_ARM_MESHES) -> str:
    """The Gen3 URDF text with absolute mesh paths (and the gripper appended).

    Parameters
    ----------
    with_gripper : bool
        Append :func:`gripper_urdf_fragment`.
    arm_meshes : {"decimated", "full"}
        Visual meshes: the decimated copies (generated on first use) or rtb-data's. Collision
        meshes are rtb-data's either way.

    Returns
    -------
    str
        URDF XML.
    """
    folder = gen3_dir()
    text = (folder / "urdf" / "GEN3_URDF_V12.urdf").read_text()

    def replace(match: re.Match) -> str:
        stem = match.group(1)
        return f'filename="{folder / "meshes" / MESH_FILES[stem]}"'

    text = re.sub(r'filename="package://[^"]*/([A-Za-z0-9_]+)\.STL"', replace, text)
    text = _visual_meshes(text, arm_meshes)
    # The URDF's EndEffector_Link has no inertial block; PyBullet would warn and give it 1 kg.
    text = text.replace(
        '<link name="EndEffector_Link" />',
        '<link name="EndEffector_Link"><inertial><mass value="0.001"/>'
        '<inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial></link>',
    )
    if with_gripper:
        text = text.replace("</robot>", gripper_urdf_fragment() + "\n</robot>")
    return text


def robot_urdf_path(with_gripper: bool = True, arm_meshes: str = meshes.DEFAULT_ARM_MESHES) -> Path:
    """Write (once) and return the fixed URDF in a cache folder keyed by its content.

    Parameters
    ----------
    with_gripper : bool
        Include the gripper, TCP and marker links.
    arm_meshes : {"decimated", "full"}
        See :func:`fixed_gen3_urdf_text`.

    Returns
    -------
    Path
        A URDF file PyBullet can load.
    """
    text = fixed_gen3_urdf_text(with_gripper, arm_meshes)
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    cache = Path(tempfile.gettempdir()) / "hitl_study_urdf"
    cache.mkdir(parents=True, exist_ok=True)
    kind = "gripper" if with_gripper else "arm"
    path = cache / f"gen3_{kind}_{arm_meshes}_{digest}.urdf"
    if not path.exists():
        tmp = path.with_suffix(f".{digest}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path
