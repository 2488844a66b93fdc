"""Checks of command-line values shared by the commands (seeds, seed sets, video paths).

Each raises :class:`~robot_handover.errors.ConfigError` naming the value and what was
expected; as an argparse ``type=`` the seed check ends in argparse's usage error (exit 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from robot_handover.errors import ConfigError

#: Largest seed accepted (numpy's and the cell's generators take 32-bit seeds everywhere).
MAX_SEED = 2**32 - 1
#: Most episodes one seed set may name (a typo such as ``0-99999999`` is refused, not run).
MAX_SEEDS = 100_000
#: Suffixes the MP4 writer (imageio-ffmpeg, libx264) can produce.
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov", ".avi")


def _seed(text: str, what: str) -> int:
    t = text.strip()
    if not t.isdigit() or not t.isascii():
        raise ConfigError(f"{what}: expected a non-negative integer seed, got {text!r}")
    v = int(t)
    if v > MAX_SEED:
        raise ConfigError(f"{what}: seed {v} is larger than {MAX_SEED}")
    return v


def seed_value(text: str) -> int:
    """argparse ``type=`` for one seed: a non-negative integer up to :data:`MAX_SEED`."""
    try:
        return _seed(text, "seed")
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def parse_seeds(text: str, option: str = "--seeds") -> list[int]:
    """``'A-B'`` (inclusive, A <= B) or ``'A,B,C'`` (distinct) as a list of seeds.

    Raises:
        ConfigError: not of either form, a reversed or empty range, a repeated seed, a
            negative or non-integer seed, or more than :data:`MAX_SEEDS` seeds.
    """
    form = f"{option} must look like '0-19' or '1,4,7' (non-negative integers)"
    t = text.strip()
    if not t:
        raise ConfigError(f"{form}, got {text!r}")
    if "-" in t and "," not in t:
        a_text, _, b_text = t.partition("-")
        if not a_text.strip() or not b_text.strip():
            raise ConfigError(f"{form}, got {text!r}")
        a, b = _seed(a_text, option), _seed(b_text, option)
        if b < a:
            raise ConfigError(f"{option} {text!r} is an empty range: {b} < {a} (write the smaller seed first)")
        if b - a + 1 > MAX_SEEDS:
            raise ConfigError(f"{option} {text!r} names {b - a + 1} seeds; at most {MAX_SEEDS}")
        return list(range(a, b + 1))
    parts = t.split(",")
    if any(not p.strip() for p in parts):
        raise ConfigError(f"{form}, got {text!r} (an empty item)")
    seeds = [_seed(p, option) for p in parts]
    if len(set(seeds)) != len(seeds):
        dup = sorted({s for s in seeds if seeds.count(s) > 1})
        raise ConfigError(f"{option} {text!r} repeats seed(s) {dup}; each seed runs once")
    if len(seeds) > MAX_SEEDS:
        raise ConfigError(f"{option} names {len(seeds)} seeds; at most {MAX_SEEDS}")
    return seeds


def check_video_path(path: Path | None, overwrite: bool = False) -> Path | None:
    """``--video``: a path with a video suffix, not a folder, not an existing file unless
    ``overwrite``; its folder is created."""
    if path is None:
        return None
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ConfigError(f"--video {path}: expected a video file ending in {', '.join(VIDEO_SUFFIXES)}, "
                          f"got suffix {path.suffix or '(none)'!r}")
    if path.is_dir():
        raise ConfigError(f"--video {path} is a folder; expected a file such as {path / 'episode.mp4'}")
    if path.exists() and not overwrite:
        raise ConfigError(f"--video {path} exists; choose another name or pass --overwrite")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"--video {path}: {parent} is a file, not a folder")
            break
    return path


def positive_int(text: str) -> int:
    """argparse ``type=`` for a count (episodes, trials, scenes...): an integer >= 1."""
    t = text.strip()
    if not t.isascii() or not t.isdigit() or int(t) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(t)
