"""Joint-space motion: OMPL free moves and straight-line Cartesian moves."""
