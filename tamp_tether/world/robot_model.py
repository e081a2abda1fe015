"""Robot model folders (``robots/<name>/``): URDF text plus ``robot.yaml`` metadata.

A model folder is validated when it is loaded, so a broken one is bad input (one
line naming the file, the key or element and what was expected) and never a crash
deeper in the world model: ``robot.yaml`` has the keys below with the right types;
each URDF is a text file of at most :data:`MAX_URDF_BYTES` inside the folder, a
``<robot>`` whose joints are revolute, prismatic or fixed with finite limits, whose
collision geometry is boxes, cylinders, spheres or capsules, that names every link
and joint ``robot.yaml`` uses, and that Pinocchio builds.

``robot.yaml``::

    name: nextage                 # optional, default: the folder name
    urdf: {gripper: robot.urdf, suction: robot_suction.urdf}
    srdf: {gripper: robot.srdf, suction: robot_suction.srdf}   # optional, see below
    root_link: WAIST
    torso_joints: [CHEST_JOINT0]  # optional
    arms:                         # both arms of a dual-arm robot
      rarm: {joints: [...], tcp: rarm_tcp, hand_link: rarm_hand}
      larm: {joints: [...], tcp: larm_tcp, hand_link: larm_hand}
    home: {LARM_JOINT0: 0.26}     # optional [rad]
    gripper: {jaw_max: 0.085}     # end-effector numbers [m]; jaw_max needed for a gripper
    suction: {cup_radius: 0.022}

The SRDF (read with Pinocchio's SRDF reader) lists the link pairs never checked for
collision, each ``<disable_collisions link1= link2= reason=>`` naming two links of the
URDF. Pairs of links joined by a joint (directly or through links without collision
geometry) are never checked in any case; every other pair of the robot's links is,
unless the SRDF disables it. Without an SRDF only the adjacent pairs are skipped, so a
model whose coarse shapes overlap at its home pose is rejected when a scenario loads it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tamp_tether.errors import RobotModelError, ScenarioError
from tamp_tether.files import FileProblem, read_bounded
from tamp_tether.scenario.paths import ENV, MODEL_NAME, robot_folders
from tamp_tether.scenario.safeyaml import read_yaml

#: Largest URDF read [bytes].
MAX_URDF_BYTES = 10_000_000
#: The arms of a dual-arm robot, by the names the planner uses.
SIDES = ("rarm", "larm")
JOINT_TYPES = ("revolute", "prismatic", "fixed")
_GEOMETRIES = {"box": ("size",), "cylinder": ("radius", "length"), "sphere": ("radius",),
               "capsule": ("radius", "length")}


def robot_search_path() -> list[Path]:
    """Folders searched for robot model names: each folder of ``$TAMP_TETHER_PATH``
    (and its ``robots/``), then the shipped ``robots/``."""
    return robot_folders()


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
        srdf_path: The SRDF naming the link pairs never checked (None: none).
        disabled_pairs: Its (link1, link2, reason) entries.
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
    srdf_path: Path | None = None
    disabled_pairs: tuple[tuple[str, str, str], ...] = ()


def _bad(file: Path | str, key: str, expected: str, got: str = "") -> RobotModelError:
    tail = f", got {got}" if got else ""
    return RobotModelError(f"{file}: {key}: expected {expected}{tail}")


def _short(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _number(v: Any) -> float | None:
    """``v`` as a finite float, or None."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        f = float(v)
    except OverflowError:
        return None
    return f if math.isfinite(f) else None


# --- robot.yaml ------------------------------------------------------------------
def _names(meta: dict[str, Any], key: str, f: Path, where: str = "",
           optional: bool = False) -> tuple[str, ...]:
    v = meta.get(key)
    if v is None and optional:
        return ()
    if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
        raise _bad(f, f"{where}{key}", "a non-empty list of names", _short(v))
    return tuple(v)


def _name(meta: dict[str, Any], key: str, f: Path, where: str = "") -> str:
    v = meta.get(key)
    if not isinstance(v, str) or not v:
        raise _bad(f, f"{where}{key}", "a name (a non-empty string)", _short(v))
    return v


def _numbers(meta: dict[str, Any], key: str, f: Path) -> dict[str, float]:
    v = meta.get(key, {})
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise _bad(f, key, "a mapping of names to numbers", _short(v))
    out = {}
    for k, x in v.items():
        n = _number(x)
        if n is None:
            raise _bad(f, f"{key}.{k}", "a finite number", _short(x))
        out[str(k)] = n
    return out


def _meta(folder: Path) -> dict[str, Any]:
    """``robot.yaml`` of a model folder, checked for the keys and types it needs."""
    f = folder / "robot.yaml"
    if not f.is_file():
        raise RobotModelError(f"{folder}: expected a robot model folder holding robot.yaml "
                              "(arms, TCP frames, home), got no robot.yaml")
    try:
        meta = read_yaml(f)
    except ScenarioError as exc:
        raise RobotModelError(str(exc)) from None
    if not isinstance(meta, dict):
        raise _bad(f, "top level", "a mapping with keys urdf, root_link, arms",
                   f"a {type(meta).__name__}")
    if "name" in meta and (not isinstance(meta["name"], str) or not meta["name"]):
        raise _bad(f, "name", "a non-empty string", _short(meta["name"]))
    urdf = meta.get("urdf")
    if not isinstance(urdf, dict) or not urdf or not all(
            isinstance(v, str) and v for v in urdf.values()):
        raise _bad(f, "urdf", "a mapping of end effectors to URDF files "
                   "({gripper: robot.urdf})", _short(urdf))
    _name(meta, "root_link", f)
    _names(meta, "torso_joints", f, optional=True)
    arms = meta.get("arms")
    if not isinstance(arms, dict) or any(s not in arms for s in SIDES):
        got = f"only {', '.join(map(str, arms)) or 'none'}" if isinstance(arms, dict) else \
            _short(arms)
        raise _bad(f, "arms", f"a mapping with both arms of a dual-arm robot "
                   f"({', '.join(SIDES)})", got)
    for side, a in arms.items():
        if not isinstance(a, dict):
            raise _bad(f, f"arms.{side}", "a mapping with keys joints, tcp, hand_link",
                       _short(a))
        _names(a, "joints", f, f"arms.{side}.")
        _name(a, "tcp", f, f"arms.{side}.")
        _name(a, "hand_link", f, f"arms.{side}.")
    for key in ("home", "gripper", "suction"):
        _numbers(meta, key, f)
    srdf = meta.get("srdf")
    if srdf is not None and (not isinstance(srdf, dict) or not all(
            isinstance(v, str) and v for v in srdf.values())):
        raise _bad(f, "srdf", "a mapping of end effectors to SRDF files "
                   "({gripper: robot.srdf})", _short(srdf))
    return meta


# --- URDF ------------------------------------------------------------------------
def _read_urdf(path: Path, kind: str = "URDF") -> tuple[str, ET.Element]:
    """A URDF's (or an SRDF's) text and XML root, read within bounds."""
    try:
        data = read_bounded(path, MAX_URDF_BYTES, kind)
    except FileProblem as exc:
        raise _bad(path, "file", exc.expected, exc.got) from None
    if b"\0" in data:
        raise _bad(path, "file", f"a {kind} (XML text)", "a binary file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _bad(path, "file", f"a {kind} in UTF-8",
                   f"a byte {data[exc.start]:#04x} at offset {exc.start}") from None
    if "<!DOCTYPE" in text.upper() or "<!ENTITY" in text.upper():
        # entity definitions can expand without bound and a URDF never needs them
        raise _bad(path, "file", f"a {kind} without <!DOCTYPE> or <!ENTITY> declarations",
                   "a document type declaration")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise _bad(path, "file", "valid XML", str(exc)) from None
    if root.tag != "robot":
        raise _bad(path, "root element", "<robot>", f"<{root.tag}>")
    return text, root


def _floats(el: ET.Element, attr: str, n: int, path: Path, where: str,
            default: str | None = None) -> list[float]:
    raw = el.get(attr, default)
    try:
        values = [float(x) for x in (raw or "").split()]
    except ValueError:
        values = []
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise _bad(path, f"{where} {attr}", f"{n} finite number{'s' if n > 1 else ''}",
                   _short(raw))
    return values


def _check_urdf(path: Path, root: ET.Element) -> tuple[set[str], dict[str, str], str]:
    """Links, joint types and root link of a URDF, checked for what the planner needs."""
    links: set[str] = set()
    for link in root.iter("link"):
        name = link.get("name")
        if not name:
            raise _bad(path, "<link>", "a name attribute", "a link without one")
        if name in links:
            raise _bad(path, f"link {name}", "each link name once", "a second link of it")
        links.add(name)
        for kind in ("collision", "visual", "inertial"):
            for el in link.iter(kind):
                for origin in el.findall("origin"):
                    _floats(origin, "xyz", 3, path, f"link {name}: {kind} <origin>", "0 0 0")
                    _floats(origin, "rpy", 3, path, f"link {name}: {kind} <origin>", "0 0 0")
        for mass in link.iter("mass"):
            (m,) = _floats(mass, "value", 1, path, f"link {name}: <mass>")
            if m < 0:
                raise _bad(path, f"link {name}: <mass> value", "a mass >= 0 [kg]", str(m))
        for c in link.findall("collision"):
            geometry = c.find("geometry")
            for shape in (list(geometry) if geometry is not None else []):
                where = f"link {name}: collision <{shape.tag}>"
                if shape.tag not in _GEOMETRIES:
                    raise _bad(path, f"link {name}: collision geometry",
                               "box, cylinder, sphere or capsule (robot meshes are not "
                               "supported)", f"<{shape.tag}>")
                for attr in _GEOMETRIES[shape.tag]:
                    vals = _floats(shape, attr, 3 if attr == "size" else 1, path, where)
                    if any(v <= 0 for v in vals):
                        raise _bad(path, f"{where} {attr}", "lengths > 0 [m]", shape.get(attr))
    joints: dict[str, str] = {}
    children: set[str] = set()
    for j in root.iter("joint"):
        name, kind = j.get("name"), j.get("type")
        if not name:
            raise _bad(path, "<joint>", "a name attribute", "a joint without one")
        where = f"joint {name}"
        if name in joints:
            raise _bad(path, where, "each joint name once", "a second joint of it")
        if kind not in JOINT_TYPES:
            raise _bad(path, f"{where} type", f"one of {', '.join(JOINT_TYPES)}", _short(kind))
        joints[name] = kind
        for tag in ("parent", "child"):
            el = j.find(tag)
            link = el.get("link") if el is not None else None
            if link not in links:
                raise _bad(path, f"{where} <{tag}>", "the name of a link of this URDF",
                           _short(link))
            if tag == "child":
                if link in children:
                    raise _bad(path, f"{where} <child>", "a link no other joint moves",
                               repr(link))
                children.add(link)
        for origin in j.findall("origin"):
            _floats(origin, "xyz", 3, path, f"{where} <origin>", "0 0 0")
            _floats(origin, "rpy", 3, path, f"{where} <origin>", "0 0 0")
        if kind == "fixed":
            continue
        axis = j.find("axis")
        if axis is not None:
            a = _floats(axis, "xyz", 3, path, f"{where} <axis>")
            if math.hypot(*a) < 1e-9:
                raise _bad(path, f"{where} <axis> xyz", "a non-zero axis", axis.get("xyz"))
        lim = j.find("limit")
        if lim is None:
            raise _bad(path, f"{where} <limit>", "lower, upper, velocity and acceleration "
                       "limits", "no <limit>")
        values = {}
        for attr in ("lower", "upper", "velocity", "acceleration"):
            if lim.get(attr) is None:
                unit = "[rad/s^2]" if attr == "acceleration" else "[rad/s]" if \
                    attr == "velocity" else "[rad]"
                raise _bad(path, f"{where} <limit> {attr}", f"a number {unit}", "nothing")
            (values[attr],) = _floats(lim, attr, 1, path, f"{where} <limit>")
        if values["lower"] > values["upper"]:
            raise _bad(path, f"{where} <limit>", "lower <= upper",
                       f"{values['lower']:g} > {values['upper']:g}")
        for attr in ("velocity", "acceleration"):
            if values[attr] <= 0:
                raise _bad(path, f"{where} <limit> {attr}", "a number > 0", f"{values[attr]:g}")
    roots = links - children
    if len(roots) != 1:
        raise _bad(path, "links", "one tree of links (a single root)",
                   f"{len(roots)} roots: {', '.join(sorted(roots)[:5])}")
    return links, joints, roots.pop()


def adjacent_links(urdf: ET.Element, shaped: set[str]) -> set[frozenset[str]]:
    """Pairs of the links ``shaped`` (those with collision geometry) joined by a joint of
    the URDF ``urdf``, directly or through links without geometry (as MoveIt's setup
    assistant counts them): the pairs never checked, whatever the SRDF says. The SRDF
    generator (``robots/nextage/make_urdf.py``) lists the same pairs as Adjacent."""
    parent = {j.find("child").get("link"): j.find("parent").get("link")
              for j in urdf.iter("joint")}
    out = set()
    for link in shaped:
        up = parent.get(link)
        while up is not None and up not in shaped:
            up = parent.get(up)
        if up is not None:
            out.add(frozenset((link, up)))
    return out


def _read_srdf(path: Path, links: set[str]) -> tuple[tuple[str, str, str], ...]:
    """The SRDF's disabled pairs, each naming two links of the URDF."""
    _, root = _read_urdf(path, "SRDF")  # the same XML rules; the root is <robot> too
    pairs = []
    for k, el in enumerate(root.iter("disable_collisions")):
        names = (el.get("link1"), el.get("link2"))
        for attr, name in zip(("link1", "link2"), names, strict=True):
            if name not in links:
                raise _bad(path, f"disable_collisions[{k}] {attr}",
                           "the name of a link of the URDF", _short(name))
        if names[0] == names[1]:
            raise _bad(path, f"disable_collisions[{k}]", "two different links",
                       f"{names[0]} twice")
        pairs.append((names[0], names[1], el.get("reason") or ""))
    return tuple(pairs)


def _srdf_path(meta: dict[str, Any], meta_file: Path, folder: Path, urdf_path: Path,
               end_effector: str, explicit_urdf: bool) -> Path | None:
    """The model's SRDF for the end effector: robot.yaml's ``srdf`` entry, or (for a
    URDF named directly) a file beside it with the ``.srdf`` suffix; None if neither."""
    files = meta.get("srdf") or {}
    if end_effector in files and not explicit_urdf:
        return _listed_file(meta_file, folder, files[end_effector],
                            f"srdf.{end_effector}", "SRDF")
    beside = urdf_path.with_suffix(".srdf")
    return beside if beside.is_file() else None


def _listed_file(meta_file: Path, folder: Path, name: str, key: str, kind: str) -> Path:
    """The file robot.yaml's ``key`` names, checked to be inside the model folder and
    there."""
    path = folder / name
    if not path.resolve().is_relative_to(folder.resolve()):
        raise _bad(meta_file, key, "a file inside the model folder", str(path.resolve()))
    _require_file(meta_file, path, key, kind)
    return path


def _require_file(meta_file: Path, path: Path, key: str, kind: str) -> None:
    if not path.is_file():
        raise _bad(meta_file, key, f"an existing {kind} file", f"not found: {path}")


def _check_names(meta: dict[str, Any], meta_file: Path, urdf_path: Path, links: set[str],
                 joints: dict[str, str], root_link: str) -> None:
    """The links and joints robot.yaml names exist in the URDF."""
    moving = {n for n, k in joints.items() if k != "fixed"}

    def need(name: str, pool: set[str], key: str, what: str) -> None:
        if name not in pool:
            listed = ", ".join(sorted(pool)[:20]) or "none"
            raise _bad(meta_file, key, f"{what} of {urdf_path.name} (one of: {listed})",
                       repr(name))

    need(meta["root_link"], {root_link}, "root_link", "the root link")
    for i, jn in enumerate(meta.get("torso_joints") or ()):
        need(jn, moving, f"torso_joints[{i}]", "a moving joint")
    for side, a in meta["arms"].items():
        for i, jn in enumerate(a["joints"]):
            need(jn, moving, f"arms.{side}.joints[{i}]", "a moving joint")
        need(a["tcp"], links, f"arms.{side}.tcp", "a link")
        need(a["hand_link"], links, f"arms.{side}.hand_link", "a link")
    for jn in (meta.get("home") or {}):
        need(str(jn), moving, f"home.{jn}", "a moving joint")


def _pinocchio_reads(text: str, path: Path) -> None:
    """Pinocchio builds the model and its collision geometry (what the world will do)."""
    import pinocchio as pin

    try:
        model = pin.buildModelFromXML(text)
        pin.buildGeomFromUrdfString(model, text, pin.COLLISION)
    except Exception as exc:  # its parser's own complaint, on one line
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[-1][:200]
        raise _bad(path, "file", "a URDF Pinocchio can build", first) from None
    if model.nq != model.nv:
        raise _bad(path, "joints", "one coordinate per joint (revolute or prismatic)",
                   f"nq {model.nq} != nv {model.nv}")


def _find_folder(model: str) -> tuple[Path, Path | None]:
    """The model folder, and the URDF when ``model`` names one."""
    p = Path(model)
    if p.suffix == ".urdf":
        return p.parent, p
    if p.is_absolute() or "/" in model:
        if not p.is_dir():
            raise RobotModelError(f"{p}: expected a robot model folder holding robot.yaml, "
                                  "got no such folder")
        return p, None
    if not MODEL_NAME.match(model):
        raise RobotModelError(f"robot model {model!r}: expected a folder name such as "
                              "nextage")
    found = [d / model for d in robot_search_path() if (d / model / "robot.yaml").is_file()]
    if not found:
        avail = sorted({c.name for d in robot_search_path() if d.is_dir()
                        for c in d.iterdir() if (c / "robot.yaml").is_file()})
        raise RobotModelError(
            f"robot model {model!r} not found (available: {', '.join(avail) or 'none'}; "
            f"add folders to ${ENV})")
    return found[0], None


def load_robot_model(model: str, end_effector: str) -> RobotModel:
    """Find, read and validate a robot model by folder name or path.

    Args:
        model: A folder name under the robot search path, or a path to a folder or
            to a URDF inside a folder holding ``robot.yaml``.
        end_effector: ``gripper`` or ``suction``.

    Raises:
        RobotModelError: the model is missing or broken; the message names the file,
            the key or element and what was expected.
    """
    folder, urdf_path = _find_folder(model)
    explicit_urdf = urdf_path is not None
    meta_file = folder / "robot.yaml"
    meta = _meta(folder)
    if urdf_path is None:
        files = meta["urdf"]
        if end_effector not in files:
            raise _bad(meta_file, "urdf", f"an entry for the end effector {end_effector!r}",
                       f"only {', '.join(map(str, files))}")
        urdf_path = _listed_file(meta_file, folder, files[end_effector],
                                 f"urdf.{end_effector}", "URDF")
    else:
        _require_file(meta_file, urdf_path, f"urdf.{end_effector}", "URDF")
    text, root = _read_urdf(urdf_path)
    links, joints, root_link = _check_urdf(urdf_path, root)
    _check_names(meta, meta_file, urdf_path, links, joints, root_link)
    ee_params = _numbers(meta, end_effector, meta_file)
    if end_effector == "gripper" and not (ee_params.get("jaw_max", 0.0) > 0.0):
        raise _bad(meta_file, "gripper.jaw_max", "the gripper's full opening [m] > 0",
                   _short(ee_params.get("jaw_max", "nothing")))
    _pinocchio_reads(text, urdf_path)
    srdf_path = _srdf_path(meta, meta_file, folder, urdf_path, end_effector, explicit_urdf)
    disabled = _read_srdf(srdf_path, links) if srdf_path else ()
    accel = {}
    for j in root.iter("joint"):
        lim = j.find("limit")
        if j.get("type") != "fixed" and lim is not None:
            accel[j.get("name", "")] = float(lim.get("acceleration", "nan"))
    arms = {side: ArmInfo(side, tuple(a["joints"]), a["tcp"], a["hand_link"])
            for side, a in meta["arms"].items()}
    return RobotModel(
        name=meta.get("name", folder.name), urdf_path=urdf_path, urdf=root,
        root_link=meta["root_link"], arms=arms,
        torso_joints=tuple(meta.get("torso_joints") or ()),
        home=_numbers(meta, "home", meta_file),
        end_effector=end_effector,
        ee_params=ee_params,
        accel_limits=accel,
        srdf_path=srdf_path,
        disabled_pairs=disabled,
    )
