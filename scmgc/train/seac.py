"""SEAC: shared experience actor-critic (Christianos et al., 2020): each agent has its own actor and
critic and also learns from the other agents' experience, importance-weighted, with weight lambda
(``seac_lambda``, 1 by default, the paper's value). The loss is written out in
:mod:`scmgc.train.a2c`."""

from scmgc.train.a2c import A2C


class SEAC(A2C):
    shared = False
    share_experience = True
