"""Planning: the object motion in the crust and the loop of the paper's Fig. 2 (Sec. IV.B; docs/design.md §7).

- :mod:`~mjcplan.planning.request`: what :func:`mjcplan.plan` is asked (checked once);
- :mod:`~mjcplan.planning.space`: the object-pose space (metric, steering, edges, path length);
- :mod:`~mjcplan.planning.constraints`: the node and edge checks: reach, crust, force QP, kinetic friction;
- :mod:`~mjcplan.planning.samplers`: the paper's uniform sampler and our crust projection, by name;
- :mod:`~mjcplan.planning.rrt`, :mod:`~mjcplan.planning.tree`: RRT-Connect and shortcutting, free of physics;
- :mod:`~mjcplan.planning.ompl_problem`, :mod:`~mjcplan.planning.ompl_planner`: the same problem for OMPL's
  planners (``plan(planner="ompl:NAME")``, the ``[ompl]`` extra; docs/design.md §13);
- :mod:`~mjcplan.planning.executed`: the path settled onto its supports, the forces as executed;
- :mod:`~mjcplan.planning.pipeline`: grasp after grasp until the object and robot motions succeed;
- :mod:`~mjcplan.planning.plan`: what it returns (:class:`ManipulationPlan`, :class:`GraspAttempt`, :class:`PlanFailure`);
- :mod:`~mjcplan.planning.check`: before planning, can the task be attempted at all.
"""

from mjcplan.planning.pipeline import plan  # noqa: F401
from mjcplan.planning.plan import GraspAttempt, ManipulationPlan, PlanFailure  # noqa: F401
from mjcplan.planning.request import PlanningRequest  # noqa: F401
from mjcplan.planning.space import PoseSpace  # noqa: F401
