"""``release`` and ``site`` never harm a file they did not write (issue 21).

Hostile output folders, through the command line as a student types it.  Each
test is bounded in time (an alarm), and ``site`` never executes a notebook
here: its page builder is a fast stub that records what it was asked to run, so
that a refusal can be shown to come before any notebook runs.

Around every target lives a canary (``canary.txt``, the user's own file
outside the target) and, in the foreign cases, the user's own files inside it;
after every refused run the whole test folder is compared byte for byte (links
by their target, modes too) with what it was before.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import signal
import stat
from pathlib import Path

import pytest

from nutrunner_helpers import edition, website as site_module
from nutrunner_helpers.__main__ import main
from nutrunner_helpers.tools.edition import (
    MANIFEST,
    NOTEBOOK_DIR,
    REPO_DIR,
    ReleaseError,
    notebook_paths,
    prepare_output,
    release,
    write_output,
)

TOOLS = ("release", "site")
CANARY = b"the user's own bytes, not the tool's\n"
SECONDS = 30                     # each test; a refusal takes well under one


@pytest.fixture(autouse=True)
def _bounded():
    """Fail a test that runs longer than ``SECONDS`` (there is no pytest-timeout here)."""
    def late(signum, frame):
        pytest.fail(f"took longer than {SECONDS} s")

    previous = signal.signal(signal.SIGALRM, late)
    signal.alarm(SECONDS)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


class StubPages:
    """``site``'s page builder, fast: it records the notebooks it was asked to execute."""

    def __init__(self):
        self.names, self.build = [], 0

    def __call__(self, path):
        self.names.append(path.name)
        return path.stem + ".html", (f'<style type="text/css">{"p{margin:0}" * 2000}</style>'
                                     f"<h1>{path.stem}</h1><p>build {self.build}</p>")


#: A stand-in for MathJax's files (600 of them, 12 MB): files two and four folders deep, as the site writes them.
MATHJAX = {"mathjax/MathJax.js": b"/* MathJax */\n", "mathjax/config/Safe.js": b"/* Safe */\n",
           "mathjax/jax/output/HTML-CSS/jax.js": b"/* jax */\n"}


@pytest.fixture()
def ran(monkeypatch):
    """The stub page builder of ``site``; ``ran.names`` are the notebooks it ran."""
    stub = StubPages()
    monkeypatch.setattr(site_module, "_page", stub)
    monkeypatch.setattr(site_module, "mathjax_files", lambda: dict(MATHJAX))
    return stub


@pytest.fixture()
def world(tmp_path):
    """A folder for the targets, with the user's canary in it."""
    (tmp_path / "canary.txt").write_bytes(CANARY)
    return tmp_path


def run(tool: str, arg: str, capsys, edition_name: str = "student"):
    """``(exit status, stdout, stderr)`` of the command ``tool`` on ``arg``."""
    argv = ["release", f"--{edition_name}", arg] if tool == "release" else ["site", "--jobs", "1", arg]
    status = main(argv)
    out, err = capsys.readouterr()
    return status, out, err


def snapshot(root: Path) -> dict:
    """Every entry under ``root``, links unfollowed: ``{path: (kind, content, mode)}``."""
    state = {}
    for folder, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(folder, name)
            info = p.lstat()
            if stat.S_ISLNK(info.st_mode):
                state[str(p.relative_to(root))] = ("link", os.readlink(p))
            elif stat.S_ISDIR(info.st_mode):
                state[str(p.relative_to(root))] = ("dir", oct(info.st_mode))
            else:
                state[str(p.relative_to(root))] = ("file", p.read_bytes(), oct(info.st_mode))
    return state


def listing(path: str) -> list | None:
    """The names in ``path`` and in its parent, for a target outside the test folder."""
    out = []
    for p in (Path(path), Path(path).parent):
        try:
            out.append(sorted(os.listdir(p)))
        except (OSError, ValueError):
            out.append(None)
    return out


def assert_one_line(err: str, tool: str, shown: str, words: str):
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert err.startswith(f"{tool}: {shown}: "), err
    assert words in err, err


def own_folder(world: Path, tool: str, name: str = "out") -> Path:
    """A folder ``tool`` wrote in an earlier run (two files and its manifest)."""
    out = prepare_output(world / name, tool)
    write_output(out, {"01_a.ipynb": "{}\n", "index.html": "<p>earlier</p>\n"})
    return world / name


def folder_with(world: Path, entries: dict) -> Path:
    """``world/out`` holding ``entries`` (``{name: bytes}``; ``None`` is a sub-folder)."""
    out = world / "out"
    out.mkdir()
    for name, data in entries.items():
        if data is None:
            (out / name).mkdir()
            (out / name / "inside.txt").write_bytes(CANARY)
        else:
            (out / name).write_bytes(data)
    return out


def write_manifest(out: Path, manifest) -> None:
    text = manifest if isinstance(manifest, str) else json.dumps(manifest)
    (out / MANIFEST).write_text(text)


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# -- the refused folders: (id, builder(world, monkeypatch, tool) -> argument, words of the reason) -----
def _in_empty_folder(world, monkeypatch, arg):
    (world / "here").mkdir()
    monkeypatch.chdir(world / "here")
    return arg


def _cwd_by_name(world, monkeypatch, tool):
    (world / "here").mkdir()
    monkeypatch.chdir(world / "here")
    return str(world / "here")


def _link(world, to):
    (world / "out").symlink_to(to)
    return str(world / "out")


def _edited(world, tool):
    out = own_folder(world, tool)
    with open(out / "01_a.ipynb", "a") as f:
        f.write("the student's answer\n")
    return str(out)


def _listed_now_link(world, tool):
    out = own_folder(world, tool)
    (out / "index.html").unlink()
    (out / "index.html").symlink_to(world / "canary.txt")
    return str(out)


def _listed_now_folder(world, tool):
    out = own_folder(world, tool)
    (out / "index.html").unlink()
    (out / "index.html").mkdir()
    (out / "index.html" / "mine.txt").write_bytes(CANARY)
    return str(out)


def _own_plus(world, tool, name, data=CANARY):
    out = own_folder(world, tool)
    (out / name).write_bytes(data)
    return str(out)


def _other_tools(world, tool):
    return str(own_folder(world, "site" if tool == "release" else "release"))


def _manifest(world, tool, manifest, files=None):
    out = folder_with(world, files or {"01_a.ipynb": b"{}\n"})
    write_manifest(out, manifest(tool) if callable(manifest) else manifest)
    return str(out)


def _manifest_link(world, tool):
    elsewhere = own_folder(world, tool, "elsewhere")
    out = folder_with(world, {})
    (out / MANIFEST).symlink_to(elsewhere / MANIFEST)
    return str(out)


def _manifest_folder(world, tool):
    out = folder_with(world, {MANIFEST: None})
    return str(out)


REFUSED = [
    ("empty-name", lambda w, m, t: "", "an empty name"),
    ("blank-name", lambda w, m, t: "   ", "an empty name"),
    ("root", lambda w, m, t: "/", "is the root folder"),
    ("root-twice", lambda w, m, t: "//", "is the root folder"),
    ("dot", lambda w, m, t: _in_empty_folder(w, m, "."), "'.' or '..'"),
    ("dot-slash", lambda w, m, t: _in_empty_folder(w, m, "./"), "'.' or '..'"),
    ("dotdot", lambda w, m, t: _in_empty_folder(w, m, ".."), "'.' or '..'"),
    ("current-folder-by-name", _cwd_by_name, "is the current folder"),
    ("repo-root", lambda w, m, t: str(REPO_DIR), "is the workbook's own folder"),
    ("repo-root-relative", lambda w, m, t: (m.chdir(REPO_DIR / "tests"), "..")[1], "'.' or '..'"),
    ("repo-parent", lambda w, m, t: str(REPO_DIR.parent), "holds the workbook"),
    ("data", lambda w, m, t: str(REPO_DIR / "data"), "is the workbook's data folder"),
    ("data-slash", lambda w, m, t: str(REPO_DIR / "data") + "/", "is the workbook's data folder"),
    ("new-in-data", lambda w, m, t: str(REPO_DIR / "data" / "edition"), "inside the workbook's data folder"),
    ("notebooks", lambda w, m, t: str(NOTEBOOK_DIR), "source notebooks' own folder"),
    ("new-in-notebooks", lambda w, m, t: str(NOTEBOOK_DIR / "student"), "inside the source notebooks' own folder"),
    ("a-file", lambda w, m, t: str(w / "canary.txt"), "exists and is not a directory"),
    ("under-a-file", lambda w, m, t: str(w / "canary.txt" / "out"), "a file, not a folder"),
    ("deep-under-a-file", lambda w, m, t: str(w / "canary.txt" / "a" / "out"), "under a file"),
    ("missing-parent", lambda w, m, t: str(w / "missing" / "out"), "does not exist; create it first"),
    ("dangling-link", lambda w, m, t: _link(w, w / "nowhere"), "dangling symbolic link"),
    ("link-to-empty-folder", lambda w, m, t: (os.mkdir(w / "empty"), _link(w, w / "empty"))[1],
     "is a symbolic link"),
    ("link-to-own-folder", lambda w, m, t: _link(w, own_folder(w, t, "real")), "is a symbolic link"),
    ("link-to-canary", lambda w, m, t: _link(w, w / "canary.txt"), "is a symbolic link"),
    ("link-loop", lambda w, m, t: _link(w, w / "out"), "symbolic link"),
    ("parent-link-loop", lambda w, m, t: (os.symlink(w / "loop", w / "loop"), str(w / "loop" / "out"))[1],
     "its folder"),
    ("name-too-long", lambda w, m, t: str(w / ("a" * 256)), "256 bytes long"),
    ("name-too-long-utf8", lambda w, m, t: str(w / ("é" * 128)), "256 bytes long"),
    ("nul-in-name", lambda w, m, t: str(w / "a\0b"), "NUL"),
    ("foreign-notebook", lambda w, m, t: str(folder_with(w, {"99_mine.ipynb": CANARY})),
     "did not write (99_mine.ipynb)"),
    ("foreign-index", lambda w, m, t: str(folder_with(w, {"index.html": CANARY})), "did not write (index.html)"),
    ("foreign-pages-and-css", lambda w, m, t: str(folder_with(w, {"01_motor_model.html": CANARY,
                                                                   "style-0123456789ab.css": CANARY,
                                                                   "notes.txt": CANARY, "x.png": CANARY})),
     "did not write (01_motor_model.html, notes.txt, style-0123456789ab.css and 1 more)"),
    ("foreign-git", lambda w, m, t: str(folder_with(w, {".git": None})), "did not write (.git)"),
    ("folder-named-like-a-notebook", lambda w, m, t: str(folder_with(w, {"01_motor_model.ipynb": None})),
     "did not write (01_motor_model.ipynb)"),
    ("link-inside-to-canary", lambda w, m, t: (folder_with(w, {}), os.symlink(w / "canary.txt",
                                                                         w / "out" / "00_index.ipynb"),
                                                str(w / "out"))[2], "did not write (00_index.ipynb)"),
    ("own-plus-foreign-notebook", lambda w, m, t: _own_plus(w, t, "99_mine.ipynb"), "did not write (99_mine.ipynb)"),
    ("own-plus-foreign-index-name", lambda w, m, t: _own_plus(w, t, "index.htm"), "did not write (index.htm)"),
    ("own-file-edited", lambda w, m, t: _edited(w, t), "01_a.ipynb: changed since"),
    ("own-file-now-link-to-canary", lambda w, m, t: _listed_now_link(w, t), "index.html: changed since"),
    ("own-file-now-folder", lambda w, m, t: _listed_now_folder(w, t), "index.html: changed since"),
    ("other-tools-folder", lambda w, m, t: _other_tools(w, t), "not " ),
    ("manifest-lists-outside", lambda w, m, t: _manifest(w, t, lambda tool: {
        "tool": tool, "files": {"../canary.txt": _sha(CANARY), "01_a.ipynb": _sha(b"{}\n")}}),
     f"its {MANIFEST} is not one"),
    ("manifest-lists-absolute", lambda w, m, t: _manifest(w, t, lambda tool: {
        "tool": tool, "files": {str(w / "canary.txt"): _sha(CANARY)}}), f"its {MANIFEST} is not one"),
    ("manifest-lists-itself", lambda w, m, t: _manifest(w, t, lambda tool: {
        "tool": tool, "files": {MANIFEST: "0" * 64}}), f"its {MANIFEST} is not one"),
    ("manifest-not-json", lambda w, m, t: _manifest(w, t, "release wrote this, honest"), f"its {MANIFEST} is not one"),
    ("manifest-a-list", lambda w, m, t: _manifest(w, t, ["01_a.ipynb"]), f"its {MANIFEST} is not one"),
    ("manifest-without-tool", lambda w, m, t: _manifest(w, t, {"files": {}}), f"its {MANIFEST} is not one"),
    ("manifest-is-a-link", lambda w, m, t: _manifest_link(w, t), f"its {MANIFEST} is not one"),
    ("manifest-is-a-folder", lambda w, m, t: _manifest_folder(w, t), f"its {MANIFEST} is not one"),
]


@pytest.mark.parametrize("tool", TOOLS)
@pytest.mark.parametrize("build, words", [c[1:] for c in REFUSED], ids=[c[0] for c in REFUSED])
def test_refused_in_one_line_and_nothing_changes(tool, build, words, world, monkeypatch, capsys, ran):
    arg = build(world, monkeypatch, tool)
    before, outside = snapshot(world), listing(arg)
    status, out, err = run(tool, arg, capsys)
    assert (status, out) == (2, "")
    assert_one_line(err, tool, arg if arg.strip() else repr(arg), words)
    assert snapshot(world) == before, "a refused run changed the test folder"
    assert listing(arg) == outside, "a refused run changed a folder outside the test folder"
    assert ran.names == [], "site executed notebooks before refusing the folder"


def test_refused_other_tools_folder_names_the_writer(world, capsys, ran):
    own_folder(world, "release")
    status, _, err = run("site", str(world / "out"), capsys)
    assert status == 2 and "holds what release wrote, not site" in err


# -- OS errors while writing: one line, the target as it was, no temporary folder left ----------
def _failing_rename(monkeypatch, fail_on: int, exc=PermissionError):
    """``os.rename`` of the tool, raising ``exc`` on its ``fail_on``-th call (1-based)."""
    real, calls = os.rename, []

    def rename(src, dst):
        calls.append((src, dst))
        if len(calls) == fail_on:
            raise exc(errno.EACCES, os.strerror(errno.EACCES), str(dst))
        return real(src, dst)

    monkeypatch.setattr(edition.os, "rename", rename)
    return calls


def assert_failed(status: int, out: str):
    """Exit 2 and no line that says the edition or the site was written (site logs its pages run)."""
    assert status == 2 and "solution(s) removed" not in out and " pages in " not in out, out


@pytest.mark.parametrize("tool", TOOLS)
def test_refused_rename_into_a_new_folder_fails(tool, world, monkeypatch, capsys, ran):
    before = snapshot(world)
    _failing_rename(monkeypatch, 1)
    status, out, err = run(tool, str(world / "out"), capsys)
    assert_failed(status, out)
    assert_one_line(err, tool, str(world / "out"), "Permission denied")
    assert snapshot(world) == before, "a failed write left something behind"


@pytest.mark.parametrize("tool", TOOLS)
@pytest.mark.parametrize("fail_on", [1, 2], ids=["moving-the-old-aside", "moving-the-new-in"])
def test_refused_swap_fails_and_the_old_folder_stays(tool, fail_on, world, monkeypatch, capsys, ran):
    own_folder(world, tool)
    before = snapshot(world)
    calls = _failing_rename(monkeypatch, fail_on)
    status, out, err = run(tool, str(world / "out"), capsys)
    assert_failed(status, out)
    assert_one_line(err, tool, str(world / "out"), "Permission denied")
    assert len(calls) == fail_on + (fail_on == 2), "the old folder was not moved back"
    assert snapshot(world) == before, "a failed swap changed the old folder or left a temporary one"


@pytest.mark.parametrize("tool", TOOLS)
def test_refused_read_only_parent_before_any_notebook(tool, world, monkeypatch, capsys, ran):
    """As root the mode bits do not stop a write; the parent's refusal is what mkdtemp raises."""
    def mkdtemp(*args, **kwargs):
        raise PermissionError(errno.EROFS, os.strerror(errno.EROFS), str(world))

    monkeypatch.setattr(edition.tempfile, "mkdtemp", mkdtemp)
    before = snapshot(world)
    status, out, err = run(tool, str(world / "out"), capsys)
    assert_failed(status, out)
    assert_one_line(err, tool, str(world / "out"), f"cannot write into its folder {world}: Read-only file system")
    assert ran.names == [] and snapshot(world) == before


@pytest.mark.parametrize("tool", TOOLS)
@pytest.mark.parametrize("existing", [False, True], ids=["new", "re-run"])
def test_refused_disk_full_while_writing(tool, existing, world, monkeypatch, capsys, ran):
    if existing:
        own_folder(world, tool)
    before = snapshot(world)
    real_open = open

    def full(file, mode="r", *args, **kwargs):
        if "x" in mode:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(file))
        return real_open(file, mode, *args, **kwargs)

    monkeypatch.setattr(edition, "open", full, raising=False)
    status, out, err = run(tool, str(world / "out"), capsys)
    assert_failed(status, out)
    assert_one_line(err, tool, str(world / "out"), "No space left on device")
    assert snapshot(world) == before


@pytest.mark.parametrize("tool", TOOLS)
def test_refused_an_os_error_elsewhere_is_one_line_not_a_crash(tool, world, monkeypatch, capsys, ran):
    """Before the fix, every OSError of ``release`` was an UnboundLocalError (SiteError)."""
    def broken(source=NOTEBOOK_DIR):
        raise OSError(errno.EIO, os.strerror(errno.EIO), "/some/disk/00_index.ipynb")

    monkeypatch.setattr(edition, "notebook_paths", broken)
    monkeypatch.setattr(site_module, "notebook_paths", broken)
    status, out, err = run(tool, str(world / "out"), capsys)
    assert_failed(status, out)
    assert err == f"{tool}: /some/disk/00_index.ipynb: Input/output error\n"


def test_refused_a_failing_notebook_writes_nothing(world, monkeypatch, capsys):
    def page(path):
        raise site_module.SiteError(f"{path.name}: cell 3: ZeroDivisionError: division by zero")

    monkeypatch.setattr(site_module, "_page", page)
    before = snapshot(world)
    status, out, err = run("site", str(world / "out"), capsys)
    assert (status, out) == (1, "")
    assert err == "site: 00_index.ipynb: cell 3: ZeroDivisionError: division by zero\n"
    assert snapshot(world) == before


@pytest.mark.parametrize("tool", TOOLS)
def test_refused_a_foreign_file_added_while_building(tool, world, capsys):
    """What appears in the target between the check and the write stops the write, untouched."""
    out = prepare_output(world / "out", tool)
    own_folder(world, tool)
    (world / "out" / "notes.txt").write_bytes(CANARY)
    before = snapshot(world)
    with pytest.raises(ReleaseError, match="did not write \\(notes.txt\\)"):
        write_output(out, {"01_a.ipynb": "new\n"})
    assert snapshot(world) == before


# -- allowed: a new, empty or own folder; afterwards it holds exactly the tool's files ------------
def expected_names(tool: str) -> set:
    names = {p.name for p in notebook_paths()}
    if tool == "site":
        names = {Path(n).stem + ".html" for n in names} | {"index.html", ".nojekyll"} | set(MATHJAX)
    return names


def assert_written(target: Path, tool: str):
    names = {p.relative_to(target).as_posix() for p in target.rglob("*") if not p.is_dir()} - {MANIFEST}
    css = {n for n in names if n.startswith("style-") and n.endswith(".css")}
    assert names - css == expected_names(tool) and len(css) == (tool == "site")
    manifest = json.loads((target / MANIFEST).read_text())
    assert manifest["tool"] == tool
    assert manifest["files"] == {n: _sha((target / n).read_bytes()) for n in names}
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o777 & ~umask, "the folder kept mkdtemp's 0o700"


def without(state: dict, prefix: str) -> dict:
    return {k: v for k, v in state.items() if k != prefix and not k.startswith(prefix + "/")}


ALLOWED = [
    ("new-folder", lambda w, m: str(w / "out")),
    ("new-folder-relative", lambda w, m: (m.chdir(w), "out")[1]),
    ("new-folder-trailing-slash", lambda w, m: (m.chdir(w), "out/")[1]),
    ("new-folder-dot-slash", lambda w, m: (m.chdir(w), "./out/.")[1]),
    ("empty-folder", lambda w, m: (os.mkdir(w / "out"), str(w / "out"))[1]),
    ("parent-through-a-link", lambda w, m: (os.mkdir(w / "real"), os.symlink(w / "real", w / "via"),
                                            str(w / "via" / "out"))[2]),
    ("unicode-name", lambda w, m: str(w / "Übung_ß")),
    ("name-of-255-bytes", lambda w, m: str(w / ("a" * 255))),
]


@pytest.mark.parametrize("tool", TOOLS)
@pytest.mark.parametrize("build", [c[1] for c in ALLOWED], ids=[c[0] for c in ALLOWED])
def test_allowed_writes_exactly_its_files(tool, build, world, monkeypatch, capsys, ran):
    arg = build(world, monkeypatch)
    before = snapshot(world)
    status, out, err = run(tool, arg, capsys)
    assert (status, err) == (0, ""), err
    target = (Path.cwd() / arg).resolve()
    assert_written(target, tool)
    rel = str(target.relative_to(world.resolve()))
    assert without(snapshot(world), rel) == without(before, rel), "something beside the target changed"


@pytest.mark.parametrize("tool", TOOLS)
def test_allowed_re_run_replaces_only_its_files(tool, world, capsys, ran):
    target = world / "out"
    assert run(tool, str(target), capsys)[0] == 0
    first = snapshot(target)
    ran.build += 1
    status, _, err = run(tool, str(target), capsys, "teacher")
    assert (status, err) == (0, ""), err
    assert_written(target, tool)
    assert set(snapshot(target)) == set(first)
    assert snapshot(target) != first, "the re-run did not write"
    assert sorted(os.listdir(world)) == ["canary.txt", "out"], "the swap left a folder behind"


def test_refused_a_foreign_file_or_link_in_its_subfolder(world, capsys, ran):
    """A file the user put into the site's mathjax/ folder, or a link in its place, is not the site's to remove."""
    target = world / "out"
    assert run("site", str(target), capsys)[0] == 0
    (target / "mathjax" / "config" / "mine.txt").write_bytes(CANARY)
    before = snapshot(world)
    status, out, err = run("site", str(target), capsys)
    assert (status, out) == (2, "")
    assert_one_line(err, "site", str(target), "did not write (mathjax/config/mine.txt)")
    assert snapshot(world) == before, "a refused run changed a file"
    (target / "mathjax" / "config" / "mine.txt").unlink()
    elsewhere = world / "elsewhere"
    (target / "mathjax" / "jax").rename(elsewhere)                      # its files, now behind a link
    os.symlink(elsewhere, target / "mathjax" / "jax")
    before = snapshot(world)
    status, out, err = run("site", str(target), capsys)
    assert (status, out) == (2, "")
    assert_one_line(err, "site", str(target), "did not write (mathjax/jax)")
    assert snapshot(world) == before, "a refused run changed a file"


@pytest.mark.parametrize("tool", TOOLS)
def test_allowed_re_run_after_the_user_removed_one_of_its_files(tool, world, capsys, ran):
    target = world / "out"
    assert run(tool, str(target), capsys)[0] == 0
    (target / ("01_motor_model." + ("ipynb" if tool == "release" else "html"))).unlink()
    assert run(tool, str(target), capsys)[0] == 0
    assert_written(target, tool)


def test_allowed_a_notebook_that_left_the_series_goes(world):
    src = world / "src"
    src.mkdir()
    for p in notebook_paths()[:3]:
        (src / p.name).write_bytes(p.read_bytes())
    assert len(release(world / "out", "student", source=src)) == 3
    (src / notebook_paths()[2].name).unlink()
    assert len(release(world / "out", "student", source=src)) == 2
    assert sorted(os.listdir(world / "out")) == sorted([MANIFEST, *(p.name for p in notebook_paths()[:2])])


def test_allowed_release_and_site_api_keep_their_results(world, ran):
    counts = release(world / "rel", "student")
    assert sum(counts.values()) >= 1 and set(counts) == {p.name for p in notebook_paths()}
    pages = site_module.build_site(world / "site", jobs=1, log=lambda line: None)
    assert pages[0] == world / "site" / "index.html" and len(pages) == len(notebook_paths()) + 1
    assert (world / "site" / "index.html").read_bytes() == (world / "site" / "00_index.html").read_bytes()


# -- canaries: what a link or a hard link reaches stays as it was -----------------------------------
@pytest.mark.parametrize("tool", TOOLS)
def test_canary_hard_link_to_a_written_file_is_not_written_through(tool, world, capsys, ran):
    """The old ``release`` rewrote its files in place: a hard link to one saw the new text."""
    target = world / "out"
    assert run(tool, str(target), capsys)[0] == 0
    name = "01_motor_model." + ("ipynb" if tool == "release" else "html")
    os.link(target / name, world / "my_copy")
    kept = (world / "my_copy").read_bytes()
    ran.build += 1
    assert run(tool, str(target), capsys, "teacher")[0] == 0
    assert (target / name).read_bytes() != kept, "the re-run wrote the same bytes: the test shows nothing"
    assert (world / "my_copy").read_bytes() == kept and (world / "canary.txt").read_bytes() == CANARY


@pytest.mark.parametrize("tool", TOOLS)
def test_canary_link_beside_the_target_and_parent_link(tool, world, capsys, ran):
    """A link in the parent (to the canary) and the way in through a linked parent are not touched."""
    (world / "real").mkdir()
    (world / "via").symlink_to(world / "real")
    (world / "real" / "00_index.ipynb").symlink_to(world / "canary.txt")
    for _ in range(2):
        assert run(tool, str(world / "via" / "out"), capsys)[0] == 0
    assert os.readlink(world / "real" / "00_index.ipynb") == str(world / "canary.txt")
    assert (world / "canary.txt").read_bytes() == CANARY
    assert sorted(os.listdir(world / "real")) == ["00_index.ipynb", "out"]


@pytest.mark.parametrize("tool", TOOLS)
def test_canary_prepare_output_writes_nothing(tool, world):
    before = snapshot(world)
    out = prepare_output(world / "out", tool)
    assert out.owned is None and out.target == world.resolve() / "out"
    assert snapshot(world) == before
