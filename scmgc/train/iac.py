"""IAC: independent actor-critic (Christianos et al., 2020, baseline): every agent an A2C learner
of its own, with its own actor and critic, learning from its own experience only (lambda = 0)."""

from scmgc.train.a2c import A2C


class IAC(A2C):
    shared = False
    share_experience = False
