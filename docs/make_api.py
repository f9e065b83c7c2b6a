"""Write docs/api.md, the API reference, from the numpydoc docstrings of ``modboat_verify.__all__``.

Run ``python docs/make_api.py`` after changing a public name or its docstring; ``--check`` exits 1
when docs/api.md is not what this script writes (``tests/test_api_docs.py`` runs that check).
The page is made only from the installed package: its names in ``__all__``, their signatures and
their docstrings, in the order of the package's layers.
"""

from __future__ import annotations

import argparse
import inspect
import re
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent / "api.md"

#: the layers in the order the package lists them; a name goes under its module's first part
_LAYERS = ("errors", "model", "kernel", "proof", "design_tools", "runtime", "testing", "sim", "identification",
           "independent")
_SECTION = re.compile(r"^(Parameters|Returns|Yields|Raises|Attributes|Examples|Notes|See Also|Warns|References)$")


def _signature(obj) -> str:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return ""
    text = str(sig)
    return re.sub(r" at 0x[0-9a-f]+", "", text)  # no memory addresses: the page must not change between runs


def _docstring(obj) -> str:
    """The docstring as Markdown: the summary as text, each numpydoc section under a bold heading."""
    doc = inspect.getdoc(obj) or "(no docstring)"
    lines = doc.splitlines()
    out: list[str] = []
    block: list[str] = []
    i = 0

    def flush():
        if block:
            while block and not block[-1].strip():
                block.pop()
            out.extend(["```text", *block, "```", ""])
            block.clear()

    in_section = False
    while i < len(lines):
        line = lines[i]
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if _SECTION.match(line.strip()) and set(nxt.strip()) == {"-"}:
            flush()
            out += [f"**{line.strip()}**", ""]
            in_section = True
            i += 2
            continue
        if in_section:
            block.append(line)
        else:
            out.append(line)
        i += 1
    flush()
    return "\n".join(out).rstrip() + "\n"


def _public_methods(cls) -> list[tuple[str, object]]:
    out = []
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        fn = member.__func__ if isinstance(member, (classmethod, staticmethod)) else member
        if inspect.isfunction(fn) or isinstance(member, property):
            out.append((name, member))
    return out


def render() -> str:
    import modboat_verify

    groups: dict[str, list[tuple[str, object, str]]] = {layer: [] for layer in _LAYERS}
    for name in modboat_verify.__all__:
        if name == "__version__":
            continue
        obj = getattr(modboat_verify, name)
        module = getattr(obj, "__module__", None) or ""
        if not module.startswith("modboat_verify"):
            module = modboat_verify._LAZY.get(name, ".errors").lstrip(".")
            module = f"modboat_verify.{module}"
        layer = module.split(".")[1] if module.count(".") else "errors"
        groups.setdefault(layer, []).append((name, obj, module))
    parts = [
        "# API reference",
        "",
        "The public names of `modboat_verify` (its `__all__`), from their docstrings, by layer. Written by",
        "`python docs/make_api.py`; do not edit by hand. Units are SI unless a name says otherwise",
        "(docs/conventions.md).",
        "",
    ]
    parts += [f"- [{layer}](#{layer.replace('_', '-')})" for layer, items in groups.items() if items]
    parts.append("")
    for layer, items in groups.items():
        if not items:
            continue
        parts += [f"## {layer}", ""]
        for name, obj, module in items:
            kind = "class" if inspect.isclass(obj) else "function" if callable(obj) else "constant"
            parts += [f"### `{name}`", ""]
            if kind == "constant":
                parts += [f"`{module}.{name}` = `{obj!r}`" if len(repr(obj)) < 200 else f"`{module}.{name}`", ""]
                continue
            parts += [f"`{module}.{name}{_signature(obj)}` ({kind})", "", _docstring(obj)]
            if kind == "class" and not issubclass(obj, BaseException):
                methods = _public_methods(obj)
                if methods:
                    parts += ["**Methods and properties**", ""]
                    for mname, member in methods:
                        fn = member.fget if isinstance(member, property) else getattr(obj, mname)
                        summary = (inspect.getdoc(fn) or "").split("\n\n")[0].replace("\n", " ")
                        sig = "" if isinstance(member, property) else _signature(fn)
                        parts.append(f"- `{mname}{sig}`" + (f": {summary}" if summary else ""))
                    parts.append("")
    return "\n".join(parts).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if docs/api.md is out of date (write nothing)")
    args = ap.parse_args(argv)
    text = render()
    if args.check:
        current = OUT.read_text(encoding="utf-8") if OUT.exists() else ""
        if current != text:
            print(f"{OUT} is out of date: run python docs/make_api.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text, encoding="utf-8")
    print(f"wrote {OUT} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
