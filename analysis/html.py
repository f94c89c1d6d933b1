"""``report.html``: the report in one self-contained file a browser opens offline.

It is ``report.md`` rendered by Python-Markdown (tables, heading anchors, a table of
contents), every figure embedded as a base64 PNG, and a few lines of script that sort a
table by the column whose header is clicked. Nothing is fetched from the network.

The report also lists, per cell, the trials worth a look (:func:`worst_trials_markdown`):
its failures and its largest forces, each with the ``clutter-trial`` command that replays,
animates and plots it from the store.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

import markdown
import numpy as np
import pandas as pd

from clutterbench.commands import command_line

from .cells import Cells
from .schema import ERROR_OUTCOME

__all__ = ["report_html", "worst_trials_markdown", "WORST_PER_CELL"]

#: Trials listed per cell in "Trials worth a look".
WORST_PER_CELL = 3

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto;
       padding: 0 1rem; line-height: 1.45; color: #222; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.85rem; }
th, td { border: 1px solid #ccc; padding: 0.2rem 0.5rem; text-align: left; }
th { background: #f2f2f2; cursor: pointer; user-select: none; }
th[data-dir="asc"]::after { content: " \\25B2"; }
th[data-dir="desc"]::after { content: " \\25BC"; }
img { max-width: 100%; border: 1px solid #eee; }
code { background: #f6f6f6; padding: 0 0.2rem; font-size: 0.85em; }
.toc { background: #fafafa; border: 1px solid #eee; padding: 0.3rem 1rem; }
"""

# Click a header: sort that table's body rows by the column, numbers as numbers. On load,
# the body says how many figures the browser decoded (data-figures), which a headless
# browser can read back (tests/test_report_html.py).
_SCRIPT = """
window.addEventListener("load", function () {
  var ok = Array.from(document.images).filter(function (i) {
    return i.complete && i.naturalWidth > 0; });
  document.body.dataset.figures = ok.length;
});
document.querySelectorAll("table").forEach(function (table) {
  table.querySelectorAll("th").forEach(function (th, col) {
    th.addEventListener("click", function () {
      var body = table.tBodies[0], rows = Array.from(body.rows);
      var dir = th.dataset.dir === "asc" ? "desc" : "asc";
      table.querySelectorAll("th").forEach(function (h) { delete h.dataset.dir; });
      th.dataset.dir = dir;
      var key = function (r) {
        var t = r.cells[col] ? r.cells[col].innerText.trim() : "";
        var n = parseFloat(t.replace(/[^0-9eE.+-].*$/, ""));
        return isNaN(n) ? t : n;
      };
      rows.sort(function (a, b) {
        var x = key(a), y = key(b);
        var c = (typeof x === typeof y) ? (x < y ? -1 : x > y ? 1 : 0)
                                        : (typeof x === "number" ? -1 : 1);
        return dir === "asc" ? c : -c;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""

_IMG = re.compile(r'<img([^>]*?)src="([^"]+\.png)"')


def worst_trials_markdown(trials: pd.DataFrame, cells: Cells, store: Path,
                          per_cell: int = WORST_PER_CELL) -> list[str]:
    """Markdown lines: per cell, its ``per_cell`` trials most worth a look (errors first,
    then failures, then the largest maximum force), each with the command that replays,
    animates and plots it (quoted: pasted into a shell, it runs as written)."""
    lines = ["## Trials worth a look", "",
             f"Per cell, up to {per_cell} trials: errors, then failures, then the largest "
             "maximum force. Each command replays the trial from the store, checks it "
             "bit for bit against what is stored, and writes its animation and plots "
             "(`clutter-trial`, README).", "",
             "| cell | trial | outcome | max force [N] | command |",
             "| --- | --- | --- | --- | --- |"]
    rank = np.where(trials["outcome"].to_numpy() == ERROR_OUTCOME, 0,
                    np.where(trials["success"].to_numpy(dtype=bool), 2, 1))
    frame = trials.assign(cell_id_=cells.trial_cell, rank_=rank,
                          force_=trials["max_force"].fillna(-1.0))
    for cid, cell in cells.cells.iterrows():
        mine = frame[frame["cell_id_"] == cid].sort_values(["rank_", "force_"],
                                                        ascending=[True, False])
        for r in mine.head(per_cell).itertuples(index=False):
            short = str(r.trial_key)[:8]
            # Every world kind animates (planar and 3-D: clutter-trial trial.out).
            cmd = command_line("clutter-trial", {"store.path": store, "trial.key": r.trial_key,
                                                 "trial.out": f"{short}.mp4",
                                                 "trial.plots": short})
            force = "n/a" if r.force_ < 0 else f"{r.force_:.1f}"
            lines.append(f"| {cell['label']} | {r.trial_index} | {r.outcome} | {force} | "
                         f"`{cmd}` |")
    return lines + [""]


def report_html(md: str, folder: Path, title: str = "Reaching-in-clutter campaign report"
                ) -> str:
    """The HTML of ``md`` (the text of ``report.md`` in ``folder``), its PNG figures
    embedded from ``folder``; any HTML in ``md`` is shown as text, not rendered."""
    conv = markdown.Markdown(extensions=["tables", "toc", "sane_lists"],
                             extension_configs={"toc": {"toc_depth": "2-3"}})
    # No markup of the text's own: it holds strings from the store (campaign, controller
    # and world names), which must show as text. Without Markdown's raw-HTML rules, a
    # ``<script>`` in a campaign's name is escaped like any other ``<`` (as html.escape).
    conv.preprocessors.deregister("html_block")
    conv.inlinePatterns.deregister("html")
    body = conv.convert(md)

    def embed(m: re.Match[str]) -> str:
        path = folder / m.group(2)
        if not path.is_file():  # left as a link: the report says which figure is missing
            return m.group(0)
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f'<img{m.group(1)}src="data:image/png;base64,{data}"'

    body = _IMG.sub(embed, body)
    nav = f'<nav class="toc">{getattr(conv, "toc", "")}</nav>'
    head, sep, rest = body.partition("</h1>")  # the contents under the title
    body = f"{head}{sep}\n{nav}{rest}" if sep else f"{nav}\n{body}"
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
            f"{body}\n<script>{_SCRIPT}</script>\n</body>\n</html>\n")
