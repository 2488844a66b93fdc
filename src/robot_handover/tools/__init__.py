"""Tools as data (layer 2): the ToolModel, a library of procedural tools, loaders
for the Workshop Tools format and for plain mesh files.

    >>> from robot_handover.tools import get_tool, list_tools
    >>> list_tools()[:3]
    ['chisel', 'hammer', 'knife']
    >>> get_tool("screwdriver").mass_kg  # doctest: +ELLIPSIS
    0.09...
"""

from robot_handover.tools.model import FUNCTIONAL, HANDLE, ToolModel, ToolPart  # noqa: F401
from robot_handover.tools.library import LIBRARY, build, library_names  # noqa: F401
