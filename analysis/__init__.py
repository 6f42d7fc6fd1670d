"""Figures, tables and statistics from campaign results (installed as
``activeeye_drake.analysis``): the campaign report with the paper's Figs. 3-6
and the comparisons of methods and Jacobian estimators. ``benchmarks/`` holds
the scripts that measure speed and accuracy, run from a checkout."""
