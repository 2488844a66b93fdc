"""Robot kinematics (layer 1b, above geometry): forward and inverse kinematics on the
robot's MuJoCo model, used by planning (is a pose reachable?) and control (closed-loop
IK at control rate). MuJoCo serves here as a kinematics engine only; the simulated world
stays in ``sim``."""
