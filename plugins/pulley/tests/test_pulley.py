import numpy as np
import pytest
from tamp_tether_pulley import Pulley

from tamp_tether.errors import ScenarioError
from tamp_tether.gadgets import load_gadget
from tamp_tether.gadgets.api import CableShape
from tamp_tether.gadgets.contract import check_gadget_contract

GOOD = {"hand": "assistant.larm", "outlet": [0.0, 0.0, 0.05], "threshold": 0.02,
        "speed": 0.1, "cable_length": 3.0, "min_on_reel": 0.2}


def test_pulley_meets_the_gadget_contract():
    g = check_gadget_contract(Pulley, GOOD, {
        "gadget.hand": {"hand": "master.larm"},
        "gadget.threshold": {"threshold": 0},
        "gadget.speed": {"speed": "fast"},
        "gadget.min_on_reel": {"cable_length": 1.0, "min_on_reel": 2.0},
        "gadget.reel": {"reel": 1},
        "gadget.wind_at": {"wind_at": "early"},
    })
    assert not g.tension_on_release and g.holding_arm() == "assistant.larm"
    assert "over_extension" in g.policies


def test_pulley_is_registered_under_its_name():
    assert isinstance(load_gadget("pulley", GOOD, "s.yaml"), Pulley)


def test_the_source_moves_with_the_hand():
    g = Pulley.from_params(GOOD, "s.yaml")
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.2, 1.4]
    np.testing.assert_allclose(g.source({"assistant.larm": T}), [0.5, 0.2, 1.45])
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(g.source({"assistant.larm": T}), [0.5, 0.2, 1.35])


def _line(length: float) -> CableShape:
    return CableShape(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, length]]))


def test_winding_starts_exactly_when_the_mismatch_reaches_the_threshold():
    g = Pulley.from_params(GOOD, "s.yaml")
    state = g.initial_state(_line(1.0))
    assert state == pytest.approx(1.0)
    lengths = [1.0, 1.005, 1.0199, 1.02, 1.03, 1.025, 1.001, 1.0]
    cmds = []
    for k, length in enumerate(lengths):
        state, cmd = g.command(state, _line(length))
        if cmd:
            cmds.append((k, cmd.kind, round(cmd.length, 6)))
        assert g.check_state(state, _line(length)) is None  # kept within the threshold
    # out by 0.02 at sample 3 (paid out to 1.02), in by 0.02 at sample 7 (wound to 1.0)
    assert cmds == [(3, "unwind", 0.02), (7, "wind", 0.02)]


def test_the_budget_is_a_limit_on_the_cable():
    g = Pulley.from_params(GOOD, "s.yaml")
    assert g.check_shape(_line(2.79)) is None
    assert "budget" in g.check_shape(_line(2.81))
    assert "budget" in g.check_state(2.85, _line(2.85))


@pytest.mark.parametrize(("key", "value"), [("outlet", [0, 0]), ("cable_length", -1),
                                            ("threshold", 1.0), ("hand", None)])
def test_bad_parameters_name_the_key(key, value):
    with pytest.raises(ScenarioError) as err:
        Pulley.from_params({**GOOD, key: value}, "s.yaml")
    assert err.value.key == f"gadget.{key}"


def test_concurrent_winding_is_a_policy_with_the_motor_limits():
    from tamp_tether_pulley import ConcurrentPulley

    g = check_gadget_contract(Pulley, {**GOOD, "winding": "concurrent"},
                              {"gadget.winding": {**GOOD, "winding": "moving"}})
    assert isinstance(g, ConcurrentPulley)
    assert {"over_extension", "concurrent_winding"} <= g.policies
    lim = g.motor_limits()
    assert (lim.speed, lim.slack) == (GOOD["speed"], GOOD["threshold"])
    # stop-and-wind stays the default: the paper's, no motor running with the moves
    stop = Pulley.from_params(GOOD, "s.yaml")
    assert "concurrent_winding" not in stop.policies and stop.motor_limits() is None


def test_early_commands_straighten_the_cable_only_with_wind_at_planned():
    planned = Pulley.from_params(GOOD, "s.yaml")
    paper = Pulley.from_params({**GOOD, "wind_at": "threshold"}, "s.yaml")
    state, cmd = planned.early_command(1.0, _line(1.012))
    assert (cmd.kind, state) == ("unwind", pytest.approx(1.012))
    assert cmd.length == pytest.approx(0.012)
    assert planned.check_state(planned.apply(1.0, cmd), _line(1.012)) is None
    assert planned.early_command(1.0, _line(1.0)) is None  # straight already
    assert paper.early_command(1.0, _line(1.012)) is None
