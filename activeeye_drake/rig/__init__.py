"""The rig's own concerns, as plain functions and data: the models in the
plant (``scene``), the lens and the pixels (``optics``, ``sensor``,
``sensor_effects``), corner tracking (``corner_tracking``), the relative
stereo disparity (``pseudo_image``), an arm that is not exact
(``arm_effects``), the task bodies' contact (``task_contact``), the render
engines and the GL engine's X display (``render_engines``, ``display``), and
where the shipped models and scenarios live (``resources``)."""
