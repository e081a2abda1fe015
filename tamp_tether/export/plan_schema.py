"""JSON Schema of the plan file ``tamp-tether-plan/1`` (``tamp-tether schema --plan``).

Field meanings: ``docs/plan-format.md``. SI units: m, rad, s.

The plan reader (``tamp_tether.export.plan_reader``) checks every file against this
schema, and on top of it what a schema cannot say: that every number is finite
(JSON has no NaN or Infinity; Python's ``json`` would accept them), that arrays
have one value per joint, times that increase, and grasps that exist. Every
subschema states its type, so that the reader can check the long arrays
(trajectory points, samples, the assistant's steps, waypoints) column by column
instead of value by value. A ``description`` is what an error message says was
expected.
"""

from __future__ import annotations

from typing import Any

FORMAT = "tamp-tether-plan/1"
#: The statuses of a file without a plan (it carries a ``reason`` instead).
NO_PLAN_STATUSES = ("no_plan", "timeout")
STATUSES = ("success", "cable_collision", "invalid", *NO_PLAN_STATUSES)
METHODS = ("tms", "tms+ams", "cms", "csh")
ACTION_KINDS = ("pick", "transfer", "place", "release", "regrasp", "handover", "cable_hold",
                "cable_release", "wind", "unwind")
SEGMENT_KINDS = ("free", "approach", "depart", "carry", "lift", "lower")

_NUM = {"type": "number"}
#: A clearance: null when nothing was measured (a plan without samples).
_CLEARANCE = {"type": ["number", "null"]}
_TIME = {"type": "number", "minimum": 0, "description": "a time ≥ 0 [s]"}
_INDEX = {"type": "integer", "minimum": 0, "description": "an index (an integer ≥ 0)"}
_COUNT = {"type": "integer", "minimum": 0, "description": "a count (an integer ≥ 0)"}
_NAME = {"type": "string", "minLength": 1, "description": "a non-empty string"}
_VEC3 = {"type": "array", "items": _NUM, "minItems": 3, "maxItems": 3,
         "description": "a point: an array of 3 numbers [m]"}
_MAT4 = {"type": "array", "minItems": 4, "maxItems": 4,
         "items": {"type": "array", "items": _NUM, "minItems": 4, "maxItems": 4,
                   "description": "a row of 4 numbers"},
         "description": "a pose: a 4 x 4 array of numbers"}
_NUMS = {"type": "array", "items": _NUM, "description": "an array of numbers"}
_STRS = {"type": "array", "items": {"type": "string"}, "description": "an array of strings"}
_NAMES = {"type": "array", "items": _NAME, "minItems": 1, "uniqueItems": True,
          "description": "a non-empty array of distinct names"}


def _obj(props: dict[str, Any], required: list[str] | None = None, extra: bool = False,
         description: str = "") -> dict[str, Any]:
    out = {"type": "object", "properties": props,
           "required": list(props) if required is None else required,
           "additionalProperties": extra}
    if description:
        out["description"] = description
    return out


def _array(items: dict[str, Any], description: str, min_items: int = 0) -> dict[str, Any]:
    out: dict[str, Any] = {"type": "array", "items": items, "description": description}
    if min_items:
        out["minItems"] = min_items
    return out


SEGMENT = _obj({
    "start_time": _TIME,
    "end_time": _TIME,
    "kind": {"type": "string", "enum": list(SEGMENT_KINDS)},
    "arm": _NAME,
    "joints": _array(_NAME, "a non-empty array of joint names", 1),
    "holding": _STRS,
    "waypoints": _array(_array(_NUM, "a waypoint: an array of numbers [rad]", 1),
                        "an array of waypoints", 1),
}, description="a segment")

# The fields of each kind of action that readers use (an action may carry more).
_ACTION_FIELDS = (
    (("pick",), {"arm": _NAME, "grasp": _INDEX}),
    (("transfer", "place", "release", "cable_hold", "cable_release"), {"arm": _NAME}),
    (("regrasp", "handover"), {"from_arm": _NAME, "to_arm": _NAME, "grasp": _INDEX}),
)

_ACTION = {
    "type": "object",
    "description": "an action",
    "properties": {
        "index": _INDEX,
        "kind": {"enum": list(ACTION_KINDS)},
        "description": {"type": "string"},
        "start_time": _TIME,
        "end_time": _TIME,
        "segments": _array(SEGMENT, "an array of segments"),
    },
    "required": ["index", "kind", "description", "start_time", "end_time", "segments"],
    "additionalProperties": True,  # the action's own fields (arm, grasp, pose...)
    "allOf": [{"if": {"properties": {"kind": {"enum": list(kinds)}}, "required": ["kind"]},
               "then": {"properties": fields, "required": list(fields)}}
              for kinds, fields in _ACTION_FIELDS],
}

POINT = _obj({"time_from_start": _TIME, "positions": _NUMS, "velocities": _NUMS,
              "accelerations": _NUMS}, description="a trajectory point")
_TRAJECTORY = _obj({"joint_names": _NAMES,
                    "points": _array(POINT, "an array of trajectory points", 1)},
                   description="a trajectory (joint_names, points)")

SAMPLE = _obj({
    "index": _INDEX,
    "action": _INDEX,
    "time": _TIME,
    "T_world_tool": _MAT4,
    "holders": _STRS,
    # optional: older plan files of this format have neither
    "transition": {"type": "boolean"},
    "slider": _VEC3,
    "cable": _array(_VEC3, "a polyline: an array of at least 2 points", 2),
}, required=["index", "action", "time", "T_world_tool", "holders", "cable"],
    description="a sample")

ASSISTANT_STEP = _obj({
    "master_sample": _INDEX, "transition": {"type": "boolean"},
    "q": _NUMS, "slider": _VEC3, "cable": _array(_VEC3, "a polyline: an array of points"),
    "candidate": {"type": "integer", "minimum": -3,
                  "description": "a candidate index (an integer ≥ -3)"},
    "clearance": _NUM}, description="an assistant step")

_ASSISTANT = _obj({
    "slider_arm": _NAME,
    "slider_grasp": _INDEX,
    "T_slider_tcp": _MAT4,
    "free_arm": {"type": ["string", "null"], "minLength": 1,
                 "description": "an arm name or null"},
    "slider_holds_cable": {"type": "boolean"},
    "joints": _NAMES,
    "samples": _array(ASSISTANT_STEP, "an array of assistant steps"),
    "holds": _array(_obj({"first_action": _INDEX, "last_action": _INDEX, "point": _VEC3},
                         description="a hold"), "an array of holds"),
    "reused": _COUNT,
    "slider_grasps_tried": _COUNT,
}, description="the assistant's plan (an object), or null for a master-only method")
_ASSISTANT["type"] = ["object", "null"]

_CABLE = _obj({
    "status": {"enum": ["success", "cable_collision"]},
    "summary": {"type": "string"},
    "min_clearance": _CLEARANCE,
    "samples": _COUNT,
    "hits": _array(_obj({"sample": _INDEX, "action": _INDEX, "bodies": _STRS},
                        description="a hit"), "an array of hits"),
    "releases_under_tension": _array(_INDEX, "an array of action indices"),
    "uncommanded_gadget_commands": _COUNT,
}, required=["status", "summary", "min_clearance", "hits", "releases_under_tension"],
    description="the cable verdict")

_HOLD_EVENT = _obj({"kind": {"enum": ["cable_hold", "cable_release"]}, "action": _INDEX,
                    "time": _TIME, "arm": _NAME, "point": _VEC3},
                   required=["kind", "action", "time"], description="a hold event")
_MOTOR_EVENT = _obj({"kind": {"enum": ["wind", "unwind"]}, "time": _TIME,
                     "duration": {"type": "number", "minimum": 0,
                                  "description": "a duration ≥ 0 [s]"},
                     "length": _NUM, "speed": {"type": "number", "exclusiveMinimum": 0,
                                               "description": "a speed > 0 [m/s]"},
                     "master_sample": _INDEX, "state": {},
                     "cable_length": _NUM,
                     "early": {"type": "boolean",
                               "description": "stop-and-wind: run before the cable was "
                                              "the gadget's threshold off, where a stop "
                                              "costs less (absent in older files and "
                                              "for the runs of concurrent winding)"}},
                    required=["kind", "time", "duration", "length", "speed", "state"],
                    description="a motor command (with concurrent winding: a run of the "
                                "motor while the robots move)")
_EVENT = {
    "type": "object",
    "description": "a gadget event",
    "properties": {"kind": {"enum": ["cable_hold", "cable_release", "wind", "unwind"]}},
    "required": ["kind"],
    "allOf": [{"if": {"properties": {"kind": {"enum": list(ev["properties"]["kind"]["enum"])}},
                      "required": ["kind"]},
               "then": ev} for ev in (_HOLD_EVENT, _MOTOR_EVENT)],
}

_METRICS = {
    "type": "object",
    "description": "the metrics",
    "properties": {
        "execution_duration": _TIME,
        "master_only_duration": _TIME,
        "waits": {"type": ["object", "null"], "description": "the master's waits for the "
                  "assistant by cause [s] (timing.schedule.WAIT_CAUSES)",
                  "additionalProperties": {"type": "number"}},
        "min_cable_clearance": _CLEARANCE,
        # optional: files written before it have none
        "master_waits": {"type": ["array", "null"], "description": "every time the master "
                         "stands still for the assistant or the gadget, and why",
                         "items": _obj({"cause": {"enum": ["slider_transitions",
                                                           "free_hand_moves", "cable_grabs",
                                                           "motor"]},
                                        "start_time": _TIME, "duration": _TIME,
                                        "sample": {"type": ["integer", "null"], "minimum": 0},
                                        "why": {"type": "string"}})},
        "handovers": _COUNT,
        "regrasps": _COUNT,
        "holds": _COUNT,
        "master_replans_for_the_assistant": _COUNT,
        "nodes_evaluated": _COUNT,
        "assistant_samples_evaluated": _COUNT,
        "motion_repairs": _COUNT,
        # optional: files written before the margins have none
        "clearance_margins": {
            "type": "object", "description": "the planner's clearance margins [m] by "
            "pair class, and the pairs capped at the home ([body, body, margin])",
            "properties": {
                "robot_robot": {"type": "number", "minimum": 0},
                "robot_self": {"type": "number", "minimum": 0},
                "robot_environment": {"type": "number", "minimum": 0},
                # optional: files written before the cable margin have none
                "cable": {"type": "number", "minimum": 0},
                "capped_at_home": {"type": "array", "items": {"type": "array"}},
            },
            "required": ["robot_robot", "robot_self", "robot_environment", "capped_at_home"],
        },
    },
    "required": ["execution_duration", "master_only_duration", "min_cable_clearance",
                 "handovers", "regrasps", "holds"],
    "additionalProperties": True,  # more figures (planning_time in files before `run`)
}

_CONTENT_HASH = {
    "type": "string", "pattern": "^[0-9a-f]{64}$", "not": {"const": "0" * 64},
    "description": "the sha256 of the scenario's content (64 lowercase hex digits, "
                   "not all zero)",
}

_COMMON = ["format", "tamp_tether_version", "package_versions", "scenario", "method", "seed",
           "status"]
_FULL = ["joint_names", "q_start", "goal_first_action", "grasps", "actions", "cable",
         "assistant", "trajectories", "samples", "gadget", "metrics"]

PLAN_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": f"tamp-tether plan ({FORMAT})",
    **_obj({
        "format": {"const": FORMAT},
        "tamp_tether_version": _NAME,
        "package_versions": {"type": "object",
                             "additionalProperties": {"type": ["string", "null"]},
                             "description": "an object of version strings (or null)"},
        "scenario": _obj({"name": _NAME, "file": _NAME, "content_hash": _CONTENT_HASH},
                         required=["name", "content_hash"],
                         description="the scenario (name, file, content_hash)"),
        "method": {"enum": list(METHODS)},
        "seed": {"type": "integer", "minimum": 0, "maximum": 2**32 - 1,
                 "description": "a seed (an integer from 0 to 2^32 - 1)"},
        "status": {"enum": list(STATUSES)},
        "joint_names": _NAMES,
        "q_start": _NUMS,
        "goal_first_action": _array(_INDEX, "an array of action indices"),
        "grasps": _array(_obj({"index": _INDEX, "T_tool_tcp": _MAT4}, description="a grasp"),
                         "an array of grasps"),
        "actions": _array(_ACTION, "an array of actions"),
        "cable": _CABLE,
        "assistant": _ASSISTANT,
        "trajectories": {"type": "object", "additionalProperties": _TRAJECTORY,
                         "minProperties": 1,
                         "description": "an object of one trajectory per robot"},
        "samples": _array(SAMPLE, "an array of samples", 1),
        "gadget": _obj({
            "type": _NAME,
            "params": {"type": "object"},
            "initial_state": {},
            "events": _array(_EVENT, "an array of gadget events"),
        }, required=["type", "params", "events"], description="the gadget block"),
        "reason": {"type": "string", "minLength": 1, "description": "a non-empty string"},
        "violations": _array({"type": "string"}, "a non-empty array of strings", 1),
        "metrics": _METRICS,
        # wall-clock figures (planning times, host, date): any keys
        "run": {"type": "object", "description": "an object (the run's wall-clock figures)"},
    }, required=_COMMON),
    # a run without a plan says why; a plan has everything (an invalid one, the
    # violations the re-check found too)
    "if": {"properties": {"status": {"enum": list(NO_PLAN_STATUSES)}}, "required": ["status"]},
    "then": {"required": ["reason"]},
    "else": {
        "required": _FULL,
        "if": {"properties": {"status": {"const": "invalid"}}, "required": ["status"]},
        "then": {"required": ["violations"]},
    },
}
