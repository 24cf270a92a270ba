"""Bounds on a composed YAML document, checked before any value is constructed from it.

Aliases make a YAML node graph a DAG (or, with an anchor used inside itself, a cycle), and
constructing plain values copies every shared node once per use: ten lines of ``&a [*b, *b,
...]`` expand to gigabytes. The document's expanded size is counted here on the graph itself,
with each shared node counted once per use but visited once, so the check is as cheap as the
document is small.

>>> import yaml
>>> expanded_size(yaml.compose("a: &x [1, 2]\\nb: [*x, *x]\\n"))
13
"""

from __future__ import annotations

from yaml.nodes import MappingNode, Node, SequenceNode

from scmgc.diagnostics import Span, SpecError

#: The most YAML nodes a spec may hold once its aliases are expanded.
MAX_EXPANDED_NODES = 100_000
#: The deepest a YAML spec may nest (lists in mappings in lists ...).
MAX_YAML_DEPTH = 50
#: The most aliases (``*name``) a spec may use.
MAX_ALIASES = 1_000


def _kids(node: Node) -> list[Node]:
    if isinstance(node, SequenceNode):
        return list(node.value)
    if isinstance(node, MappingNode):
        return [n for pair in node.value for n in pair]
    return []


class RecursiveAlias(Exception):
    def __init__(self, node: Node):
        self.node = node


def _sizes(root: Node) -> dict[int, int]:
    """Expanded node count below (and including) each node, by ``id``, without recursion."""
    size: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[Node, bool]] = [(root, False)]
    while stack:
        node, leaving = stack.pop()
        key = id(node)
        if leaving:
            on_path.discard(key)
            size[key] = 1 + sum(size[id(k)] for k in _kids(node))
            continue
        if key in size:
            continue
        if key in on_path:
            raise RecursiveAlias(node)
        on_path.add(key)
        stack.append((node, True))
        stack.extend((k, False) for k in _kids(node) if id(k) not in size)
    return size


def expanded_size(root: Node) -> int:
    """How many nodes ``root`` holds once every alias is expanded."""
    return _sizes(root)[id(root)]


def check_expansion(root: Node, file: str, aliases: int) -> None:
    """Refuse a document that uses an anchor inside itself, uses more than :data:`MAX_ALIASES`
    aliases, or expands past :data:`MAX_EXPANDED_NODES` nodes (the diagnostic points at the
    smallest part of the document that is already too large)."""
    def span(node: Node) -> Span:
        return Span(file, node.start_mark.line + 1, node.start_mark.column + 1)

    try:
        size = _sizes(root)
    except RecursiveAlias as err:
        raise SpecError("a YAML anchor is used inside its own value", span(err.node),
                        hint="an alias (`*name`) may only refer to a finished value") from None
    if size[id(root)] > MAX_EXPANDED_NODES:
        node = root
        while (big := [k for k in _kids(node) if size[id(k)] > MAX_EXPANDED_NODES]):
            node = big[0]
        raise SpecError(f"this YAML value expands to {size[id(node)]:,} nodes through its aliases; a spec may "
                        f"hold at most {MAX_EXPANDED_NODES:,}", span(node),
                        hint="write the value out, or use fewer nested aliases")
    if aliases > MAX_ALIASES:
        raise SpecError(f"the YAML spec uses {aliases:,} aliases; at most {MAX_ALIASES:,} are allowed", Span(file, 1, 1))
