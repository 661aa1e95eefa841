"""Sphinx extension: write ``derivation.md`` from the running derivation chain at every build.

The page is what ``mcepm theory derive --latex`` derives (:mod:`mcepm.theory.derivation`): each
step's title with the paper's equation labels, each derived expression in LaTeX, and each symbolic
check with its verdict. A failed check fails the build (a documentation that shows a failing
derivation as if it held would be wrong).
"""

from __future__ import annotations

from pathlib import Path

HEADER = """# The derivation chain

Generated at build time from `mcepm.theory.derivation` (the same chain as
`mcepm theory derive --latex`): every expression below was derived by sympy while these pages
were built, and every check was evaluated then. Equation labels are the paper's.
"""


def render() -> str:
    """The page's MyST text. Raises RuntimeError if a symbolic check fails."""
    import sympy as sp

    from mcepm.theory.derivation import derivation_chain

    lines = [HEADER]
    failed = []
    for step in derivation_chain():
        lines += [f"## {step.title}", ""]
        for name, expression in step.results.items():
            lines += [f"**{name}**", "", "$$", sp.latex(expression), "$$", ""]
        for name, passed in step.checks.items():
            lines.append(f"- {'✓' if passed else '✗ FAILED'} `{name}`")
            if not passed:
                failed.append(name)
        lines.append("")
    if failed:
        raise RuntimeError(f"symbolic checks failed: {', '.join(failed)}")
    return "\n".join(lines)


def _write(app) -> None:
    target = Path(app.srcdir) / "derivation.md"
    text = render()
    if not target.exists() or target.read_text() != text:  # unchanged pages are not rebuilt
        target.write_text(text)


def setup(app):
    app.connect("builder-inited", _write)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
