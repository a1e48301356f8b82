"""Offscreen OpenGL for MuJoCo: EGL first, OSMesa as the fallback, a clear error when neither works.

`MUJOCO_GL` (egl | osmesa) forces a backend. Rendering settings (docs/sim.md, Rendering):
no multisampling (offsamples 0 is set in the model), no shadows, reflections or skybox, and
`LP_NUM_THREADS=0` (single-threaded llvmpipe) unless the caller set it.
"""

from __future__ import annotations

import atexit
import importlib
import logging
import os
import sys
import weakref

import numpy as np

from sim.errors import RenderBackendError

log = logging.getLogger(__name__)

INSTALL_HINT = (
    "install the Mesa offscreen libraries: `sudo apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri "
    "libgles2 libosmesa6` (or run `make system-deps`), then retry; MUJOCO_GL=egl or MUJOCO_GL=osmesa "
    "forces one backend"
)

_backend: str | None = None
_context_cls = None
_live_renderers: weakref.WeakSet = weakref.WeakSet()


@atexit.register
def _close_all() -> None:
    """Free GL resources before interpreter shutdown (PyOpenGL cannot do it during shutdown)."""
    for r in list(_live_renderers):
        try:
            r.close()
        except Exception:
            log.debug("closing a renderer at exit failed", exc_info=True)


def _purge_opengl() -> None:
    """Forget PyOpenGL modules so that another platform can be loaded (it is fixed at import)."""
    for name in list(sys.modules):
        if name == "OpenGL" or name.startswith("OpenGL.") or name.startswith(("mujoco.egl", "mujoco.osmesa")):
            del sys.modules[name]


def _try_backend(name: str):
    os.environ["PYOPENGL_PLATFORM"] = name
    module = importlib.import_module(f"mujoco.{name}")
    ctx = module.GLContext(16, 16)  # probe: raises when the library or a device is missing
    ctx.free()
    return module.GLContext


def gl_backend() -> str:
    """The name of the working backend ("egl" or "osmesa"), probing once per process."""
    global _backend, _context_cls
    if _backend is not None:
        return _backend
    os.environ.setdefault("LP_NUM_THREADS", "0")
    forced = os.environ.get("MUJOCO_GL", "").strip().lower()
    candidates = [forced] if forced in ("egl", "osmesa") else ["egl", "osmesa"]
    errors = []
    for name in candidates:
        try:
            _context_cls = _try_backend(name)
            _backend = name
            os.environ.setdefault("MUJOCO_GL", name)
            log.debug("offscreen OpenGL backend: %s", name)
            return name
        except Exception as err:
            errors.append(f"{name}: {type(err).__name__}: {err}")
            _purge_opengl()
            os.environ.pop("PYOPENGL_PLATFORM", None)
    raise RenderBackendError(f"no offscreen OpenGL backend works ({'; '.join(errors)}); {INSTALL_HINT}")


class GLContext:
    """One offscreen context of the selected backend (see `gl_backend`)."""

    def __init__(self, width: int, height: int) -> None:
        gl_backend()
        self._ctx = _context_cls(width, height)
        self._ctx.make_current()

    def make_current(self) -> None:
        self._ctx.make_current()

    def free(self) -> None:
        if self._ctx is not None:
            self._ctx.free()
            self._ctx = None


class Renderer:
    """Renders a model's camera into (H, W, 3) uint8 arrays; owns its MjrContext, shares a GLContext.

    `set_model` swaps in a new model (a new episode's world) without making a new GL context. The scene
    holds `max_geoms` geoms, or the model's geom count if larger.
    """

    def __init__(self, width: int, height: int, max_geoms: int = 400) -> None:
        import mujoco

        self._mj = mujoco
        self.width, self.height = width, height
        self._max_geoms = max_geoms
        self._gl = GLContext(width, height)
        self._model = None
        self._mjr = None
        self._scene = None
        self._opt = mujoco.MjvOption()
        self._opt.geomgroup[3] = 0  # the robot's own body (sim.builder.ROBOT_GROUP)
        self._pert = mujoco.MjvPerturb()
        self._cam = mujoco.MjvCamera()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        _live_renderers.add(self)

    def set_model(self, model) -> None:
        """Use this compiled model from now on (frees the previous model's GPU resources)."""
        mj = self._mj
        self._gl.make_current()
        if self._mjr is not None:
            self._mjr.free()
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        self._model = model
        self._mjr = mj.MjrContext(model, mj.mjtFontScale.mjFONTSCALE_50)
        mj.mjr_setBuffer(mj.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        # room for every geom of the model: a full scene buffer drops geoms (black frames on a large map)
        self._scene = mj.MjvScene(model, maxgeom=max(self._max_geoms, int(model.ngeom) + 8))
        for flag in (mj.mjtRndFlag.mjRND_SHADOW, mj.mjtRndFlag.mjRND_REFLECTION, mj.mjtRndFlag.mjRND_SKYBOX):
            self._scene.flags[flag] = 0

    def set_visible_groups(self, groups) -> None:
        """Draw only these geom groups (0-5); the robot's own group 3 is never drawn."""
        for g in range(6):
            self._opt.geomgroup[g] = 1 if (g in groups and g != 3) else 0

    def render(self, data, camera: int | str = 0, out: np.ndarray | None = None) -> np.ndarray:
        """The image of a fixed camera (id or name) for `data` (kinematics must be current): (H, W, 3) uint8."""
        mj = self._mj
        if self._model is None:
            raise RuntimeError("Renderer.set_model must be called before render")
        if isinstance(camera, str):
            camera = mj.mj_name2id(self._model, mj.mjtObj.mjOBJ_CAMERA, camera)
        self._cam.type = mj.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = camera
        self._gl.make_current()
        mj.mjv_updateScene(self._model, data, self._opt, self._pert, self._cam, mj.mjtCatBit.mjCAT_ALL, self._scene)
        mj.mjr_render(self._rect, self._scene, self._mjr)
        buf = out if out is not None else np.empty((self.height, self.width, 3), np.uint8)
        mj.mjr_readPixels(buf, None, self._rect, self._mjr)
        return np.flipud(buf).copy() if out is None else np.flipud(buf)

    def close(self) -> None:
        """Free the GPU resources (idempotent)."""
        if self._mjr is not None:
            self._gl.make_current()
            self._mjr.free()
            self._mjr = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None
        self._model = None
