"""The fidelity levels: what a level is and how it is named (``levels``),
the ideal arm and head (``ideal_motion``, ``joint_profile``) and their
event-to-event runner (``kinematic``), and the projected trackers
(``projected_tracking``). What each motion adds to a Diagram is
``activeeye_drake.motions``'s."""
