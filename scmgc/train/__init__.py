"""Constraint training (docs/training.md): SCPO (the paper's Algorithm 1), MAPPO-Lagrangian and the
A2C baselines IAC, SNAC and SEAC, on the model or warehouse env, shielded or not.

Roles: :mod:`~scmgc.train.registry` (the algorithms: name -> config class, algorithm class),
:mod:`~scmgc.train.protocol` (what the trainer, verify-policy and simulate rely on),
:mod:`~scmgc.train.policy` (networks), :mod:`~scmgc.train.constrained` (the base of SCPO and
MAPPO-L), one module per algorithm, :mod:`~scmgc.train.collector` (the vector env, shield, GAE),
:mod:`~scmgc.train.trainer` (loop, logging, resume), :mod:`~scmgc.train.run_folder` (the run
folder's files, read as checked data; checkpoints by :mod:`~scmgc.train.state_codec`),
:mod:`~scmgc.train.saved_policy` (:func:`load_policy`: a run's policy without its training env),
:mod:`~scmgc.train.config` (kw-only configs), :mod:`~scmgc.train.verify_policy` (Algorithm 1, line 14).
"""


def __getattr__(name: str):
    # imported on first use: ``scmgc.train.registry`` (the CLI's list of algorithms) needs no torch
    if name in ("load_policy", "SavedPolicy"):
        from scmgc.train import saved_policy

        return getattr(saved_policy, name)
    raise AttributeError(f"module 'scmgc.train' has no attribute {name!r}")
