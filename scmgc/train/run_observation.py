"""Whether a warehouse run's policy still sees what it was trained on.

The warehouse env's observations changed once (``OBSERVATION_VERSION`` in
scmgc/envs/warehouse/observe.py). A checkpoint resumed, replayed or verified on other inputs than
it was trained on gives numbers that belong to neither version, so such a run is refused with the
reason; a change that cannot reach the run's spec (another kinematics) lets it through.
"""

from __future__ import annotations

from scmgc.diagnostics import SpecError

#: version -> (the kinematics it changed, what changed); version 1 has no entry.
CHANGES = {
    2: ("absolute", "a loaded robot sees its carried shelf in its own sensor cell (docs/environment-warehouse.md)"),
}


def current() -> int:
    """The observation version today's warehouse env gives (what run.json records for a new run)."""
    from scmgc.envs.warehouse.observe import OBSERVATION_VERSION

    return OBSERVATION_VERSION


def check_observation(meta, spec) -> None:
    """Raise a :class:`SpecError` when run ``meta`` (a ``RunMeta``) trained on warehouse observations
    of ``spec`` (a ``LoadedSpec``) that today's env no longer gives."""
    if meta.env != "warehouse":
        return
    version = current()
    if meta.observation > version:
        raise SpecError(f"`{meta.path}`: the run was trained on warehouse observations of version {meta.observation}, "
                        f"newer than this scmgc's {version}",
                        hint="use the scmgc it was trained with (run.json's `versions`)")
    kinematics = getattr(spec.warehouse, "kinematics", None)
    for since in range(meta.observation + 1, version + 1):
        changed, what = CHANGES[since]
        if changed == kinematics:
            raise SpecError(f"`{meta.path}`: the run was trained on warehouse observations of version {meta.observation}; "
                            f"since version {since} {what}, so its policy would act on inputs it never saw",
                            hint="train it again, or use the scmgc it was trained with (run.json's `versions`)")
