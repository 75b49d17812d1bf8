"""Grasping: antipodal grasps annotated on the object, kept where the robot reaches them without
collision at both start and goal, best first (paper Sec. IV.B, Fig. 5b).

- :mod:`~mjcplan.grasping.grasps`: a grasp, its check at a pose, a candidate, the filter's report;
- :mod:`~mjcplan.grasping.annotation`: antipodal annotation on the mesh (cached on disk);
- :mod:`~mjcplan.grasping.rays`, :mod:`~mjcplan.grasping.overlap`: the geometry kernels annotation uses;
- :mod:`~mjcplan.grasping.feasibility`: a grasp at a pose: gripper collision, reach, IK, robot collision;
- :mod:`~mjcplan.grasping.probes`: the least hand force along the start-to-goal motion (the score's lever);
- :mod:`~mjcplan.grasping.ranking`: the score and the lazy best-first ranking (:func:`candidate_grasps`).
"""

from mjcplan.grasping.grasps import Grasp, GraspCandidate, GraspReport, PoseCheck  # noqa: F401
from mjcplan.grasping.ranking import LazyCandidates, candidate_grasps, filter_grasps  # noqa: F401
