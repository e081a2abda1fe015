"""The ``over_extension`` policy: the gadget's motor commands along the slider's steps.

For a gadget with state (a motorized pulley: the cable paid out), the cable
predicted at every step of the slider plan, in execution order (transition steps
included), is given to :meth:`Gadget.command` with the state so far; a command it
returns runs at that step before the motion continues (the master and the
slider wait; the timing stage inserts the wait). The state at the start comes
from :meth:`Gadget.initial_state` with the cable at the first step.

A gadget that offers :meth:`Gadget.early_command` lets the robots stop before the
step that needs a command: where they stand still anyway, or a little early so
that fewer stops follow. Where they stop is then planned over the whole plan:
the schedule of fewest seconds (each command's motor time plus what stopping
costs at its step, ``stop_cost``), with a command at every step where
:meth:`Gadget.command`, replayed from the last command, asks for one. Without
early commands (or with one offered nowhere) that is exactly the step-by-step
schedule above.

With the ``concurrent_winding`` policy there are no commands at the steps: the
motor runs while the robots move, and the timing stage derives its profile
(:mod:`tamp_tether.timing.motor`); only the state at the start is made here.
"""

from __future__ import annotations

from collections.abc import Sequence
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
        early: Run before the gadget asked for it (:meth:`Gadget.early_command`).
    """

    step: int
    sample: int
    command: GadgetCommand
    state: Any
    length: float
    early: bool = False


def plan_commands(gadget: Gadget, plan: AssistantPlan,
                  stop_cost: Sequence[float] | None = None
                  ) -> tuple[Any, tuple[StepCommand, ...]]:
    """(initial state, commands in step order).

    ``stop_cost``: per slider step, the seconds stopping the robots there costs
    beyond the command's own time (0 where they stand still anyway); None: every
    stop costs the same, so the schedule has the fewest commands and, among those,
    the least motor time."""
    if not gadget.winds_on_command:
        return gadget.initial_state(None), ()
    if not plan.steps:
        return gadget.initial_state(None), ()
    # each step carries the cable the slider planner predicted there
    shapes = [CableShape(st.cable) for st in plan.steps]
    initial = gadget.initial_state(shapes[0])
    if "concurrent_winding" in gadget.policies:
        return initial, ()
    costs = [1.0] * len(shapes) if stop_cost is None else [float(c) for c in stop_cost]
    if len(costs) != len(shapes):
        raise ValueError(f"stop_cost has {len(costs)} entries for {len(shapes)} slider steps")
    out = []
    for k, state, cmd, early in schedule(gadget, initial, shapes, costs):
        out.append(StepCommand(k, plan.steps[k].sample, cmd, state, float(shapes[k].length),
                               early))
    return initial, tuple(out)


def schedule(gadget: Gadget, initial: Any, shapes: Sequence[CableShape],
              costs: Sequence[float]) -> list[tuple[int, Any, GadgetCommand, bool]]:
    """The commands (step, state after, command, early) of least total cost.

    A shortest path over the steps: from the start or a command at step a, the
    gadget's own ``command`` is replayed from the state there; the first step where
    it asks for a command ends the stretch (that command must run), and every step
    before it may instead take the gadget's early command. Steps are visited in
    order, so each one's state and cost are final when its stretch is explored
    (ties keep the earlier predecessor: the plan is the same on every run)."""
    n = len(shapes)
    start = -1
    best: dict[int, float] = {start: 0.0}
    came: dict[int, tuple[int, Any, GadgetCommand, bool]] = {}
    state_at: dict[int, Any] = {start: initial}
    finish: tuple[float, int] | None = None
    for a in [start, *range(n)]:
        if a not in best:
            continue
        base, state = best[a], state_at[a]
        forced = False
        for s in range(a + 1, n):
            state, cmd = gadget.command(state, shapes[s])
            if cmd is not None:
                option: tuple[Any, GadgetCommand] | None = (state, cmd)
                forced = True
            else:
                option = gadget.early_command(state, shapes[s])
            if option is not None:
                c = base + option[1].duration + costs[s]
                if s not in best or c < best[s]:
                    best[s] = c
                    state_at[s] = option[0]
                    came[s] = (a, option[0], option[1], not forced)
            if forced:
                break
        if not forced and (finish is None or base < finish[0]):
            finish = (base, a)
    assert finish is not None  # the last step reached always finishes
    chain: list[tuple[int, Any, GadgetCommand, bool]] = []
    k = finish[1]
    while k != start:
        a, state, cmd, early = came[k]
        chain.append((k, state, cmd, early))
        k = a
    return chain[::-1]
