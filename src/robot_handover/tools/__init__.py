"""Tools as data (layer 2): the ToolModel, a library of procedural tools, loaders
for the Workshop Tools format and for plain mesh files, one registry for all.

    >>> from robot_handover.tools import get_tool, list_tools
    >>> list_tools()[:3]
    ['chisel', 'hammer', 'knife']
    >>> round(get_tool("screwdriver").mass_kg, 2)
    0.1
"""

from robot_handover.tools.library import LIBRARY, build, library_names  # noqa: F401
from robot_handover.tools.loaders import (  # noqa: F401
    WorkshopCloud,
    default_workshop_root,
    load_mesh_tool,
    load_workshop_cloud,
    load_workshop_tool,
    workshop_tool_names,
)
from robot_handover.tools.model import FUNCTIONAL, HANDLE, ToolModel, ToolPart  # noqa: F401
from robot_handover.tools.registry import get_tool, list_tools  # noqa: F401
