"""Task planning: candidate task plans for a Problem."""

from services.planner.task_planning.kstar import TaskPlanningError, TaskPlans, canonical, plan_topk

__all__ = ["TaskPlanningError", "TaskPlans", "canonical", "plan_topk"]
