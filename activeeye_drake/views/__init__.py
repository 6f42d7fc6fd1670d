"""What people look at: camera images with their marks (``overlay``), a
trial's video (``video``), Meshcat (``viewing``) and the Diagram's picture
(``diagram_figure``)."""
