"""`check_structure` on torch optimiser flags that may be None: a checkpoint written before the
optimisers set `foreach` (it saved None) resumes with the current code, which sets it true; any
other None-for-a-value stays refused."""

from __future__ import annotations

import pytest

from scmgc.train.state_codec import StateError, check_structure


@pytest.mark.parametrize("saved, current, ok", [
    ({"foreach": None}, {"foreach": True}, True),     # an old checkpoint, today's Adam
    ({"foreach": False}, {"foreach": None}, True),
    ({"fused": None}, {"fused": False}, True),
    ({"foreach": 1}, {"foreach": True}, False),       # an int is not a flag
    ({"foreach": "yes"}, {"foreach": None}, False),
    ({"lr": None}, {"lr": 0.001}, False),             # a number must stay a number
    ({"maximize": None}, {"maximize": False}, False),  # only the optional flags take None
])
def test_optional_optimiser_flags(saved, current, ok):
    if ok:
        check_structure(saved, current, "optimizer.param_groups[0]")
    else:
        with pytest.raises(StateError):
            check_structure(saved, current, "optimizer.param_groups[0]")
