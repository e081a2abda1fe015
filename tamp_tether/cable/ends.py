"""Where the collision-checked cable stops short of the points it is fixed to.

A straight cable touches what it is fixed to: the tool at its exit, the
slider, the gadget's outlet. The capsules used in collision and clearance
queries therefore start and end a little away from those points. At the tool
the exit zone is longer: there the bend limit (cable within ``max_bend`` of the
exit axis) keeps the cable off the tool, and a clearance measured there would
only be the distance to the surface the cable leaves from.

One set of numbers for every stage (the assistant planner, the cable judge,
the holds, the validator), so they agree on what "the cable touches something"
means; and, last, the slack a cable wound on command may have between commands.
"""

from __future__ import annotations

import numpy as np

#: Lengths [m] of the cable not collision-checked at the tool exit, at each end
#: of the slider and at the source.
TRIM_TOOL, TRIM_SLIDER, TRIM_SOURCE = 0.03, 0.005, 0.01
#: Length [m] at the tool exit left out of the cable's clearance (the cable margins
#: of the slider's poses, the validator's cable class): at the largest candidate angle
#: (60 deg from the exit axis) the cable is 3 cm off a flat exit face there.
MARGIN_EXIT = 0.06
#: With a gadget that winds the cable on command (``over_extension``), the cable may
#: be off by the gadget's threshold plus this much [m] between two commands (the
#: validator's slack). A command is made at a slider step, when the cable there is a
#: threshold off; so no single step may change the cable's length by more than this.
WINDING_SLACK = 0.03


def past_exit(p0, p1):
    """The start of the part beyond ``MARGIN_EXIT`` from the tool of the tool -> slider
    capsule axis p0 -> p1 (p0 is ``TRIM_TOOL`` from the tool); None when the axis ends
    within 1 mm of that (nothing of it is measured)."""
    d = p1 - p0
    length = float(np.linalg.norm(d))
    skip = MARGIN_EXIT - TRIM_TOOL
    if length <= skip + 1e-3:
        return None
    return p0 + d * (skip / length)
