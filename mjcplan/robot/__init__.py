"""The robot: kinematics of the mobile xArm7 and its motion along an object path (paper eq. 3;
docs/design.md §8).

- :mod:`~mjcplan.robot.kinematics`: the planning model (base slide, arm, fingers), IK with mink;
- :mod:`~mjcplan.robot.limits`: mink limits of our own: joint torques under the hand's wrench, the base's step;
- :mod:`~mjcplan.robot.motion`: differential IK per path step with those limits (the robot-motion stage).
"""
