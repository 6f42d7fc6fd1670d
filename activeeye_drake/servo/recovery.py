"""The uncalibrated servo's recovery, apart from its core: a head moved behind
the servo's back (a target that jumped, seen twice, or left the view) is
searched for again and J learned afresh; a model whose predictions fail on
two agreeing looks is learned afresh where it is. ``Recovery`` is a part of
``UncalibratedController`` (it uses the controller's state and stages),
kept in its own module for reading.
"""

from __future__ import annotations

from activeeye_drake.servo.protocol import CAMERAS, PURSUIT_STAGE, Action, Look


class Recovery:
    """Searching again, and learning J afresh (see the module)."""

    # The stages after the search in which a disturbed head is searched for
    # again (the search and the zooms handle a missing target themselves).
    RECOVERABLE = ("probe", "approach", "refine", PURSUIT_STAGE)

    @staticmethod
    def _target_lost(look: Look) -> str:
        """Why the target is out of a camera's view ('' if it is in both, or
        only hidden by the other disk)."""
        lost = [f"{c}: {look.target_reason.get(c)}" for c in CAMERAS
                if look.target_uv.get(c) is None
                and look.target_reason.get(c) in ("out_of_view", "not_found")]
        return f"the target left the view ({', '.join(lost)})" if lost else ""

    def _relearn(self, s: UncalibratedState, look: Look) -> Action:
        """The model's prediction failed on two agreeing looks: the head is
        where it was, only J is wrong. Learn it afresh here."""
        s.recoveries.append("the model's prediction failed on two looks")
        s.last_u, s.last_move_m, s.errors_px = None, None, []
        self._enter(s, "probe")
        return self._probe(s, look)

    def _recover(self, s: UncalibratedState, look: Look, why: str) -> Action:
        """The head moved behind the servo's back: search again (gaze at the
        target, going wide when it is out of view), then learn J afresh. The
        zooms still to come, and a fixation done, are done again from there."""
        s.recoveries.append(why)
        s.last_u, s.last_move_m, s.errors_px = None, None, []
        # J is learned again on the way in, and afresh near the target.
        s.local_probe = False
        if any(look.target_uv.get(c) is None for c in CAMERAS):
            if self._can_widen and not s.wide:
                return self._widen(s, look)
            return self._stages[s.stage](s, look)
        stage = "fixate" if (self.c.fixate and s.fixated) else "search"
        s.fixated = False
        self._enter(s, stage)
        return self._stages[stage](s, look)
