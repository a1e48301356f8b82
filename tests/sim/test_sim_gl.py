"""The offscreen backend: a clear message when neither EGL nor OSMesa works; OSMesa as a fallback."""

import os
import subprocess
import sys

import pytest

import sim.gl as gl
from sim.errors import RenderBackendError


def test_no_backend_names_the_packages(monkeypatch):
    monkeypatch.setattr(gl, "_backend", None)
    monkeypatch.delenv("MUJOCO_GL", raising=False)

    def broken(name):
        raise OSError(f"lib{name} not found")

    monkeypatch.setattr(gl, "_try_backend", broken)
    monkeypatch.setattr(gl, "_purge_opengl", lambda: None)
    with pytest.raises(RenderBackendError, match=r"egl: OSError.*osmesa: OSError.*libegl1 libegl-mesa0.*libosmesa6"):
        gl.gl_backend()


@pytest.mark.parametrize("backend", ["osmesa"])
def test_forced_backend_renders(backend):
    code = (
        "from sim.world import World, rect; from sim.session import SimSession; import sim.gl as g;"
        "s = SimSession(World({1.0: rect(0, -1, 5, 1)}), start=(1, 0, 0, 1));"
        "f = s.render(); print(g.gl_backend(), f.shape, int(f.mean() > 5))"
    )
    env = dict(os.environ, MUJOCO_GL=backend, LP_NUM_THREADS="0")
    env.pop("PYOPENGL_PLATFORM", None)
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=500)
    if r.returncode != 0 and "osmesa" in r.stderr.lower() and "not" in r.stderr.lower():
        pytest.skip(f"{backend} not installed here: {r.stderr.strip().splitlines()[-1]}")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1].split() == [backend, "(112,", "112,", "3)", "1"]
    assert "Traceback" not in r.stderr
