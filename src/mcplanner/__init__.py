"""MCPlanner: Multi-scale Consistency Planning with a single GCTM, in JAX."""

import os

__version__ = '0.1.0'

# MuJoCo picks its OpenGL backend on first import; without a display, EGL renders offscreen (the frames of
# manipulation episodes, evaluation/frames.py). A MUJOCO_GL the user set wins.
if not os.environ.get('DISPLAY'):
    os.environ.setdefault('MUJOCO_GL', 'egl')
