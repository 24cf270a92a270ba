"""SNAC: shared-network actor-critic (Christianos et al., 2020, baseline): one actor and one critic
for all agents (the agent's index one-hot in the input), trained on every agent's experience."""

from scmgc.train.a2c import A2C


class SNAC(A2C):
    shared = True
    share_experience = False
