import pytest

from tamp_tether.task.actions import (
    ActionError,
    CableHold,
    CableRelease,
    Handover,
    Pick,
    Place,
    Release,
    SymbolicState,
    Transfer,
    apply_all,
)

R, L = "master.rarm", "master.larm"


def test_pick_transfer_handover_place_is_consistent():
    s = apply_all(SymbolicState(tool_at="start"), [
        Pick(R, 3, "start"), Transfer(R, "handover/1", air=True), Handover(R, L, 7, "handover/1"),
        Transfer(L, "goal4"), Place(L, "goal4"), Release(L)])
    assert s.holders == frozenset() and s.tool_at == "goal4" and s.resting


@pytest.mark.parametrize("actions, message", [
    ([Place(R, "start")], "place by master.rarm: held by"),
    ([Pick(R, 0, "goal1")], "the tool is at start"),
    ([Pick(R, 0, "start"), Pick(L, 1, "start")], "must rest free"),
    ([Pick(R, 0, "start"), Handover(R, L, 1, "start")], "handover at start"),
    ([Pick(R, 0, "start"), Transfer(L, "goal1")], "transfer by master.larm"),
    ([CableRelease("assistant.larm")], "the cable is not held"),
    ([CableHold("assistant.larm"), CableHold("assistant.larm")], "already held"),
])
def test_inconsistent_sequences_are_caught_with_the_action_index(actions, message):
    with pytest.raises(ActionError) as err:
        apply_all(SymbolicState(tool_at="start"), actions)
    assert message in str(err.value)
    assert f"action {len(actions) - 1}" in str(err.value)
