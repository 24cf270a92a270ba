"""What a choice (explorer) or a step (kernel) is labelled with, beside an action's index: one
set of codes, so transition rewards match both alike (:mod:`.rewards`)."""

#: The label of an unlabelled command's choice (mdp/smg), and of every csg choice.
UNLABELLED = -1
#: The label of the self-loop of a state where nothing fires (PRISM's deadlock fix) or of a
#: state at an exploration's depth bound; the kernel's ``Step.label`` where no command fired.
DEADLOCK_ACTION = -2
NOTHING_FIRED = DEADLOCK_ACTION
