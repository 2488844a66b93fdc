"""Configurations as plain JSON-able data and back: a record keeps its scenario's resolved
configuration (:func:`config_to_dict`) and ``handover replay`` rebuilds it from there
(:func:`config_from_dict`), so that an episode re-runs exactly."""

from __future__ import annotations

import dataclasses
import types
import typing

import numpy as np


def config_to_dict(cfg) -> dict:
    """A (nested) dataclass as plain JSON-able data."""
    def conv(v):
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [conv(x) for x in v]
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        if isinstance(v, (np.floating, np.integer)):
            return v.item()
        return v
    return conv(cfg)


def config_from_dict(cls, data: dict):
    """Rebuild a (nested) frozen dataclass of type ``cls`` from :func:`config_to_dict` output."""
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        v, tp = data[f.name], hints[f.name]
        if typing.get_origin(tp) in (typing.Union, types.UnionType):  # ``X | None``: the dataclass X
            tp = next((a for a in typing.get_args(tp) if dataclasses.is_dataclass(a)), tp)
        if dataclasses.is_dataclass(tp) and isinstance(v, dict):
            v = config_from_dict(tp, v)
        elif isinstance(v, list):
            v = tuple(tuple(x) if isinstance(x, list) else x for x in v)
        kwargs[f.name] = v
    return cls(**kwargs)
