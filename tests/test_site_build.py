"""The site builder's parts, without a browser (the pages themselves: tests/browser/test_site.py)."""
from __future__ import annotations

import nbformat
import pytest

from nutrunner_helpers.__main__ import main
from nutrunner_helpers.tools.website import WIDGET_MIME, SiteError, _offline, _share_styles, build_site, static_outputs


def _display(data):
    return nbformat.v4.new_output("display_data", data=data)


def test_widget_outputs_become_static():
    nb = nbformat.v4.new_notebook()
    cell = nbformat.v4.new_code_cell("panel.show()")
    view = {"version_major": 2, "version_minor": 0, "model_id": "abc"}
    cell.outputs = [
        _display({WIDGET_MIME: view, "text/plain": "HBox(children=...)"}),                 # a slider panel
        _display({"text/html": "<img src='data:...'>", "image/png": "STATIC", "text/plain": "<static>"}),
        _display({WIDGET_MIME: view, "image/png": "CANVAS", "text/html": "<div>Figure 1</div>",
                  "text/plain": "Canvas(toolbar=...)"}),                                       # an ipympl canvas
        nbformat.v4.new_output("stream", name="stdout", text="ok\n"),
    ]
    nb.cells.append(cell)
    nb.metadata["widgets"] = {"application/vnd.jupyter.widget-state+json": {}}
    static_outputs(nb)
    outs = nb.cells[0].outputs
    assert [o.get("data", {}).get("image/png") for o in outs] == ["STATIC", "CANVAS", None]
    assert set(outs[1]["data"]) == {"image/png", "text/plain"}
    assert "widgets" not in nb.metadata


class _Exporter:
    require_js_url = "https://cdn.example/require.js"


def test_links_point_at_pages_and_require_js_goes():
    body = ('<script src="https://cdn.example/require.js"></script>'
            '<a href="01_motor_model.ipynb">a</a> <a href="00_index.ipynb#the-series">b</a> '
            '<a href="https://example.org/x.ipynb">c</a> <a href="#sec">d</a>')
    out = _offline(body, _Exporter())
    assert out == ('<a href="01_motor_model.html">a</a> <a href="00_index.html#the-series">b</a> '
                   '<a href="https://example.org/x.ipynb">c</a> <a href="#sec">d</a>')


def test_large_style_sheets_are_shared_in_place():
    big, small = "a{color:red}" * 1000, "b{}"
    page = f'<style type="text/css">{small}</style><style type="text/css">{big}</style><p>x</p>'
    pages = {"01_a.html": page, "02_b.html": page}
    shared = _share_styles(pages)
    assert list(shared.values()) == [big]
    (name,) = shared
    assert pages["01_a.html"] == pages["02_b.html"] == (
        f'<style type="text/css">{small}</style><link rel="stylesheet" href="{name}"><p>x</p>')


def _write(path, *sources):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell(f"# {path.stem}")] + [nbformat.v4.new_code_cell(s) for s in sources]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, path)


def test_a_failing_cell_fails_the_build_and_names_itself(tmp_path):
    src = tmp_path / "nb"
    src.mkdir()
    _write(src / "00_index.ipynb", "print('index')")
    _write(src / "01_broken.ipynb", "x = 1", "x / 0")
    with pytest.raises(SiteError) as err:
        build_site(tmp_path / "site", src, jobs=1, log=lambda line: None)
    assert str(err.value).startswith("01_broken.ipynb: cell 2: ") and "ZeroDivisionError" in str(err.value)
    assert not (tmp_path / "site").exists(), "a failed build wrote pages"


def test_site_command_refuses_a_file(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    assert main(["site", str(tmp_path / "file")]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_a_page_loads_nothing_from_another_host():
    import re

    from nutrunner_helpers.tools.website import MATHJAX_DIR, render_page

    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell("# T\n\n$x^2$ and\n\n```mermaid\ngraph TD; A-->B\n```")]
    page = render_page(nb, "T")
    loads = re.findall(r'<(?:script|link|img|iframe)\b[^>]*\b(?:src|href)="([^"]+)"', page)
    assert loads and all(not re.match(r"[a-z][a-z0-9+.-]*:|//", url) for url in loads), loads
    assert f'src="{MATHJAX_DIR}/MathJax.js?config=' in page
    assert not re.search(r"import\(\s*[\"']https?:", page), "a module is imported from another host (mermaid)"


def test_the_site_ships_the_mathjax_its_pages_ask_for():
    import re

    from nutrunner_helpers.tools.website import _MATHJAX_CONFIG, _TEMPLATE, MATHJAX_DIR, mathjax_files

    files = mathjax_files()
    assert all(name.startswith(f"{MATHJAX_DIR}/") for name in files)
    for config in _MATHJAX_CONFIG.split(","):
        assert f"{MATHJAX_DIR}/config/{config}.js" in files, config
    font = re.search(r'webFont: "([^"]+)"', _TEMPLATE).group(1)
    woff = [n for n in files if n.startswith(f"{MATHJAX_DIR}/fonts/HTML-CSS/{font}/woff/")]
    assert len(woff) > 20, f"the web font {font} the template asks for is not shipped"
    assert b"MathJax.version=\"2.7" in files[f"{MATHJAX_DIR}/MathJax.js"], "nbconvert's template configures MathJax 2"
