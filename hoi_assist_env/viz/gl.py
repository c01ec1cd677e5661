"""Select a headless OpenGL backend before MuJoCo is imported.

Import this module first in entry points that render (``hoi_assist_env.cli`` and the
benchmarks). An explicit ``MUJOCO_GL`` set by the user is left untouched.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
