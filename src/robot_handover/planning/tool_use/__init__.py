"""Tool recognition and use without tool learning (paper 004): knowing that a tool is
needed (constrained kinematics, eq 6), recognising functionality (hand skeleton vs
object OPD, eq 1), estimating augmentation (tool stick, eqs 8-9), the tool-hand
transform (eq 10) and the prior no-tool skills' via-points."""
