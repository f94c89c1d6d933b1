"""A display table (header, row blocks with titles) and its Markdown and LaTeX writers, plus
the number formats shared by every table. Missing values print as ``n/a``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pandas as pd

__all__ = ["NA", "Block", "DisplayTable", "fmt", "fmt_ci", "fmt_pct", "fmt_p", "write_csv"]

NA = "n/a"


def _value(x: object) -> float | None:
    """x as a float, or None when missing (None, NaN or infinite)."""
    if x is None:
        return None
    v = float(x)  # type: ignore[arg-type]
    return v if math.isfinite(v) else None


def fmt(x: float | None, digits: int = 1) -> str:
    """A number with fixed decimals, or ``n/a``."""
    v = _value(x)
    return NA if v is None else f"{v:.{digits}f}"


def fmt_ci(x: float | None, lo: float | None, hi: float | None, digits: int = 1) -> str:
    """``x [lo, hi]``; the interval is left out when undefined."""
    v, a, b = _value(x), _value(lo), _value(hi)
    if v is None:
        return NA
    if a is None or b is None:
        return f"{v:.{digits}f}"
    return f"{v:.{digits}f} [{a:.{digits}f}, {b:.{digits}f}]"


def fmt_pct(x: float | None, lo: float | None = None, hi: float | None = None) -> str:
    """A proportion as a percentage with one decimal, and its interval."""
    v, a, b = _value(x), _value(lo), _value(hi)
    if v is None:
        return NA
    s = f"{100 * v:.1f} %"
    if a is not None and b is not None:
        s += f" [{100 * a:.1f}, {100 * b:.1f}]"
    return s


def fmt_p(p: float | None) -> str:
    """A p-value: three significant digits, ``<1e-6`` below that."""
    v = _value(p)
    if v is None:
        return NA
    return "<1e-6" if v < 1e-6 else f"{v:.3g}"


@dataclass
class Block:
    """Rows under one title (e.g. one setting); each row has one cell per header column."""

    title: str
    rows: list[list[str]] = field(default_factory=list)


@dataclass
class DisplayTable:
    """A table for people: header, titled row blocks, an optional caption and notes."""

    header: list[str]
    blocks: list[Block]
    caption: str = ""
    notes: list[str] = field(default_factory=list)

    def to_markdown(self) -> str:
        def line(cells: list[str]) -> str:
            return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

        out = [line(self.header), "| " + " | ".join(["---"] * len(self.header)) + " |"]
        for block in self.blocks:
            if block.title:
                out.append(line([f"**{block.title}**"] + [""] * (len(self.header) - 1)))
            out.extend(line(r) for r in block.rows)
        text = "\n".join(out) + "\n"
        if self.caption:
            text = f"{self.caption}\n\n{text}"
        if self.notes:
            text += "\n" + "\n".join(f"- {n}" for n in self.notes) + "\n"
        return text

    def to_latex(self) -> str:
        """A ``table`` with a ``tabular`` in booktabs style (needs ``\\usepackage{booktabs}``)."""
        n = len(self.header)
        out = [
            "\\begin{table}[t]",
            "\\centering",
        ]
        if self.caption:
            out.append(f"\\caption{{{latex_escape(self.caption)}}}")
        out += [
            f"\\begin{{tabular}}{{l{'r' * (n - 1)}}}",
            "\\toprule",
            " & ".join(latex_escape(h) for h in self.header) + " \\\\",
        ]
        for block in self.blocks:
            out.append("\\midrule")
            if block.title:
                title = latex_escape(block.title)
                out.append(f"\\multicolumn{{{n}}}{{l}}{{\\textit{{{title}}}}} \\\\")
            out.extend(" & ".join(latex_escape(c) for c in r) + " \\\\" for r in block.rows)
        out += ["\\bottomrule", "\\end{tabular}"]
        if self.notes:
            notes = " ".join(latex_escape(x) for x in self.notes)
            out.append(f"\\par\\smallskip\\footnotesize {notes}")
        out.append("\\end{table}")
        return "\n".join(out) + "\n"


_LATEX_SPECIAL = {
    "\\": "\\textbackslash{}",
    "&": "\\&",
    "%": "\\%",
    "$": "\\$",
    "#": "\\#",
    "_": "\\_",
    "{": "\\{",
    "}": "\\}",
    "~": "\\textasciitilde{}",
    "^": "\\textasciicircum{}",
    "×": "$\\times$",
    "—": "---",
    "–": "--",
    "≤": "$\\leq$",
    "≥": "$\\geq$",
    "−": "$-$",
    "±": "$\\pm$",
    "<": "$<$",
    ">": "$>$",
}


def latex_escape(text: str) -> str:
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)


def write_csv(frame: pd.DataFrame, path: str) -> None:
    """CSV with missing values written as ``n/a`` (which pandas reads back as NaN)."""
    frame.to_csv(path, index=False, na_rep=NA, float_format="%.10g")
