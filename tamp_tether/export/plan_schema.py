"""JSON Schema of the plan file ``tamp-tether-plan/1`` (``tamp-tether schema --plan``).

Field meanings: ``docs/plan-format.md``. SI units: m, rad, s.
"""

from __future__ import annotations

from typing import Any

_NUM = {"type": "number"}
_VEC3 = {"type": "array", "items": _NUM, "minItems": 3, "maxItems": 3}
_MAT4 = {"type": "array", "minItems": 4, "maxItems": 4,
         "items": {"type": "array", "items": _NUM, "minItems": 4, "maxItems": 4}}
_NUMS = {"type": "array", "items": _NUM}
_STRS = {"type": "array", "items": {"type": "string"}}
_TIME = {"type": ["number", "null"], "minimum": 0}


def _obj(props: dict[str, Any], required: list[str] | None = None,
         extra: bool = False) -> dict[str, Any]:
    return {"type": "object", "properties": props,
            "required": list(props) if required is None else required,
            "additionalProperties": extra}


_SEGMENT = _obj({
    "start_time": _NUM,
    "end_time": _NUM,
    "kind": {"enum": ["free", "approach", "depart", "carry", "lift", "lower"]},
    "arm": {"type": "string"},
    "joints": _STRS,
    "holding": _STRS,
    "waypoints": {"type": "array", "items": _NUMS},
}, required=["kind", "arm", "joints", "holding", "waypoints"])

_ACTION = {
    "type": "object",
    "properties": {
        "index": {"type": "integer", "minimum": 0},
        "kind": {"enum": ["pick", "transfer", "place", "release", "regrasp", "handover",
                          "cable_hold", "cable_release", "wind", "unwind"]},
        "description": {"type": "string"},
        "start_time": _NUM,
        "end_time": _NUM,
        "segments": {"type": "array", "items": _SEGMENT},
    },
    "required": ["index", "kind", "description", "segments"],
    "additionalProperties": True,  # the action's own fields (arm, grasp, pose...)
}

_POINT = _obj({"time_from_start": _NUM, "positions": _NUMS, "velocities": _NUMS,
               "accelerations": _NUMS})
_TRAJECTORY = _obj({"joint_names": _STRS, "points": {"type": "array", "items": _POINT}})

_SAMPLE = _obj({
    "index": {"type": "integer", "minimum": 0},
    "action": {"type": "integer", "minimum": 0},
    "time": _TIME,
    "T_world_tool": _MAT4,
    "holders": _STRS,
    "cable": {"type": "array", "items": _VEC3, "minItems": 2},
})

_ASSISTANT = {"oneOf": [{"type": "null"}, _obj({
    "slider_arm": {"type": "string"},
    "slider_grasp": {"type": "integer"},
    "T_slider_tcp": _MAT4,
    "free_arm": {"type": ["string", "null"]},
    "slider_holds_cable": {"type": "boolean"},
    "joints": _STRS,
    "samples": {"type": "array", "items": _obj({
        "master_sample": {"type": "integer"}, "transition": {"type": "boolean"},
        "q": _NUMS, "slider": _VEC3, "cable": {"type": "array", "items": _VEC3},
        "candidate": {"type": "integer"}, "clearance": _NUM})},
    "holds": {"type": "array", "items": _obj({
        "first_action": {"type": "integer"}, "last_action": {"type": "integer"},
        "point": _VEC3})},
    "reused": {"type": "integer"},
    "slider_grasps_tried": {"type": "integer"},
})]}

_COMMON = ["format", "tamp_tether_version", "package_versions", "scenario", "method", "seed",
           "status", "metrics"]

PLAN_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "tamp-tether plan (tamp-tether-plan/1)",
    **_obj({
        "format": {"const": "tamp-tether-plan/1"},
        "tamp_tether_version": {"type": "string"},
        "package_versions": {"type": "object",
                             "additionalProperties": {"type": ["string", "null"]}},
        "scenario": _obj({"name": {"type": "string"}, "file": {"type": "string"},
                          "content_hash": {"type": "string"}}),
        "method": {"enum": ["tms", "tms+ams", "cms", "csh"]},
        "seed": {"type": "integer"},
        "status": {"enum": ["success", "cable_collision", "no_plan"]},
        "joint_names": _STRS,
        "q_start": _NUMS,
        "goal_first_action": {"type": "array", "items": {"type": "integer"}},
        "grasps": {"type": "array", "items": _obj({"index": {"type": "integer"},
                                                   "T_tool_tcp": _MAT4})},
        "actions": {"type": "array", "items": _ACTION},
        "cable": {"type": "object"},
        "assistant": _ASSISTANT,
        "trajectories": {"oneOf": [{"type": "null"}, {
            "type": "object", "additionalProperties": _TRAJECTORY}]},
        "samples": {"type": "array", "items": _SAMPLE},
        "gadget": _obj({
            "type": {"type": "string"},
            "params": {"type": "object"},
            "initial_state": {},
            "events": {"type": "array", "items": {"oneOf": [
                _obj({"kind": {"enum": ["cable_hold", "cable_release"]},
                      "action": {"type": "integer"}, "time": _TIME,
                      "arm": {"type": "string"}, "point": _VEC3},
                     required=["kind", "action"]),
                _obj({"kind": {"enum": ["wind", "unwind"]}, "time": _TIME,
                      "duration": _NUM, "length": _NUM, "speed": _NUM,
                      "master_sample": {"type": "integer"}, "state": {},
                      "cable_length": _NUM},
                     required=["kind", "time", "duration", "length", "speed", "state"])]}},
        }, required=["type", "params", "events"]),
        "reason": {"type": "string"},
        "metrics": {"type": "object", "required": ["planning_time"]},
    }, required=_COMMON),
    # a run without a plan says why; a plan has everything
    "if": {"properties": {"status": {"const": "no_plan"}}},
    "then": {"required": ["reason"]},
    "else": {
        "required": ["joint_names", "q_start", "goal_first_action", "grasps", "actions", "cable",
                     "assistant", "trajectories", "samples", "gadget"],
        "properties": {"metrics": {"required": [
            "planning_time", "execution_duration", "master_only_duration",
            "min_cable_clearance", "handovers", "regrasps", "holds"]}},
    },
}
