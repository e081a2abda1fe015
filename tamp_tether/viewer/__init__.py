"""Looking at a plan: the HTML replay (reads plan files, never the planner)."""
