"""Constraint training (docs/training.md): SCPO (the paper's Algorithm 1), MAPPO-Lagrangian and the
A2C baselines IAC, SNAC and SEAC, on the model or warehouse env, shielded or not.

Roles: :mod:`~scmgc.train.policy` (networks), one module per algorithm, :mod:`~scmgc.train.collector`
(the vector env, shield, GAE), :mod:`~scmgc.train.trainer` (loop, logging, resume),
:mod:`~scmgc.train.run_folder` (the run folder's files, read as checked data; checkpoints by
:mod:`~scmgc.train.state_codec`), :mod:`~scmgc.train.config` (kw-only configs),
:mod:`~scmgc.train.verify_policy` (Algorithm 1, line 14).
"""
