"""``handover tools``: list the known tools and show what is known about one."""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

DESCRIPTION = """List the tools the library knows, or show one tool's parts, bounds and mass properties.

A tool is a procedural library name (see `handover tools list`), a Workshop Tools
folder (or `workshop:<tool>` for one of ../shared/datasets/workshop-tools, or
$HANDOVER_WORKSHOP_TOOLS), or a mesh file (.stl, .obj, .ply; metres unless --units).
`show` prints a mesh file's repair, where its mass comes from (a convex hull when the
mesh stays open after repair), and its inferred parts with their confidence.
"""

EPILOG = """examples:
  handover tools list                         procedural tools (and Workshop tools when present)
  handover tools list --json                  the same as JSON
  handover tools show screwdriver             parts with roles and hazards, bounds, mass, COM, inertia
  handover tools show workshop:hammer         a tool of the Workshop Tools data set
  handover tools show path/to/tool.stl --json a mesh file, printed as JSON
  handover tools show scan.stl --units mm --mass 0.3 --infer-parts
"""


def tool_summary(tool: Any) -> dict[str, Any]:
    """One row of ``tools list``: name, parts, mass [kg], length [m] (largest extent)."""
    b = tool.bounds_m()
    return {
        "name": tool.name,
        "parts": [p.name for p in tool.parts],
        "mass_kg": round(float(tool.mass_kg), 4),
        "length_m": round(float(np.max(b[1] - b[0])), 4),
        "source": tool.source,
    }


def tool_details(tool: Any) -> dict[str, Any]:
    """Everything ``tools show`` prints, as plain JSON-able values (SI units)."""
    b = tool.bounds_m()
    parts = []
    for p in tool.parts:
        pb = p.mesh.bounds
        parts.append({
            "name": p.name,
            "role": p.role,
            "hazardous": bool(p.hazardous),
            "faces": int(len(p.mesh.faces)),
            "bounds_m": np.round(pb, 5).tolist(),
            "extents_m": np.round(pb[1] - pb[0], 5).tolist(),
        })
    out = {
        "name": tool.name,
        "source": tool.source,
        "mass_kg": float(tool.mass_kg),
        "com_tool_m": np.round(tool.com_tool_m, 6).tolist(),
        "inertia_com_kgm2": np.round(tool.inertia_com_kgm2, 9).tolist(),
        "bounds_m": np.round(b, 5).tolist(),
        "extents_m": np.round(b[1] - b[0], 5).tolist(),
        "friction": float(tool.friction),
        "parts": parts,
        "T_tool_humangrasp": None if tool.T_tool_humangrasp is None else np.round(tool.T_tool_humangrasp, 6).tolist(),
        "info": json.loads(json.dumps(tool.info, default=float)),
    }
    return out


def _cmd_list(args: argparse.Namespace) -> int:
    from robot_handover.tools import get_tool, list_tools

    rows = [tool_summary(get_tool(n)) | {"id": n} for n in list_tools(include_workshop=not args.no_workshop)]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'tool':28s} {'mass kg':>8s} {'length m':>9s}  parts")
    for r in rows:
        print(f"{r['id']:28s} {r['mass_kg']:8.3f} {r['length_m']:9.3f}  {', '.join(r['parts'])}")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from robot_handover.planning.tool_prep import prepare_tool

    d = tool_details(prepare_tool(args.tool, units=args.units, mass_kg=args.mass, infer_parts=args.infer_parts))
    if args.json:
        print(json.dumps(d, indent=2))
        return 0
    f3 = lambda v: "[" + ", ".join(f"{x:+.4f}" for x in v) + "]"  # noqa: E731
    print(f"tool      {d['name']}  ({d['source']})")
    info = d["info"]
    print(f"mass      {d['mass_kg']:.4f} kg" + (f"  ({info['mass_source']})" if "mass_source" in info else ""))
    if "mass_note" in info:
        print(f"          NOTE: {info['mass_note']}")
    if "repair" in info:
        r = info["repair"]
        print(f"repair    closed {r['watertight_before']} -> {r['watertight_after']}, vertices {r['vertices_before']} -> "
              f"{r['vertices_after']}, faces {r['faces_before']} -> {r['faces_after']}"
              + (", holes filled" if r["holes_filled"] else ""))
    if "decimated_from_faces" in info:
        print(f"decimated {info['decimated_from_faces']} -> {info['decimated_to_faces']} faces")
    if "inferred_parts" in info:
        ip = info["inferred_parts"]
        print(f"parts     inferred from the shape, confidence {ip['confidence']:.2f}"
              + (" (confirmed with --infer-parts)" if ip["confirmed"] else "") + f": {ip['reason']}")
    print(f"extents   {f3(d['extents_m'])} m   bounds min {f3(d['bounds_m'][0])} max {f3(d['bounds_m'][1])}")
    print(f"COM       {f3(d['com_tool_m'])} m (tool frame)")
    print("inertia   about the COM [kg m^2]:")
    for row in d["inertia_com_kgm2"]:
        print("          " + "  ".join(f"{x:+.3e}" for x in row))
    print("parts:")
    for p in d["parts"]:
        hz = "  HAZARDOUS" if p["hazardous"] else ""
        print(f"  {p['name']:16s} {p['role']:10s} extents {f3(p['extents_m'])} m, {p['faces']} faces{hz}")
    T = d["T_tool_humangrasp"]
    if T is None:
        print("grasp     (no human grasp frame known)")
    else:
        print(f"grasp     human grasp frame origin {f3(np.asarray(T)[:3, 3])} m; rotation rows:")
        for row in np.asarray(T)[:3, :3]:
            print("          " + "  ".join(f"{x:+.3f}" for x in row))
    return 0


def register(subparsers: Any) -> None:
    """Add ``tools list`` and ``tools show`` to the ``handover`` command."""
    p = subparsers.add_parser(
        "tools",
        help="list the known tools, show one tool",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="tools_command", metavar="SUBCOMMAND")
    pl = sub.add_parser(
        "list", help="name, parts, mass and length of each tool", description="List the known tools.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    pl.add_argument("--json", action="store_true", help="print JSON instead of a table")
    pl.add_argument("--no-workshop", action="store_true", help="only the procedural tools")
    pl.set_defaults(func=_cmd_list)
    ps = sub.add_parser(
        "show", help="parts, bounds, mass properties and grasp frame of one tool",
        description="Show one tool: NAME (procedural or workshop:<tool>) or PATH (Workshop folder, mesh file).",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ps.add_argument("tool", metavar="NAME|PATH", help="library name, workshop:<tool>, Workshop folder, or mesh file")
    ps.add_argument("--json", action="store_true", help="print JSON")
    ps.add_argument("--units", default=None, choices=("mm", "cm", "m"),
                    help="a mesh file's length unit (default: metres, refused when the size is no hand tool's)")
    ps.add_argument("--mass", type=float, default=None, metavar="KG", help="the tool's known mass [kg]")
    ps.add_argument("--infer-parts", action="store_true",
                    help="infer handle and functional part from the shape, and accept a low-confidence inference")
    ps.set_defaults(func=_cmd_show)

    def _no_sub(args: argparse.Namespace) -> int:
        p.print_help()
        return 2

    p.set_defaults(func=_no_sub)
