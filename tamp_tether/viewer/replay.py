"""A replay of a plan file in one self-contained HTML file (meshcat, no network).

Reads the scenario and the plan file only (never the planner): both robots'
collision shapes moved by the plan's timed trajectories, the table, the tool
at the pose the plan's samples give, the slider in its hand, the cable
segments (green, orange under the plan's cable margin, 1 cm for a plan without one,
red when touching), the
gadget's own shapes (where they are at the start), and a list of the actions
and motor commands with their times beside meshcat's time slider.

A robot link closer to another link, the other robot or the table than the
margin the plan kept for that class of pair (``metrics.clearance_margins``) is
drawn orange in the frames where it is, red where it touches; the page's
caption gives the closest such pair of each class.
"""

from __future__ import annotations

import contextlib
import html
import io
import math
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from tamp_tether.export.atomic import write_atomically
from tamp_tether.export.planread import index_at, joint_table
from tamp_tether.gadgets.registry import scenario_gadget
from tamp_tether.scenario.schema import Scenario
from tamp_tether.world.collision import Clearance, CollisionWorld, Scene
from tamp_tether.world.world import build_world

GREEN, ORANGE, RED = 0x22AA44, 0xFF9900, 0xDD2222
CLOSE = 0.01  # [m] cable clearance drawn orange below this


def _geometry(geom: coal.CollisionGeometry):
    """meshcat geometry and the rotation from its frame to coal's (None: not drawn)."""
    import meshcat.geometry as mg

    R = np.eye(4)
    if isinstance(geom, coal.Box):
        return mg.Box(list(2.0 * np.asarray(geom.halfSide))), R
    if isinstance(geom, (coal.Cylinder, coal.Capsule)):
        R[:3, :3] = pin.utils.rotate("x", math.pi / 2)  # meshcat: axis y; coal: axis z
        extra = 2 * geom.radius if isinstance(geom, coal.Capsule) else 0.0
        return mg.Cylinder(2.0 * geom.halfLength + extra, geom.radius), R
    if isinstance(geom, coal.Sphere):
        return mg.Sphere(geom.radius), R
    return None, R


def _segment_transform(p0, p1):
    """Transform and y-scale of a unit cylinder (axis y, height 1) along p0 -> p1."""
    d = np.asarray(p1, float) - np.asarray(p0, float)
    n = float(np.linalg.norm(d))
    T = np.eye(4)
    T[:3, 3] = (np.asarray(p0) + np.asarray(p1)) / 2
    if n < 1e-9:
        return T, 1e-6
    y = d / n
    a = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, a)
    x /= np.linalg.norm(x)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, y, np.cross(x, y)
    return T, n


def _draw_gadget(vis, scenario: Scenario, world, q0) -> None:
    """The gadget's own shapes (``Gadget.viewer_shapes``), where they are at the start."""
    import meshcat.geometry as mg

    gadget = scenario_gadget(scenario)
    hands = world.kin.tcp_poses(q0, world.arms_of("assistant"))
    for k, v in enumerate(gadget.viewer_shapes(hands)):
        R = np.eye(4)
        if v.kind == "box":
            shape = mg.Box(list(v.size))
        elif v.kind == "cylinder":  # ViewerShape: axis z; meshcat: axis y
            shape = mg.Cylinder(v.size[1], v.size[0])
            R[:3, :3] = pin.utils.rotate("x", math.pi / 2)
        else:
            shape = mg.Sphere(v.size[0])
        color = int(v.color[0] * 255) << 16 | int(v.color[1] * 255) << 8 | int(v.color[2] * 255)
        vis[f"scene/gadget_{k}"].set_object(shape, mg.MeshLambertMaterial(color=color))
        vis[f"scene/gadget_{k}"].set_transform(np.asarray(v.T_world_shape, float) @ R)


def _robot_margins(plan: dict) -> dict[str, float]:
    """The plan's margins of the robot pair classes [m] (0 for one it does not give)."""
    kept = plan["metrics"].get("clearance_margins") or {}
    return {c: float(kept.get(c) or 0.0) for c in CollisionWorld.MARGIN_CLASSES}


def _robot_tags(coll, q, margins: dict[str, float], worst: dict[str, tuple[float, str]],
                t: float) -> dict[str, str]:
    """Robot link -> "close" (under its pair's margin) or "hit" (touching) at ``q``
    (the robots and the table, exact distances); records each class's closest pair
    under its margin in ``worst`` (class -> (distance, description))."""
    tags: dict[str, str] = {}
    within = max(max(margins.values()), 1e-6)  # contact is distance <= 0
    for cls, c in coll.close_pairs(q, Scene(), within):
        m = margins.get(cls)
        if m is None or (c.distance > 0.0 and c.distance >= m):
            continue
        tag = "hit" if c.distance <= 0.0 else "close"
        for name in (c.body_a, c.body_b):
            if name.startswith(("master/", "assistant/")) and tags.get(name) != "hit":
                tags[name] = tag
        if cls not in worst or c.distance < worst[cls][0]:
            worst[cls] = (c.distance, _pair_text(c, t))
    return tags


def _pair_text(c: Clearance, t: float) -> str:
    return f"{c.body_a} – {c.body_b} {c.distance * 1000:.1f} mm at {t:.1f} s"


def replay_html(scenario: Scenario, plan: dict, fps: float = 10.0) -> str:
    """The replay page for ``plan`` (a parsed plan file of ``scenario``)."""
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation

    world = build_world(scenario)
    kin = world.kin
    model, gmodel = kin.model, world.collision.geom_model
    data, gdata = model.createData(), pin.GeometryData(gmodel)
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat announces its local server
        vis = meshcat.Visualizer()
    vis.delete()
    t_all, Q, _, _ = joint_table(plan, kin.joint_names)  # the plan's q(t)
    duration = float(t_all[-1])
    frames = [(f, min(f / fps, duration)) for f in range(int(duration * fps) + 1)]
    qs = [Q[int(np.clip(np.searchsorted(t_all, t), 0, len(t_all) - 1))] for _, t in frames]
    # the robot links under a margin, per frame (exact distances: no planning margins)
    margins = _robot_margins(plan)
    exact = world.collision.exact()
    worst: dict[str, tuple[float, str]] = {}
    link_tags = [_robot_tags(exact, q, margins, worst, t)
                 for q, (_, t) in zip(qs, frames, strict=True)]
    flagged = set().union(*link_tags) if link_tags else set()
    robots = []
    for i, go in enumerate(gmodel.geometryObjects):
        name = go.name
        shape, R = _geometry(go.geometry)
        if shape is None:
            continue
        path = f"scene/{name.replace('/', '_')}"
        if name.startswith(("master/", "assistant/")):
            color = 0x8899AA if name.startswith("master/") else 0xAA9988
            vis[path].set_object(shape, mg.MeshLambertMaterial(color=color, opacity=0.9))
            link = model.frames[go.parentFrame].name
            marks = []
            if link in flagged:  # drawn over the link, a little larger, where it is close
                for tag, mark in (("close", ORANGE), ("hit", RED)):
                    vis[f"{path}_{tag}"].set_object(shape, mg.MeshLambertMaterial(color=mark))
                    marks.append(tag)
            robots.append((i, path, R, link, marks))
        elif go.parentJoint == 0 and name.split("/")[0] not in ("tool", "slider", "cable",
                                                                 "probe"):
            color = 0xB04A3A if name.startswith("obstacle/") else 0xC8B68E  # table: sand
            vis[path].set_object(shape, mg.MeshLambertMaterial(color=color))
            vis[path].set_transform(go.placement.homogeneous @ R)
    tool = []
    for k, s in enumerate(world.tool.solids):
        shape, R = _geometry(s.geometry)
        if shape is not None:
            path = f"scene/tool_{k}"
            vis[path].set_object(shape, mg.MeshLambertMaterial(color=0x333333))
            tool.append((path, s.T_parent_shape @ R))
    _draw_gadget(vis, scenario, world, Q[0])
    assistant = plan.get("assistant")
    if assistant:
        vis["scene/slider"].set_object(mg.Box(list(scenario.cable.slider.size)),
                                       mg.MeshLambertMaterial(color=0x2255CC))
    n_seg = 2 if assistant else 1
    for j in range(n_seg):
        for tag, color in (("ok", GREEN), ("close", ORANGE), ("hit", RED)):
            vis[f"scene/cable_{j}_{tag}"].set_object(
                mg.Cylinder(1.0, 0.006), mg.MeshLambertMaterial(color=color))

    samples = plan["samples"]
    s_times = np.array([s["time"] for s in samples])
    clear = {}
    if assistant:
        for st in assistant["samples"]:
            if not st["transition"]:
                clear[st["master_sample"]] = st["clearance"]
    hits = {h["sample"] for h in plan["cable"].get("hits", [])}
    # orange under the cable margin the plan kept (a plan without one: under 1 cm)
    close = float((plan["metrics"].get("clearance_margins") or {}).get("cable") or CLOSE)

    anim = Animation(default_framerate=fps)
    # look at the table from the robots' right side, a little above
    vis["/Cameras/default"].set_transform(pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.95]))
                                          .homogeneous)
    # (the camera's frame is y-up: world offset (0.4, -2.0, 0.9) from the target)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.4, 0.9, 2.0])
    for (f, t), q, tags in zip(frames, qs, link_tags, strict=True):
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
        smp = samples[index_at(s_times, t)]
        T_tool = np.asarray(smp["T_world_tool"], float)
        cable = np.asarray(smp["cable"], float)
        c = clear.get(smp["index"], math.inf)
        tag = "hit" if smp["index"] in hits or c <= 0 else ("close" if c < close else "ok")
        T_s = kin.tcp_pose(q, assistant["slider_arm"]) if assistant else None
        # with a slider: attach, slider bottom, slider top, source (a plan file may
        # hold a straight cable there too: then the one piece)
        pieces = [(cable[0], cable[1]), (cable[2], cable[-1])] if assistant and len(cable) >= 4 \
            else [(cable[0], cable[-1])]
        poses = [(path, gdata.oMg[i].homogeneous @ R) for i, path, R, _, _ in robots]
        poses += [(path, T_tool @ T_rel) for path, T_rel in tool]
        if T_s is not None:
            poses.append(("scene/slider", T_s))
        # the marks over the flagged links: shown by the link's state in this frame
        marks = [(f"{path}_{m}", gdata.oMg[i].homogeneous @ R @ _GROW, tags.get(link) == m)
                 for i, path, R, link, ms in robots for m in ms]
        if f == 0:  # also the page's initial scene
            _draw(vis, poses, pieces, tag, marks, live=True)
        with anim.at_frame(vis, f) as frame:
            _draw(frame, poses, pieces, tag, marks, live=False)
    vis.set_animation(anim, play=False)
    page = vis.static_html()
    return page.replace("</body>", _timeline(plan, margins, worst) + "</body>", 1)


#: a link's mark is drawn this much larger than the link, so that it shows over it
_GROW = np.diag([1.03, 1.03, 1.03, 1.0])


def _show(node, shown: bool, live: bool) -> None:
    if live:
        node.set_property("visible", shown)
    else:
        node.set_property("visible", "boolean", shown)


def _draw(target, poses, pieces, tag: str, marks, live: bool) -> None:
    """Put the bodies, the links' marks and the cable of one frame on a visualizer or
    animation frame."""
    for path, T in poses:
        target[path].set_transform(T)
    for path, T, shown in marks:
        node = target[path]
        _show(node, shown, live)
        node.set_transform(T)
    for j, (p0, p1) in enumerate(pieces):
        T, length = _segment_transform(p0, p1)
        for other in ("ok", "close", "hit"):
            node = target[f"scene/cable_{j}_{other}"]
            shown = other == tag
            _show(node, shown, live)
            if shown:
                S = T.copy()
                S[:3, 1] *= length  # the unit cylinder stretched along its axis
                if live:
                    node.set_transform(S)
                else:
                    node.set_transform(T)
                    node.set_property("scale", "vector3", [1.0, float(length), 1.0])


def _timeline(plan: dict, margins: dict[str, float] | None = None,
              worst: dict[str, tuple[float, str]] | None = None) -> str:
    items = [(a.get("start_time") or 0.0, a.get("end_time") or 0.0, a["description"])
             for a in plan["actions"]]
    items += _motor_rows(plan.get("gadget") or {})
    items.sort(key=lambda x: x[0])
    rows = "".join(f"<tr><td>{b:6.1f}–{e:.1f} s</td><td>{html.escape(d)}</td></tr>"
                   for b, e, d in items)
    m = plan["metrics"]
    clear = m.get("min_cable_clearance")
    cable_margin = (m.get("clearance_margins") or {}).get("cable")
    head = (f"{html.escape(plan['scenario']['name'])} · {plan['method']} · {plan['status']} · "
            f"{m.get('execution_duration') or 0:.1f} s · min cable clearance "
            + ("-" if clear is None else f"{clear:.4f} m")
            + (f" (margin {cable_margin * 1000:g} mm, orange under it)" if cable_margin else ""))
    under = ""
    if margins is not None:
        kept = ", ".join(f"{c.replace('_', '–')} {m * 1000:g} mm" for c, m in margins.items())
        found = "; ".join(f"{c.replace('_', '–')}: {text}"
                          for c, (_, text) in sorted((worst or {}).items()))
        under = (f"<br>robot margins {html.escape(kept)} · orange under, red touching: "
                 + html.escape(found or "no link under its margin"))
    return ("<div id='tamp-tether-timeline' style='position:fixed;left:8px;bottom:8px;"
            "max-height:35%;overflow:auto;background:rgba(255,255,255,0.8);font:11px "
            "monospace;padding:4px;z-index:10'><b>" + head + "</b>" + under + "<table>" + rows
            + "</table></div>")


#: With the motor running while the robots move, its runs in one direction less than
#: this apart are one row of the timeline [s].
RUN_GAP = 0.5


def _motor_rows(gadget: dict) -> list[tuple[float, float, str]]:
    """The motor's commands as timeline rows; with ``winding: concurrent``, its runs
    in one direction, one after the other, as one row."""
    runs = sorted((e for e in gadget.get("events", []) if e["kind"] in ("wind", "unwind")
                   and e.get("time") is not None), key=lambda e: e["time"])
    moving = (gadget.get("params") or {}).get("winding") == "concurrent"
    rows: list[list] = []  # [start, end, kind, length, runs, early]
    for e in runs:
        last = rows[-1] if rows else None
        if moving and last and last[2] == e["kind"] and e["time"] - last[1] <= RUN_GAP:
            last[1], last[3], last[4] = e["time"] + e["duration"], last[3] + e["length"], \
                last[4] + 1
        else:
            rows.append([e["time"], e["time"] + e["duration"], e["kind"], e["length"], 1,
                         bool(e.get("early"))])
    return [(b, f, f"pulley: {k} {n * 1000:.0f} mm" + (" while moving" if moving else "")
             + (" (early: a stop that costs less)" if early else ""))
            for b, f, k, n, _, early in rows]


def write_replay(scenario: Scenario, plan: dict, path: str | Path, fps: float = 10.0) -> Path:
    """Write the replay page atomically; returns its path."""
    page = replay_html(scenario, plan, fps)
    return write_atomically(path, lambda tmp: Path(tmp).write_text(page))
