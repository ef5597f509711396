"""Reading a YAML file that may be hostile: bounded nesting, bounded expanded size, safe types only.

``yaml.safe_load`` refuses tags, but two things still get through it:

* an *alias bomb*: anchors that refer to anchors (``a: &a [x, x]``,
  ``b: &b [*a, *a]``, ...) are a few hundred bytes on disk but expand to
  ``9**9`` nodes for every walker (the schema, the checks) that follows the
  aliases;
* deep nesting (``[[[[...]]]]``): PyYAML's composer and constructor recurse,
  so about a thousand levels end in ``RecursionError``.

:func:`read_yaml` bounds both before anything recursive runs: the nesting
depth from the event stream (PyYAML's parser is iterative), then the size of
the document *as expanded* (each alias counted as the whole subtree it
stands for), computed once per node.  Past a bound it raises one
:class:`~equipoise.errors.InvalidModelError` naming the file (the caller's
error class, via ``error``).
"""

from __future__ import annotations

import yaml

from equipoise.errors import InvalidModelError

MAX_DEPTH = 64          # a scenario needs about 6 levels; a prediction file about 5
MAX_NODES = 200_000     # expanded: a 1,000-body tree is about 30,000 nodes


MAX_BYTES = 16 * 2**20  # a scenario is a few kB; a 1,000-body tree about 1 MB


def read_text(path, *, error=InvalidModelError) -> str:
    """The UTF-8 text of the regular file ``path`` (not a device, a pipe or a folder), at most :data:`MAX_BYTES`."""
    import os
    import stat

    source = str(path)
    try:
        with open(path, "rb") as fh:
            st = os.fstat(fh.fileno())
            if not stat.S_ISREG(st.st_mode):
                raise error([f"{source}: not a regular file"], source=source)
            data = fh.read(MAX_BYTES + 1)
    except IsADirectoryError:
        raise error([f"{source}: is a folder, not a file"], source=source) from None
    except FileNotFoundError:
        raise error([f"{source}: no such file"], source=source) from None
    except PermissionError:
        raise error([f"{source}: not readable (permission denied)"], source=source) from None
    if len(data) > MAX_BYTES:
        raise error([f"{source}: larger than {MAX_BYTES // 2**20} MiB: not a scenario or problem file"],
                    source=source)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error([f"{source}: cannot read as a UTF-8 text file ({exc})"], source=source) from None


def yaml_problem(exc, source: str) -> str:
    """One line for a ``yaml.YAMLError``: ``FILE:LINE:COL: YAML syntax error: what (context)``."""
    import yaml

    mark = getattr(exc, "problem_mark", None)
    what, context = getattr(exc, "problem", None) or str(exc), getattr(exc, "context", None)
    what += f" ({context})" if context else ""
    kind = "YAML tag refused (plain YAML only: safe_load)" if isinstance(exc, yaml.constructor.ConstructorError) \
        else "YAML syntax error"
    return f"{_where(source, mark)}: {kind}: {what}"


def _where(source: str, mark) -> str:
    return f"{source}:{mark.line + 1}:{mark.column + 1}" if mark is not None else source


def _check_depth(text: str, source: str, error) -> None:
    depth = 0
    for ev in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                raise error([f"{_where(source, ev.start_mark)}: nested more than {MAX_DEPTH} levels deep: "
                             f"not a scenario or problem file"], source=source)
        elif isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1


def expanded_size(root) -> int:
    """Nodes of the document under ``root`` with every alias expanded; each node is visited once.

    Stops counting (returns a number above :data:`MAX_NODES`) as soon as the
    bound is passed.
    """
    size: dict[int, int] = {}
    stack = [(root, False)]
    while stack:  # post-order without recursion: children's sizes before their parent's
        node, done = stack.pop()
        if id(node) in size:
            continue
        kids = [c for kv in node.value for c in kv] if isinstance(node, yaml.MappingNode) else \
            list(node.value) if isinstance(node, yaml.SequenceNode) else []
        if not done:
            stack.append((node, True))
            stack.extend((c, False) for c in kids if id(c) not in size)
            continue
        n = 1 + sum(size.get(id(c), 0) for c in kids)
        size[id(node)] = n
        if n > MAX_NODES:
            return n
    return size.get(id(root), 0)


def read_yaml(text: str, *, source: str, error=InvalidModelError):
    """``(document, node tree)`` of YAML ``text``: plain types only, nesting and expanded size bounded.

    A syntax error or a tag raises ``yaml.YAMLError`` (with its mark), as
    ``yaml.safe_load`` does; a document past the bounds raises ``error``
    (an :class:`InvalidModelError` class) naming ``source``.
    """
    _check_depth(text, source, error)
    root = yaml.compose(text, Loader=yaml.SafeLoader)
    if root is None:
        return None, None
    n = expanded_size(root)
    if n > MAX_NODES:
        raise error([f"{source}: the document expands to more than {MAX_NODES:,} nodes (through its "
                     f"anchors and aliases, '&' and '*'): refused, not a scenario or problem file"],
                    source=source)
    loader = yaml.SafeLoader("")
    try:
        return loader.construct_document(root), root
    finally:
        loader.dispose()
