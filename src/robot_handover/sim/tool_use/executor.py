"""Old home of paper 004's executor, now :mod:`robot_handover.episode.tool_use.executor`
(written against :class:`~robot_handover.robot.tool_use.ToolUseWorld`); its names stay
importable from here. A re-export only (tests/test_layers.py keeps it so)."""

from robot_handover.episode.tool_use.executor import (  # noqa: F401
    ExecutionResult,
    ExecutorConfig,
    execute,
    execute_no_tool,
    execute_with_tool,
    run_skill_path,
)
