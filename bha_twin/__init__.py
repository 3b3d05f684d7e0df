"""The robot side of the BHA digital twin: geometry, constant-curvature kinematics, actuation
ranges, the CC plant and the MuJoCo twin."""
