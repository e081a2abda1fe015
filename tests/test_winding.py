"""Where the robots stop to wind (cable/winding.py): the schedule of least cost, with
a command wherever the gadget asks for one."""

import numpy as np
import pytest
from tamp_tether_pulley import Pulley

from tamp_tether.cable.winding import schedule
from tamp_tether.gadgets.api import CableShape

#: The cable's length at each step [m]: it grows by 4.5 cm in all; the robots stand
#: still anyway at step 2 (cost 0), stopping anywhere else costs 1 s.
LENGTHS = [1.0, 1.01, 1.019, 1.025, 1.03, 1.038, 1.045]
COSTS = [1.0, 1.0, 0.0, 1.0, 1.0, 1.0, 1.0]


def _shapes(lengths):
    return [CableShape(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, L]])) for L in lengths]


def _pulley(wind_at):
    return Pulley.from_params({"hand": "assistant.rarm", "threshold": 0.02, "speed": 0.1,
                               "wind_at": wind_at}, "test")


def _replayed(gadget, lengths, chain):
    """The paid-out length after each step with the chain's commands; checks that
    every step the gadget's own rule needs a command has one."""
    paid = lengths[0]
    at = {k: (state, cmd) for k, state, cmd, _ in chain}
    for k, L in enumerate(lengths):
        _, asked = gadget.command(paid, CableShape(np.array([[0, 0, 0], [0, 0, L]], float)))
        if asked is not None:
            assert k in at, f"no command at step {k}, where the cable is threshold off"
        if k in at:
            paid = at[k][0]
            assert paid == pytest.approx(L)
        assert abs(L - paid) <= 0.02 + 0.007  # within the threshold and one step
    return paid


def test_the_paper_rule_stops_where_the_cable_first_is_threshold_off():
    g = _pulley("threshold")
    chain = schedule(g, LENGTHS[0], _shapes(LENGTHS), COSTS)
    assert [k for k, *_ in chain] == [3, 6]
    assert not any(early for *_, early in chain)
    _replayed(g, LENGTHS, chain)


def test_planned_stops_wind_early_where_the_robots_stand_still_anyway():
    g = _pulley("planned")
    chain = schedule(g, LENGTHS[0], _shapes(LENGTHS), COSTS)
    # early at the step where the robots stand still, then once more early at step 4,
    # after which the cable is never 2 cm off: one stop where they move instead of two,
    # and 3.0 cm of cable moved instead of 4.5 (1.3 s against 2.45 s in all)
    assert [(k, early) for k, _, _, early in chain] == [(2, True), (4, True)]
    assert chain[0][2].kind == "unwind" and chain[0][2].length == pytest.approx(0.019)
    _replayed(g, LENGTHS, chain)


def test_with_every_stop_alike_the_planned_schedule_has_the_fewest_stops():
    flat = [1.0] * len(LENGTHS)
    paper = schedule(_pulley("threshold"), LENGTHS[0], _shapes(LENGTHS), flat)
    planned = schedule(_pulley("planned"), LENGTHS[0], _shapes(LENGTHS), flat)
    # two stops either way (the cable grows by more than twice the threshold), but the
    # planned ones move less cable: 1 cm early at step 1, then 2 cm when step 4 asks
    assert len(planned) == len(paper) == 2
    assert [(k, early) for k, _, _, early in planned] == [(1, True), (4, False)]
    moved = [sum(c.length for _, _, c, _ in chain) for chain in (planned, paper)]
    assert moved == pytest.approx([0.03, 0.045])
    _replayed(_pulley("planned"), LENGTHS, planned)
