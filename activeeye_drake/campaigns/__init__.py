"""Campaigns: many seeded trials, in parallel and resumable (``campaign``),
their grid (``grid``) and results file (``results``), one writer at a time
(``campaign_lock``), and their manifest, hash and refusals (``provenance``);
``activeeye_drake.migrations`` brings an old one to today's keys."""
