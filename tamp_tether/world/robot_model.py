"""Robot model folders (``robots/<name>/``): URDF text plus ``robot.yaml`` metadata."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from tamp_tether.errors import RobotModelError

#: The robots/ folder of a source checkout (editable install).
_CHECKOUT_ROBOTS = Path(__file__).resolve().parents[2] / "robots"


def robot_search_path() -> list[Path]:
    """Folders searched for robot model names: ``$TAMP_TETHER_ROBOTS`` (os.pathsep
    separated), then the ``robots/`` folder of the source checkout."""
    env = os.environ.get("TAMP_TETHER_ROBOTS", "")
    paths = [Path(p) for p in env.split(os.pathsep) if p]
    return [*paths, _CHECKOUT_ROBOTS]


@dataclass(frozen=True)
class ArmInfo:
    side: str
    joints: tuple[str, ...]
    tcp: str
    hand_link: str


@dataclass(frozen=True)
class RobotModel:
    """One robot model: its URDF (for the chosen end effector) and metadata.

    Attributes:
        name: Model name (folder name).
        urdf_path: The URDF file.
        urdf: Parsed URDF XML root.
        root_link: The link fixed to the world at the base pose.
        arms: Arm chains by side (``rarm``, ``larm``).
        home: Home joint values [rad] by joint name (missing joints are 0).
        end_effector: ``gripper`` or ``suction``.
        ee_params: End-effector numbers from ``robot.yaml`` [m].
        accel_limits: Joint acceleration limits [rad/s^2] by joint name.
    """

    name: str
    urdf_path: Path
    urdf: ET.Element
    root_link: str
    arms: dict[str, ArmInfo]
    torso_joints: tuple[str, ...]
    home: dict[str, float]
    end_effector: str
    ee_params: dict[str, float]
    accel_limits: dict[str, float]


def _meta(folder: Path) -> dict[str, Any]:
    f = folder / "robot.yaml"
    if not f.is_file():
        raise RobotModelError(f"{folder}: no robot.yaml describing arms, TCP frames and home")
    try:
        return yaml.safe_load(f.read_text()) or {}
    except yaml.YAMLError as exc:
        raise RobotModelError(f"{f}: invalid YAML ({exc})") from None


def load_robot_model(model: str, end_effector: str) -> RobotModel:
    """Find and read a robot model by folder name or path.

    Args:
        model: A folder name under the robot search path, or a path to a folder or
            to a URDF inside a folder holding ``robot.yaml``.
        end_effector: ``gripper`` or ``suction``.
    """
    p = Path(model)
    if p.suffix == ".urdf":
        folder, urdf_path = p.parent, p
    elif p.is_absolute() or "/" in model:
        folder, urdf_path = p, None
    else:
        found = [d / model for d in robot_search_path() if (d / model).is_dir()]
        if not found:
            avail = sorted({c.name for d in robot_search_path() if d.is_dir()
                            for c in d.iterdir() if (c / "robot.yaml").is_file()})
            raise RobotModelError(
                f"robot model {model!r} not found (available: {', '.join(avail) or 'none'}; "
                "set TAMP_TETHER_ROBOTS to add folders)")
        folder, urdf_path = found[0], None
    meta = _meta(folder)
    if urdf_path is None:
        files = meta.get("urdf", {})
        if end_effector not in files:
            raise RobotModelError(f"{folder}/robot.yaml: urdf: no entry for end effector "
                                  f"{end_effector!r} (has: {', '.join(files)})")
        urdf_path = folder / files[end_effector]
    if not urdf_path.is_file():
        raise RobotModelError(f"URDF not found: {urdf_path}")
    try:
        root = ET.fromstring(urdf_path.read_text())
    except ET.ParseError as exc:
        raise RobotModelError(f"{urdf_path}: not valid XML ({exc})") from None
    accel = {}
    for j in root.iter("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None:
            a = lim.get("acceleration")
            if a is None:
                raise RobotModelError(f"{urdf_path}: joint {j.get('name')}: <limit> has no "
                                      "acceleration attribute [rad/s^2]")
            accel[j.get("name")] = float(a)
    arms = {side: ArmInfo(side, tuple(a["joints"]), a["tcp"], a["hand_link"])
            for side, a in meta["arms"].items()}
    return RobotModel(
        name=meta.get("name", folder.name), urdf_path=urdf_path, urdf=root,
        root_link=meta["root_link"], arms=arms,
        torso_joints=tuple(meta.get("torso_joints", ())),
        home={k: float(v) for k, v in meta.get("home", {}).items()},
        end_effector=end_effector,
        ee_params={k: float(v) for k, v in meta.get(end_effector, {}).items()},
        accel_limits=accel,
    )
