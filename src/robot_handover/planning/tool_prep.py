"""The tool an episode or a plan works with: loaded, given a mass, and segmented into a
handle and a functional part when it has no labels (layer 5).

One path for ``handover demo``, ``batch`` and ``plan``:

1. :func:`robot_handover.tools.registry.get_tool` loads the tool (library name,
   Workshop folder or mesh file; a mesh is checked for units and size and repaired,
   :mod:`robot_handover.tools.mesh_checks`), with a user-given mass if any.
2. A tool without a part of role "handle" (a bare mesh), or any tool when
   ``infer_parts`` is set, gets its parts inferred from its shape
   (:func:`robot_handover.planning.handle_inference.tool_with_inferred_parts`). An
   inference whose confidence is below :data:`MIN_INFERENCE_CONFIDENCE` is refused
   with its reason unless the user confirmed it (``infer_parts=True``, the CLI's
   ``--infer-parts``): offering a part that may be the working end to a person's hand is
   the failure this rule prevents. A confirmed inference is used as inferred.
3. The prepared tool is cached on disk by the mesh's content and the options
   (:mod:`robot_handover.planning.tool_cache`), so the second episode or plan of a new
   mesh does not repeat the repair and the inference.
"""

from __future__ import annotations

from dataclasses import replace

from robot_handover.planning.handle_inference import tool_with_inferred_parts
from robot_handover.tools.model import ToolModel
from robot_handover.tools.registry import get_tool

#: Least confidence of an inferred handle used without the user's confirmation. An
#: inference whose two ends look alike has confidence 0.5 at most (a ruler, closed
#: pliers), so 0.6 refuses those.
MIN_INFERENCE_CONFIDENCE = 0.6

#: The keys of a scenario's ``options`` that :func:`prepare_tool` takes.
TOOL_OPTIONS = ("units", "mass_kg", "infer_parts")


class PartInferenceRefused(ValueError):
    """The parts of a tool could not be inferred with enough confidence (the reason named)."""


def prepare_tool(spec: str, units: str | None = None, mass_kg: float | None = None,
                 infer_parts: bool = False, min_confidence: float = MIN_INFERENCE_CONFIDENCE) -> ToolModel:
    """The tool ``spec`` ready for planning (see the module docstring).

    Args:
        spec: a library name, ``workshop:<tool>``, a Workshop folder or a mesh file.
        units: a mesh file's units ("m", "cm", "mm"), None: metres, size-checked.
        mass_kg: the tool's known mass [kg], or None.
        infer_parts: infer the parts even when labelled, and accept a low-confidence
            inference (the user confirms it).

    Returns:
        the tool; when inferred, ``info["inferred_parts"]`` holds the confidence, the
        reason and the handle's interval along the primary axis [m].

    Raises:
        PartInferenceRefused: the inference's confidence is below ``min_confidence`` and
            ``infer_parts`` is False.
        ValueError, KeyError, FileNotFoundError: from loading (named).
    """
    from robot_handover.planning.tool_cache import cached_prepare

    return cached_prepare(spec, units, mass_kg, infer_parts, min_confidence, _prepare)


def _prepare(spec: str, units: str | None, mass_kg: float | None, infer_parts: bool,
             min_confidence: float) -> ToolModel:
    tool = get_tool(spec, units=units, mass_kg=mass_kg)
    if not infer_parts and tool.parts_with_role("handle"):
        return tool
    try:
        inferred, inf = tool_with_inferred_parts(tool)
    except ValueError as e:
        raise PartInferenceRefused(f"tool {tool.name!r} has no labelled handle and its parts cannot be inferred: {e}") from None
    note = {"confidence": round(float(inf.confidence), 3), "reason": inf.reason,
            "handle_interval_m": [float(v) for v in inf.handle_interval_m], "confirmed": bool(infer_parts)}
    if inf.confidence < min_confidence and not infer_parts:
        raise PartInferenceRefused(
            f"tool {tool.name!r} has no labelled handle and the handle inferred from its shape is uncertain "
            f"(confidence {inf.confidence:.2f} < {min_confidence:.2f}: {inf.reason}); offering a part that may be "
            f"its working end to a hand is refused. Label the parts (a <mesh>.parts.json sidecar) or confirm the "
            f"inference with --infer-parts")
    return replace(inferred, info={**tool.info, "inferred_parts": note})
