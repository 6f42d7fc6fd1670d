"""Drake's render engines as ``sensor.renderer`` names them, registered as a
plugin's would be: ``vtk`` (``RenderEngineVtk``, headless through EGL) and
``gl`` (``RenderEngineGl``, on an X display that activeeye_drake.rig.display
starts where none is set)."""

from __future__ import annotations

from pydrake.geometry import (MakeRenderEngineGl, MakeRenderEngineVtk, RenderEngineGlParams,
                              RenderEngineVtkParams, Rgba)

from activeeye_drake.rig.display import ensure_gl_display, gl_display_problem, release_egl_context
from activeeye_drake.registry import RenderEngine, register_render_engine


@register_render_engine
class Vtk(RenderEngine):
    """Drake's VTK engine: renders on the CPU through EGL and Mesa, no display."""

    name = "vtk"

    def make(self, clear_colour, lights):
        return MakeRenderEngineVtk(RenderEngineVtkParams(default_clear_color=list(clear_colour),
                                                         lights=list(lights)))


@register_render_engine
class Gl(RenderEngine):
    """Drake's GL engine, on an X display. It keeps a render target for every
    image size it has drawn, for the life of the process (about 10 MB a
    trial of the default scenario, measured), so a local campaign worker
    that renders with it is replaced after 100 trials, which bounds its
    memory at the cost of a process start."""

    name = "gl"
    trials_per_process = 100

    def problem(self) -> str | None:
        return gl_display_problem()

    def make(self, clear_colour, lights):
        ensure_gl_display()
        release_egl_context()
        return MakeRenderEngineGl(RenderEngineGlParams(
            default_clear_color=Rgba(*clear_colour, 1.0), lights=list(lights)))

    def before_render(self) -> None:
        # VTK's EGL context, current on this thread, would take GL's place.
        release_egl_context()
