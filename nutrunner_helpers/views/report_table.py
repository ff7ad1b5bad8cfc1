"""The reproduction report as one compact HTML table (notebook 12), and a data file as one (14).

One row per result, grouped by notebook, with the tolerance the status is judged with and
the reason for the status (:func:`~nutrunner_helpers.studies.report.reason`), in the
workbook's status colours.  :func:`data_table_html` shows a YAML file of the workbook's
``{value, unit, note}`` entries as a table that wraps between words, not as a monospace dump.
"""
from __future__ import annotations

from ..loading.text import sig
from ..studies.report import NOT_APPLICABLE, in_display_unit, reason, summary
from .plots import NOK_COLOUR, OK_COLOUR

__all__ = ["report_table_html", "data_table_html"]


def _difference(row: dict) -> str:
    if row["workbook"] is None or row["status"] in ("not computed", NOT_APPLICABLE):
        return "-"
    if row["rel_diff"] is not None:
        return f"{100 * row['rel_diff']:+.2g} %"
    d = row["workbook"] - row["report"]          # the report prints 0: the absolute difference
    return f"{d:+.2g}" + (f" {row['unit']}" if row["unit"] != "-" else "")


def _folded(text: str, width: int = 90) -> str:
    """HTML of a reason: one line, the rest behind a click when it is longer (the table stays compact)."""
    import html as _html
    import textwrap

    if len(text) <= width:
        return _html.escape(text)
    first = textwrap.shorten(text, width, placeholder=" …")
    return f"<details><summary>{_html.escape(first)}</summary>{_html.escape(text)}</details>"


_STATUS_STYLE = {"reproduced": f"color:{OK_COLOUR}", "differs": f"color:{NOK_COLOUR};font-weight:bold"}


def report_table_html(rows: list[dict], params=None, motor: str = "4490H-024B",
                      notebook: str | None = None) -> str:
    """The rows as one compact HTML table, grouped by notebook, one line per result.

    Columns: the result, the workbook's and the report's value (to their meaningful
    digits, in the row's unit), the relative difference, the tolerance the status is
    judged with, the status and its reason (:func:`reason`).

    Parameters
    ----------
    rows : list of dict
        :func:`report_rows`.
    params : Parameters, optional
        Those the rows were computed with (for the tolerances); default loaded.
    motor : str
        Named in the caption.
    notebook : str, optional
        Only the rows of the notebooks whose name starts with it (``"03"``, ``"10 stress"``).
    """
    import html as _html

    from ..loading.parameters import load_parameters

    params = params or load_parameters()
    esc = _html.escape
    if notebook is not None:
        rows = [r for r in rows if r["task"].startswith(str(notebook))]
    head = ("<tr><th style='text-align:left'>result</th><th>workbook</th><th>report</th><th>unit</th>"
            "<th>difference</th><th>tolerance</th><th>status</th><th style='text-align:left'>reason</th></tr>")
    body, task = [], None
    for r in sorted(rows, key=lambda r: r["task"]):           # stable: the report's order within a notebook
        if r["task"] != task:
            task = r["task"]
            body.append(f"<tr><th colspan='8' style='text-align:left;background:#f0f0f0'>{esc(task)}</th></tr>")
        rr = params.report[r["key"]]
        unit = "" if r["unit"] == "-" else r["unit"]
        tol = ("upper bound" if rr.comparison == "upper_bound"
               else "±" + sig(in_display_unit(rr, rr.tolerance), 2))
        status = r["status"]
        cells = [esc(r["quantity"]), sig(r["workbook"], 4), f"{r['report']:.6g}", esc(unit),
                 esc(_difference(r)), esc(tol), f"<span style='{_STATUS_STYLE.get(status, 'color:#555')}'>"
                 f"{esc(status)}</span>", _folded(reason(params, r))]
        tds = "".join(f"<td style='text-align:{'left' if k in (0, 7) else 'right'};vertical-align:top'>{c}</td>"
                      for k, c in enumerate(cells))
        body.append(f"<tr>{tds}</tr>")
    caption = f"Motor {esc(motor)}: {esc(summary(rows))}."
    return ("<table class='nutrunner-report' style='font-size:12px;border-collapse:collapse;max-width:1000px'>"
            f"<caption style='text-align:left'>{caption}</caption>"
            f"<thead>{head}</thead><tbody>{''.join(body)}</tbody></table>")


def _entries(node, where: str):
    """``(where, section, key, entry)`` of every ``{value, unit, ...}`` mapping under ``node``, in
    file order; ``section`` is the mapping that holds it (a list item is named by its ``name``)."""
    if isinstance(node, dict):
        for key, item in node.items():
            if isinstance(item, dict) and "value" in item:
                yield where, node, key, item
            elif isinstance(item, (dict, list)):
                yield from _entries(item, f"{where} {key}".strip())
    elif isinstance(node, list):
        for k, item in enumerate(node):
            name = item.get("name", k) if isinstance(item, dict) else k
            yield from _entries(item, f"{where} {name}".strip())


def data_table_html(text: str) -> str:
    """A workbook YAML file (its text) as HTML: its name and source, then one row per value.

    Parameters
    ----------
    text : str
        The file's YAML, with ``{value, unit, note}`` entries (``data/programs/two_step.yaml``).

    Returns
    -------
    str
        A ``<table>``: where (section, step), key, value, unit and note; the other scalars of a
        section (a step's ``until``, the brake's ``mode``) in its first row's "where" cell.
    """
    import html as _html

    import yaml

    doc = yaml.safe_load(text)
    esc = _html.escape
    head = "".join(f"<p><b>{esc(str(doc[k]))}</b></p>" if k == "name" else f"<p>{esc(' '.join(str(doc[k]).split()))}</p>"
                   for k in ("name", "source") if k in doc)
    rows, seen = [], set()
    for where, section, key, e in _entries(doc, ""):
        label = ""
        if where not in seen:            # a section's first row names it, with its other scalars
            seen.add(where)
            extra = [f"{k}: {v}" for k, v in section.items() if not isinstance(v, (dict, list)) and k != "name"]
            label = where + (f" ({', '.join(extra)})" if extra else "")
        left = "<td style='text-align:left'>"          # JupyterLab right-aligns table cells: text reads from the left
        rows.append(f"<tr>{left}{esc(label)}</td>{left}{esc(key)}</td><td style='text-align:right'>{esc(str(e['value']))}"
                    f"</td>{left}{esc(str(e.get('unit', '')))}</td>{left}{esc(str(e.get('note', '')))}</td></tr>")
    th = "".join(f"<th style='text-align:{a}'>{h}</th>" for h, a in
                 (("where", "left"), ("key", "left"), ("value", "right"), ("unit", "left"), ("note", "left")))
    return head + f"<table><thead><tr>{th}</tr></thead><tbody>{''.join(rows)}</tbody></table>"
