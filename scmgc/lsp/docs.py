"""What hover and completion say about the language's own words: keywords, rPATL operators and
the warehouse layer's built-in predicates (their documentation is :data:`BUILTIN_PREDICATES`'s,
so it cannot drift from what the checker accepts)."""

from __future__ import annotations

from scmgc.warehouse.model import BUILTIN_PREDICATES

KEYWORD_DOCS: dict[str, str] = {
    "scmg": "`scmg NAME`: the spec's header, its one name.",
    "const": "`const [int|double|bool] NAME = value`: a constant, overridable with `-D NAME=value`.",
    "targets": "`targets csg, mdp, smg`: the model types the spec compiles for (default `csg`).",
    "include": '`include "file.scmg"`: splice another file\'s declarations here (path relative to this file).',
    "layout": '`layout NAME = """grid"""` (rware characters: `.` corridor, `x` shelf, `g` goal, `#` wall) '
              "or `layout NAME = parametric(shelf_columns=3, column_height=8, shelf_rows=1)`.",
    "zone": "`zone NAME = (x, y)..(x, y)` or a list of cells and rectangles: a named set of cells.",
    "robot": "`robot NAME at (x, y) | ZONE | random [facing up|down|left|right] [capacity n]`.",
    "kinematics": "`kinematics absolute` (up/down/left/right/load/unload, the paper) or `heading` (rware).",
    "player": "`player NAME = r1, r2`: a coalition of robots (default: one player per robot); "
              "generic layer: `player NAME module, [action] ... endplayer`.",
    "shelves": "`shelves n`: how many shelves exist.",
    "requests": "`requests n uniform`: n shelves requested at a time, a delivered one replaced uniformly.",
    "cost": "`cost NAME[(r)] [= condition] limit c`: the constraint cost C with its bound c "
            "(without a condition: the built-in event of that name, e.g. `collision`).",
    "reward": "`reward NAME[(r)] = condition : value [individual]`.",
    "discount": "`discount 0.99`: the discount factor of rewards.",
    "label": "`label NAME = condition`: a state predicate usable in properties.",
    "formula": "`formula NAME = expression`: a named expression, expanded where used.",
    "property": "`property NAME: rPATL formula [expect value]`: checked by `scmgc check`.",
    "safety": "`safety NAME: rPATL formula`: a safety property; refinement adds `forbid` rules until it holds.",
    "functional": "`functional NAME: rPATL formula [expect value]`: a functional (liveness) property.",
    "expect": "`expect value`: the value `scmgc check` requires of the property (exit status 1 otherwise).",
    "model": "`model { keep position, load; drop requests }`: what the verified model keeps; "
             "what it drops becomes nondeterminism (sound for safety).",
    "forbid": "`forbid ROBOT.ACTION when condition`: the action is disabled where the condition holds "
              "(refinement writes these); `forbid all r: r.ACTION when ...` is one rule per robot.",
    "train": "`train { key = value ... }`: training settings of every algorithm; "
             "`train ALGORITHM { ... }`: that algorithm's, over them.",
    "module": "`module NAME variables commands endmodule` (generic layer, as in PRISM).",
    "global": "`global NAME : [lo..hi] init v;`: a global variable.",
    "init": "`init condition endinit`: the initial states (instead of per-variable `init`).",
    "rewards": '`rewards "NAME" [action] guard : value; ... endrewards`: a reward structure (PRISM).',
    "any": "`any r: condition`: true if the condition holds for some robot r; `any s != r:`, `any s < r:`, "
           "`any s > r:`: for some robot other than r, declared before r, declared after r.",
    "all": "`all r: condition`: true if the condition holds for every robot r (`all s != r:`, `<`, `>`: "
           "every other robot, every one declared before or after r); in a predicate, every robot; "
           "`forbid all r: r.ACTION when ...`: one rule per robot.",
    "others": "the robots other than the one in question (in `same_cell(r, others)` etc.).",
}

OPERATOR_DOCS: dict[str, str] = {
    "<<": "`<<p1, p2>>`: the coalition whose strategies the operator quantifies over (rPATL).",
    "P": "`P=? [path]`, `P>=0.9 [path]`: the probability of the path formula (`Pmax`/`Pmin`: optimum).",
    "Pmax": "`Pmax=? [path]`: the coalition's maximum probability of the path formula.",
    "Pmin": "`Pmin=? [path]`: the coalition's minimum probability of the path formula.",
    "R": '`R{"reward"}=? [F goal | C | C<=k | I=k]`: expected reward (`Rmax`/`Rmin`: optimum).',
    "Rmax": "`Rmax=? [objective]`: the maximum expected reward.",
    "Rmin": "`Rmin=? [objective]`: the minimum expected reward.",
    "F": "`F goal`, `F<=k goal`: eventually (within k steps); under R: reward until reaching the goal.",
    "G": "`G safe`, `G<=k safe`: always (for k steps).",
    "X": "`X cond`: in the next state.",
    "U": "`a U b`, `a U<=k b`: a holds until b does (within k steps).",
    "C": "`C`, `C<=k`: cumulative reward (for k steps).",
    "I": "`I=k`: the instantaneous reward at step k.",
}

KIND_TEXT = {"robot": "a robot", "robots": "robots (a robot, `others` or `all`)", "zone": "a zone", "int": "an int"}


def predicate_signature(name: str) -> str:
    """``at(r: a robot, z: a zone)``.

    >>> predicate_signature("at")
    'at(robot, zone)'
    """
    return f"{name}({', '.join(BUILTIN_PREDICATES[name].params)})"


def word_doc(word: str) -> str | None:
    """Markdown documentation of a keyword, operator or built-in predicate, or None."""
    if word in BUILTIN_PREDICATES:
        p = BUILTIN_PREDICATES[word]
        args = ", ".join(KIND_TEXT.get(k, k) for k in p.params)
        when = " (about this step's joint action)" if p.transition else ""
        return f"`{predicate_signature(word)}`: {p.doc}{when}.\n\nArguments: {args}."
    return KEYWORD_DOCS.get(word) or OPERATOR_DOCS.get(word)
