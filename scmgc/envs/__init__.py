"""Environments generated from specs: the warehouse env (scmgc.envs.warehouse) and the model env."""
