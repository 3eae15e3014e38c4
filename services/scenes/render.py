"""Offscreen rendering of a scene to PNG.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when ``mujoco`` is first imported. If the user has
not set it, this module sets it (before importing ``mujoco`` itself) to the first headless backend whose
library is present: ``egl`` (Debian: ``libegl1 libegl-mesa0 libgl1-mesa-dri``), else ``osmesa``
(``libosmesa6``). If ``mujoco`` was imported earlier, with no ``MUJOCO_GL``, it would use GLFW, which
needs a display; :func:`render` then creates the chosen headless context itself.
"""

from __future__ import annotations

import ctypes.util
import os
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

_LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}


def _headless_backend() -> str | None:
    """The first headless backend whose library can be found, or None."""
    if not sys.platform.startswith("linux"):
        return None
    for backend, library in _LIBRARIES.items():
        if ctypes.util.find_library(library):
            return backend
    return None


_USER_BACKEND = os.environ.get("MUJOCO_GL", "").strip().lower() or None
_MUJOCO_WAS_IMPORTED = "mujoco" in sys.modules
BACKEND = _USER_BACKEND or _headless_backend()
"""The OpenGL backend :func:`render` uses (``None``: MuJoCo's default, GLFW)."""
if _USER_BACKEND is None and BACKEND is not None:
    os.environ["MUJOCO_GL"] = BACKEND

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from schemas import SceneConfig  # noqa: E402
from services.scenes.builder import build_spec, initial_data  # noqa: E402

__all__ = ["BACKEND", "render", "render_array"]

CAMERA = "overview"
_LOCK = threading.Lock()


def render_array(scene: SceneConfig, width: int = 960, height: int = 720) -> np.ndarray:
    """The scene at its start state seen from the ``overview`` camera, as an RGB ``uint8`` array."""
    spec = build_spec(scene, visual=True)
    spec.visual.global_.offwidth = max(width, spec.visual.global_.offwidth)
    spec.visual.global_.offheight = max(height, spec.visual.global_.offheight)
    model = spec.compile()
    data = initial_data(model)
    with _context_class():
        renderer = mujoco.Renderer(model, height=height, width=width)
    try:
        renderer.update_scene(data, camera=CAMERA)
        return renderer.render().copy()
    finally:
        renderer.close()


def render(scene: SceneConfig, path: Path, width: int = 960, height: int = 720) -> Path:
    """Render the scene's start state to a PNG at ``path``, written atomically; returns ``path``."""
    path = Path(path)
    image = Image.fromarray(render_array(scene, width=width, height=height))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            image.save(f, format="PNG")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


@contextmanager
def _context_class() -> Iterator[None]:
    """Make ``mujoco.Renderer`` create a headless context when MuJoCo fell back to GLFW."""
    if not (_MUJOCO_WAS_IMPORTED and _USER_BACKEND is None and BACKEND is not None):
        yield
        return
    from mujoco.rendering.classic import gl_context

    if BACKEND == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    with _LOCK:
        previous = gl_context.GLContext
        gl_context.GLContext = GLContext
        try:
            yield
        finally:
            gl_context.GLContext = previous
