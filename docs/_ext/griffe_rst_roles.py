"""A griffe extension for the site: the reST markup stc's docstrings use, read as Markdown.

The docstrings are Google style with two reST habits that Markdown does not know:

- roles, ``:class:`~stc.hierarchy.Status```, ``:func:`check```: rewritten to an *optional*
  cross-reference (``<autoref optional>``), a link where the target is on the site and plain
  code where it is not (autorefs warns only for non-optional references), the name resolved as
  Python resolves it in the docstring's scope (the object, its parents, its module's imports);
- ``.. math::`` blocks: rewritten to a fenced ``text`` block (no MathJax: the site is offline).

The docstrings stay as they are, for ``help()`` and for readers of the source.
"""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(
    r":(?:py:)?(?:class|func|meth|mod|data|attr|exc|obj|const):`(~?)([\w.]+)(\(\))?`"
)
_MATH = re.compile(r"^(?P<indent>[ \t]*)\.\. math::[ \t]*(?P<first>.*)$")


def _target(obj: griffe.Object, name: str) -> str:
    """The full path ``name`` stands for in ``obj``'s docstring (as written when unknown)."""
    head, _, rest = name.partition(".")
    if head in ("stc", "solvers", "sim"):
        return name
    scope: griffe.Object | None = obj
    while scope is not None:
        member = scope.members.get(head) if hasattr(scope, "members") else None
        if member is not None:
            try:
                base = member.target_path if member.is_alias else member.path
            except Exception:  # an alias griffe cannot resolve: keep the path it names
                base = member.path
            return f"{base}.{rest}" if rest else base
        scope = scope.parent
    return name


def _roles(obj: griffe.Object, text: str) -> str:
    def repl(m: re.Match) -> str:
        short, name, call = m.group(1), m.group(2), m.group(3) or ""
        shown = (name.rsplit(".", 1)[-1] if short else name) + call
        return f'<autoref identifier="{_target(obj, name)}" optional><code>{shown}</code></autoref>'

    return _ROLE.sub(repl, text)


def _math(text: str) -> str:
    lines, out, i = text.splitlines(), [], 0
    while i < len(lines):
        m = _MATH.match(lines[i])
        if not m:
            out.append(lines[i])
            i += 1
            continue
        indent, body = m.group("indent"), [m.group("first")] if m.group("first") else []
        i += 1
        while i < len(lines) and (not lines[i].strip() or lines[i].startswith(indent + " ")):
            body.append(lines[i].strip())
            i += 1
        while body and not body[-1]:
            body.pop()
        out += [f"{indent}```text", *(f"{indent}{b}" for b in body if b), f"{indent}```", ""]
    return "\n".join(out)


class RstRoles(griffe.Extension):
    """Rewrite every docstring of a loaded package (see the module docstring)."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs) -> None:
        stack: list[griffe.Object] = [pkg]
        while stack:
            obj = stack.pop()
            if obj.docstring is not None:
                obj.docstring.value = _roles(obj, _math(obj.docstring.value))
            stack += [m for m in obj.members.values() if not m.is_alias]
