"""The referee, apart from the method: the ground truth a trial is scored by
(``ground_truth``), the paper's one-pixel bound and final check (``paper``),
and the paper's own reading of an error by hand (``teach_pendant``). The
method never reads them."""
