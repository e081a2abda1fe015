"""tamp-tether: task and motion planning for tethered tools with four arms.

The pipeline (one direction):
``Scenario -> World -> TaskPlan -> grounded motion -> AssistantPlan -> TimedPlan
-> ValidationReport -> plan file``. See ``docs/architecture.md``.
"""

__version__ = "0.1.0"
