"""The local stack of the planner service: processes, their commands, CLI hooks."""
