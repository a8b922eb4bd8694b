"""Mission control: the mission lifecycle and the 15 Hz planner loop."""
