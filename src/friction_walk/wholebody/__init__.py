"""Whole-body planning (paper IV-B, IV-C; DESIGN.md section 4): a footstep plan becomes a dense,
dynamically stabilized joint trajectory.

    plan ─► schedule (2 waypoints per stance) ─► initial guess (leg IK) ─► SQP on eq. (6)
         ─► cubic Hermite interpolation ─► FFT ZMP compensation ─► f_cost, f_RCOF

Entry point: ``WholeBodyPlanner(robot, params, scenario).plan(footstep_plan) -> WholeBodyResult``.
Imports no ROS module.
"""

from friction_walk.wholebody.params import WholeBodyParams, load_wholebody_params
from friction_walk.wholebody.pipeline import WholeBodyError, WholeBodyPlanner, WholeBodyResult
from friction_walk.wholebody.sqp import SQPReport

__all__ = ["SQPReport", "WholeBodyError", "WholeBodyParams", "WholeBodyPlanner", "WholeBodyResult",
           "load_wholebody_params"]
