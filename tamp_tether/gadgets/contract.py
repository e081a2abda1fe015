"""The contract every gadget plugin must meet, as a reusable check.

A plugin's own tests call :func:`check_gadget_contract` with its class, valid
parameters and a few invalid ones; tamp-tether's tests run it on the balancer
and on a fake gadget.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from tamp_tether.errors import ScenarioError
from tamp_tether.gadgets.api import (
    API_VERSION,
    POLICIES,
    CableShape,
    Gadget,
    GadgetCommand,
    ViewerShape,
)


def check_gadget_contract(cls: type[Gadget], params: Mapping[str, Any],
                          bad_params: Mapping[str, Mapping[str, Any]] = ()) -> Gadget:
    """Raise AssertionError where ``cls`` breaks the gadget contract.

    Args:
        cls: The gadget class.
        params: Valid ``gadget:`` parameters (without ``type``).
        bad_params: Invalid parameter sets by the key each must be blamed on
            (``{"gadget.anchor": {...}}``).

    Returns:
        The gadget built from ``params``.
    """
    assert issubclass(cls, Gadget), "a gadget subclasses tamp_tether.gadgets.Gadget"
    assert isinstance(cls.name, str) and cls.name, "a gadget has a non-empty name"
    assert cls.api_version == API_VERSION, f"implements API version {API_VERSION}"
    g = cls.from_params(dict(params), "scenario.yaml")
    assert isinstance(g, cls)
    for key, bad in dict(bad_params).items():
        try:
            cls.from_params(dict(bad), "scenario.yaml")
        except ScenarioError as exc:
            assert exc.file == "scenario.yaml" and exc.key == key, (exc.key, key)
        else:
            raise AssertionError(f"parameters {bad!r} were accepted; expected an error on {key}")
    hands = {"assistant.larm": np.eye(4), "assistant.rarm": np.eye(4)}
    h = np.asarray(g.source(hands), dtype=float)
    assert h.shape == (3,) and np.all(np.isfinite(h)), "source() is a 3-vector [m]"
    attach = h + np.array([0.1, -0.2, -0.6])
    straight = g.predict(attach, None, h, None)
    state = g.initial_state(straight)
    json.dumps(state)  # a state goes into the plan file
    straight = g.predict(attach, None, h, state)
    assert isinstance(straight, CableShape)
    assert np.allclose(straight.points[0], attach) and np.allclose(straight.points[-1], h)
    s = attach + np.array([0.0, 0.0, 0.3])
    top = s + np.array([0.0, 0.0, 0.03])
    bent = g.predict(attach, (s, top), h, state)
    assert np.allclose(bent.points[0], attach) and np.allclose(bent.points[-1], h)
    assert any(np.allclose(p, s) for p in bent.points), "the cable passes through the slider"
    assert bent.length >= straight.length - 1e-9, "a detour is never shorter"
    assert isinstance(cls.policies, frozenset), "policies is a frozenset of names"
    unknown = set(cls.policies) - set(POLICIES)
    assert not unknown, f"unknown policies {sorted(unknown)} (known: {sorted(POLICIES)})"
    why = g.check_shape(bent)
    assert why is None or (isinstance(why, str) and why), "check_shape: None or a reason"
    arm = g.holding_arm()
    assert arm is None or arm in hands, "holding_arm: None or an assistant arm"
    assert g.check_state(state, straight) is None, "the initial state agrees with the cable"
    for k in range(1, 6):  # stretch the cable: a stateful gadget commands and catches up
        far = attach + np.array([0.0, 0.0, -0.05 * k])
        longer = g.predict(far, None, h, state)
        new, cmd = g.command(state, longer)
        json.dumps(new)
        if cmd is not None:
            assert isinstance(cmd, GadgetCommand) and cmd.kind in ("wind", "unwind")
            assert cmd.length > 0 and cmd.speed > 0 and cmd.duration > 0
            assert g.check_state(g.apply(state, cmd), longer) is None, \
                "after its command the state agrees with the cable"
        early = g.early_command(state, longer)
        if early is not None:
            e_state, e_cmd = early
            json.dumps(e_state)
            assert isinstance(e_cmd, GadgetCommand) and e_cmd.kind in ("wind", "unwind")
            assert e_cmd.length > 0 and e_cmd.speed > 0
            assert g.check_state(g.apply(state, e_cmd), longer) is None, \
                "after an early command the state agrees with the cable"
        state = new
    shapes = g.viewer_shapes(hands)
    assert shapes and all(isinstance(v, ViewerShape) for v in shapes)
    for v in shapes:
        assert v.kind in ("box", "cylinder", "sphere"), v.kind
        assert np.asarray(v.T_world_shape).shape == (4, 4)
        assert all(x > 0 for x in v.size), "viewer shape sizes are > 0 [m]"
    return g
