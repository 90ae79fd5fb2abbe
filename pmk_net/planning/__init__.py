"""Task planning over PMK answers: a PDDL domain from the task's atomic functions, a problem
from the situation PMK describes, solved with pyperplan's FF heuristic (docs/planning.md)."""

from pmk_net.planning.model import Arm, Goal, Location, Plan, Robot, Situation, Step
from pmk_net.planning.solve import plan

__all__ = ["Arm", "Goal", "Location", "Plan", "Robot", "Situation", "Step", "plan"]
