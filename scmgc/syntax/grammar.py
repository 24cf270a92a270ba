"""The Lark LALR parser of ``grammars/scmg.lark``, built once; the parser and the syntax-error
classifier (:mod:`scmgc.syntax.errors`) both read it."""

from __future__ import annotations

from functools import cache

from lark import Lark

from scmgc.grammar_files import grammar_text

START_SYMBOLS = ("start", "expr_only", "prop_only", "command_only", "reward_item_only")


@cache
def lark_parser() -> Lark:
    return Lark(grammar_text("scmg"), parser="lalr", lexer="contextual", propagate_positions=True,
                start=list(START_SYMBOLS), maybe_placeholders=False, cache=True)
