"""Paper 004's tool use run on a robot (episode layer): the kinematics of its planning
(:mod:`.kinematics`), joint motions ticked on the cell (:mod:`.motion`) and the executor of
the bare-hand and tool skills (:mod:`.executor`), all written against
:class:`~robot_handover.robot.tool_use.ToolUseWorld`; the simulated cell lives in
:mod:`robot_handover.sim.tool_use`."""
