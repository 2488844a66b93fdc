"""Shared test set-up: headless rendering and quiet MuJoCo spec warnings."""

import os
import warnings

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
warnings.filterwarnings("ignore", message=".*Attach conflict.*")
warnings.filterwarnings("ignore", message=".*empty prefix.*")
