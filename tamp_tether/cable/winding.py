"""The ``over_extension`` policy: the gadget's motor commands along the slider's steps.

For a gadget with state (a motorized pulley: the cable paid out), the cable
predicted at every step of the slider plan, in execution order (transition steps
included), is given to :meth:`Gadget.command` with the state so far; a command it
returns runs at that step before the motion continues (the master and the
slider wait; the timing stage inserts the wait). The state at the start comes
from :meth:`Gadget.initial_state` with the cable at the first step.

With the ``concurrent_winding`` policy there are no commands at the steps: the
motor runs while the robots move, and the timing stage derives its profile
(:mod:`tamp_tether.timing.motor`); only the state at the start is made here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from tamp_tether.cable.slider import AssistantPlan
from tamp_tether.gadgets.api import CableShape, Gadget, GadgetCommand


@dataclass(frozen=True)
class StepCommand:
    """A gadget command at one slider step.

    Attributes:
        step: Index into ``AssistantPlan.steps``.
        sample: The master sample of that step.
        command: What the gadget does.
        state: The gadget state once it is done (JSON-serialisable).
        length: The cable's geometric length there [m].
    """

    step: int
    sample: int
    command: GadgetCommand
    state: Any
    length: float


def plan_commands(gadget: Gadget, plan: AssistantPlan) -> tuple[Any, tuple[StepCommand, ...]]:
    """(initial state, commands in step order)."""
    if "over_extension" not in gadget.policies:
        return gadget.initial_state(None), ()
    if not plan.steps:
        return gadget.initial_state(None), ()
    # each step carries the cable the slider planner predicted there
    initial = state = gadget.initial_state(CableShape(plan.steps[0].cable))
    if "concurrent_winding" in gadget.policies:
        return initial, ()
    out: list[StepCommand] = []
    for k, st in enumerate(plan.steps):
        shape = CableShape(st.cable)
        state, cmd = gadget.command(state, shape)
        if cmd is not None:
            out.append(StepCommand(k, st.sample, cmd, state, float(shape.length)))
    return initial, tuple(out)

