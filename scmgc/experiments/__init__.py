"""Experiments (docs/experiments.md): :mod:`~scmgc.experiments.sweep` (many training runs, local
or on Ray, resumable), :mod:`~scmgc.experiments.report` (Table 2, Figure 6),
:mod:`~scmgc.experiments.simulate` (a policy's trajectory as a table and a GIF)."""
