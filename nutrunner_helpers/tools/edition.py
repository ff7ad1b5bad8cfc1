"""Student and teacher editions of the notebooks: ``python -m nutrunner_helpers release``.

The solution convention
-----------------------
A worked solution is marked in exactly one of two ways:

* in a **markdown** cell, a block that opens with ``<details><summary>Solution``
  (spaces and line breaks between the tags are allowed) and ends with its
  matching ``</details>``; the rest of the cell (the navigation line, say) is
  kept;
* a whole cell (code or markdown) with the cell tag ``solution``
  (``"metadata": {"tags": ["solution"]}``), for a solution that is code to run.

The student edition removes every such block and cell; a markdown cell that
is left empty is dropped.  It keeps everything else: the exercise's text, its
``my_x = None`` cell and the check function's call, which then returns
"NOT ANSWERED YET" (see :class:`nutrunner_helpers.course.exercises.Answer`).
The teacher edition keeps the solutions.  Both are written without outputs
and execution counts, sorted and indented as ``nbformat`` writes them, so that
the same notebooks give the same bytes.

A ``<summary>`` that names a solution in any other form (``<summary>Solution``
after other text, ``<summary><b>Solution</b>``, an unclosed block) is refused
with a :class:`ReleaseError` that names the notebook and the cell: a solution
must never reach students because it was spelled differently.

The output folder
-----------------
``release`` and ``site`` write only into a folder they create, or into one
that holds their own manifest (:data:`MANIFEST`: the tool's name and the
SHA-256 of every file it wrote) from an earlier run.  Anything else is refused
in one line before any work is done (:func:`prepare_output`): an empty name,
``/``, ``.``, the workbook's own folders, a file, a symbolic link (dangling or
not), a folder under a file or missing, a name longer than the file system
allows, a folder that holds a file the tool did not write or a file it wrote
that has changed since.  The files are written into a temporary folder beside
the target, which then takes the target's place by rename; the previous run's
folder is removed file by file, only the files its manifest lists
(:func:`write_output`).  A failure leaves the target as it was.

A file may lie in a subfolder (the site's ``mathjax/...``): its name is then a
relative path with ``/``, each part a plain name.  The subfolders count as the
tool's own only while they hold nothing but its files (no link, no other file),
and are removed with the files when they are left empty.
"""
from __future__ import annotations

import copy
import hashlib
import json
import os
import re
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

__all__ = ["EDITIONS", "MANIFEST", "NOTEBOOK_DIR", "Output", "ReleaseError", "SOLUTION_TAG",
           "notebook_paths", "prepare_output", "release", "strip_solutions", "write_output"]

#: The workbook's own folder (the repository) and its notebooks and data.
REPO_DIR = Path(__file__).resolve().parents[2]
NOTEBOOK_DIR = REPO_DIR / "notebooks"
_DATA_DIR = REPO_DIR / "data"
#: The file, in a folder ``release`` or ``site`` wrote, that lists what it wrote.
MANIFEST = ".nutrunner-manifest.json"
EDITIONS = ("student", "teacher")
#: The cell tag of a cell that is a solution as a whole.
SOLUTION_TAG = "solution"
_NAME = re.compile(r"^\d\d_[A-Za-z0-9_]+\.ipynb$")
_OPEN = re.compile(r"<details>\s*<summary>\s*Solution\b", re.I)
_TAG = re.compile(r"</?details\b[^>]*>", re.I)
_SUMMARY_SOLUTION = re.compile(r"<summary\b[^>]*>[^\n]*?solution", re.I)


class ReleaseError(ValueError):
    """A notebook or a directory the release cannot use; the message is one line."""


# -- the output folder ----------------------------------------------------------------
@dataclass(frozen=True)
class Output:
    """A folder checked by :func:`prepare_output`, for :func:`write_output`.

    Attributes
    ----------
    target : Path
        The folder, absolute; its parent is resolved, the folder itself is no link.
    shown : str
        The folder as the user named it, for messages.
    tool : str
        ``"release"`` or ``"site"``: the tool that writes it.
    owned : dict or None
        ``None`` when the folder does not exist yet; else ``{file name: sha256}``
        of the files the tool wrote there (``{}`` for an empty folder).
    source : Path
        The notebooks' folder, which the target must not be or be in.
    """

    target: Path
    shown: str
    tool: str
    owned: dict | None
    source: Path


def prepare_output(path: Path | str, tool: str, source: Path | str = NOTEBOOK_DIR) -> Output:
    """Check that ``tool`` may write into the folder ``path``; nothing is written.

    Parameters
    ----------
    path : path
        The folder to write into: a new one (its parent exists), an empty one, or
        one that holds ``tool``'s own manifest and only the files it lists, unchanged.
    tool : str
        The writer's name, ``"release"`` or ``"site"``.
    source : path
        The notebooks' folder (not a place to write into).

    Returns
    -------
    Output

    Raises
    ------
    ReleaseError
        In one line naming ``path`` and why, for any other folder (see the module's docstring).
    """
    text = os.fspath(path)
    shown = text if text.strip() else repr(text)

    def refuse(why):
        raise ReleaseError(f"{shown}: {why}")

    parent, name = _parent_and_name(text, refuse)
    target = parent / name
    _refuse_workbook_folders(target, Path(source), tool, refuse)
    try:
        info = os.lstat(target)
    except FileNotFoundError:
        owned = None
    except OSError as exc:
        refuse(exc.strerror)
    else:
        owned = _owned_files(target, info, tool, refuse)
    _probe_writable(parent, tool, refuse)
    return Output(target, shown, tool, owned, Path(source))


def _parent_and_name(text: str, refuse) -> tuple[Path, str]:
    """The resolved, existing parent folder of ``text`` and its last name, or a refusal."""
    if not text.strip():
        refuse("an empty name; name the folder to write into")
    if "\0" in text:
        refuse("the name holds a NUL character")
    path = Path(text)                            # "out/." is "out", "out/" too
    if path.anchor and path == Path(path.anchor):
        refuse("is the root folder; name a new folder to write into")
    if path.name in ("", ".."):
        refuse("names a folder by '.' or '..'; name the folder itself")
    try:
        parent = path.absolute().parent.resolve(strict=True)
    except FileNotFoundError:
        refuse(f"its folder {path.parent} does not exist; create it first")
    except NotADirectoryError:
        refuse("is under a file, not a folder")
    except (OSError, RuntimeError) as exc:       # a symlink loop, a name too long on the way
        refuse(f"its folder {path.parent}: {getattr(exc, 'strerror', None) or exc}")
    if not parent.is_dir():
        refuse(f"is under {path.parent}, a file, not a folder")
    limit = _name_max(parent)
    if len(os.fsencode(path.name)) > limit:
        refuse(f"the name is {len(os.fsencode(path.name))} bytes long; this file system allows {limit}")
    return parent, path.name


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        return 255


def _refuse_workbook_folders(target: Path, source: Path, tool: str, refuse) -> None:
    """Refuse the repository, its notebooks and data (and what is inside those), and the current folder."""
    what = "edition" if tool == "release" else tool
    for folder, name in ((source.resolve(), "the source notebooks' own folder"),
                         (NOTEBOOK_DIR, "the workbook's notebooks folder"),
                         (_DATA_DIR, "the workbook's data folder")):
        if target == folder:
            refuse(f"is {name}; write the {what} elsewhere")
        if target.is_relative_to(folder):
            refuse(f"is inside {name} ({folder}); write the {what} elsewhere")
    if target == REPO_DIR:
        refuse(f"is the workbook's own folder; write the {what} into a new folder")
    if REPO_DIR.is_relative_to(target):
        refuse(f"holds the workbook ({REPO_DIR}); write the {what} into a new folder")
    try:
        here = Path.cwd().resolve()
    except OSError:                              # the current folder was removed
        here = None
    if target == here:
        refuse(f"is the current folder; name a new folder to write the {what} into")


def _owned_files(target: Path, info: os.stat_result, tool: str, refuse) -> dict:
    """``{name: sha256}`` of the files ``tool`` wrote in the existing ``target``, or a refusal."""
    if stat.S_ISLNK(info.st_mode):
        link = os.readlink(target)
        if not os.path.exists(target):
            refuse(f"is a dangling symbolic link (to {link}); name a real folder")
        refuse(f"is a symbolic link (to {link}); name the folder itself, not a link to it")
    if not stat.S_ISDIR(info.st_mode):
        refuse("exists and is not a directory; name a folder")
    try:
        names = _tree(target)
    except OSError as exc:
        refuse(exc.strerror)
    if not names:
        return {}
    if MANIFEST not in names:
        refuse(f"the folder holds files that {tool} did not write ({_few(n for n in names if '/' not in n)}); "
               "choose an empty or new folder")
    owned = _read_manifest(target / MANIFEST, tool, refuse)
    folders = {f for f in _folders_of(owned) & names if _real_folder(target / f)}
    foreign = names - set(owned) - folders - {MANIFEST}          # a link where a subfolder was is foreign
    above = foreign | set(owned)                 # name the top of a foreign tree; a folder where a file was is "changed"
    foreign = {n for n in foreign if not _folders_of([n]) & above}
    if foreign:
        refuse(f"the folder holds files that {tool} did not write ({_few(foreign)}); "
               "move them away or choose an empty or new folder")
    changed = [name for name in sorted(names & set(owned))
               if not _is_as_written(target / name, owned[name], target)]
    if changed:
        it = "it" if len(changed) == 1 else "them"
        refuse(f"{_few(changed)}: changed since {tool} wrote {it}; move {it} away or choose another folder")
    return owned


def _few(names) -> str:
    names = sorted(names)
    return ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def _read_manifest(path: Path, tool: str, refuse) -> dict:
    """The ``{name: sha256}`` of ``tool``'s manifest at ``path``, or a refusal."""
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            raise ValueError("not a regular file")
        with open(path, "rb") as f:
            data = json.loads(f.read(1_000_000))
        files, writer = data["files"], data["tool"]
        if not (isinstance(files, dict) and all(_plain(n) and isinstance(h, str) for n, h in files.items())):
            raise ValueError("its file list is not one of plain names")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        refuse(f"its {MANIFEST} is not one {tool} wrote ({exc}); choose an empty or new folder")
    if writer != tool:
        refuse(f"the folder holds what {writer!s:.20} wrote, not {tool}; choose an empty or new folder")
    return files


def _plain(name) -> bool:
    """A file's name in the folder: a plain name or a relative path of plain names joined by ``/``; not the manifest."""
    if not isinstance(name, str) or name == MANIFEST or "\0" in name or (os.sep != "/" and os.sep in name):
        return False
    return all(part not in ("", ".", "..") for part in name.split("/"))


def _folders_of(names) -> set:
    """The subfolders (``a``, ``a/b``) the relative file names ``names`` lie in."""
    folders = set()
    for name in names:
        parts = name.split("/")[:-1]
        folders.update("/".join(parts[: k + 1]) for k in range(len(parts)))
    return folders


def _tree(folder: Path) -> set:
    """Every entry under ``folder`` as a relative ``/`` path: files, links and subfolders (links not followed)."""
    names = set()
    for root, dirs, files in os.walk(folder, onerror=_raise):
        rel = Path(root).relative_to(folder).as_posix()
        prefix = "" if rel == "." else rel + "/"
        names.update(prefix + n for n in files)
        names.update(prefix + d for d in dirs)   # a link to a folder is listed, never entered
    return names


def _real_folder(path: Path) -> bool:
    """``path`` is a folder, not a link to one."""
    try:
        return stat.S_ISDIR(os.lstat(path).st_mode)
    except OSError:
        return False


def _raise(exc: OSError):
    raise exc


def _is_as_written(path: Path, digest: str, top: Path | None = None) -> bool:
    """``path`` is a regular file (no link, nor a link on the way from ``top``) with the SHA-256 ``digest``."""
    try:
        if top is not None:
            for folder in list(path.relative_to(top).parents)[:-1]:
                if not stat.S_ISDIR(os.lstat(top / folder).st_mode):
                    return False
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return False
        with open(path, "rb") as f:
            return hashlib.file_digest(f, "sha256").hexdigest() == digest
    except OSError:
        return False


def _probe_writable(parent: Path, tool: str, refuse) -> None:
    """Make and remove a folder in ``parent`` (where the temporary folder goes), or refuse."""
    try:
        os.rmdir(tempfile.mkdtemp(prefix=f".{tool}-", dir=parent))
    except OSError as exc:
        refuse(f"cannot write into its folder {parent}: {exc.strerror or exc}")


def write_output(out: Output, files: dict) -> list[Path]:
    """Write ``files`` (``{name: text or bytes}``) as the folder ``out.target``, in one step.

    The files and the manifest go into a temporary folder beside the target,
    which is renamed into place; a previous run's folder is first renamed
    aside, then its files (those of its manifest, unchanged) are removed.  The
    target is checked again just before: a file added meanwhile stops the write.

    Parameters
    ----------
    out : Output
        The checked target (:func:`prepare_output`).
    files : dict of str to str or bytes
        The files to write, by name.

    Returns
    -------
    list of Path
        The files written, in the order of ``files``.

    Raises
    ------
    ReleaseError
        In one line naming the target, if the target is no longer usable or an
        OS error stops the write; the target is then as it was, the temporary folder gone.
    """
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.tool}-", dir=out.target.parent))
    except OSError as exc:
        raise ReleaseError(f"{out.shown}: cannot write into its folder: {exc.strerror or exc}") from None
    placed = False
    try:
        _fill(tmp, files, out.tool)
        now = prepare_output(out.target, out.tool, out.source)
        _place(tmp, now)
        placed = True
    except OSError as exc:
        raise ReleaseError(f"{out.shown}: {exc.strerror or exc}") from None
    finally:
        if not placed:
            _remove_temporary(tmp)
    return [out.target / name for name in files]


def _fill(folder: Path, files: dict, tool: str) -> None:
    """Write ``files`` and their manifest into the new, empty ``folder``; make it a folder's usual mode."""
    digests = {}
    for name, data in files.items():
        if not _plain(name):
            raise ReleaseError(f"{name!r}: not a plain file name")
        data = data.encode("utf-8") if isinstance(data, str) else bytes(data)
        if "/" in name:
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
        with open(folder / name, "xb") as f:
            f.write(data)
        digests[name] = hashlib.sha256(data).hexdigest()
    manifest = {"tool": tool, "files": digests}
    with open(folder / MANIFEST, "x", encoding="utf-8") as f:
        f.write(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(folder, 0o777 & ~umask)             # mkdtemp's folder is 0o700


def _place(new: Path, out: Output) -> None:
    """Rename the folder ``new`` to ``out.target``; the previous run's folder goes, file by file."""
    if out.owned is None:
        os.rename(new, out.target)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{out.tool}-old-", dir=out.target.parent))
    try:
        os.rename(out.target, old)               # over the empty folder just made
    except OSError:
        os.rmdir(old)
        raise
    try:
        os.rename(new, out.target)
    except OSError:
        os.rename(old, out.target)
        raise
    _remove_owned(old, out.owned)


def _remove_owned(folder: Path, owned: dict) -> None:
    """Remove ``folder``'s manifest and the files it lists if unchanged, then the folder if empty.

    A file that is not as written (changed in the meantime) is left, and so is the folder.
    """
    for name, digest in owned.items():
        if _is_as_written(folder / name, digest, folder):
            os.unlink(folder / name)
    for sub in sorted(_folders_of(owned), key=lambda f: -f.count("/")):     # the deepest first
        if _real_folder(folder / sub):
            try:
                os.rmdir(folder / sub)
            except OSError:                      # not empty: what is left is not ours
                pass
    try:
        os.unlink(folder / MANIFEST)
    except FileNotFoundError:                    # an empty folder had none
        pass
    try:
        os.rmdir(folder)
    except OSError:                              # not empty: what is left is not ours
        pass


def _remove_temporary(folder: Path) -> None:
    """Remove the temporary folder this run made (only the files it wrote are in it)."""
    import shutil

    shutil.rmtree(folder, ignore_errors=True)


def notebook_paths(source: Path | str = NOTEBOOK_DIR) -> list[Path]:
    """The series' notebooks ``NN_name.ipynb`` in ``source``, in order.

    Parameters
    ----------
    source : path, optional
        The folder of the notebooks (default: the clone's ``notebooks/``).

    Raises
    ------
    ReleaseError
        ``source`` is no folder, or holds no notebook ``NN_name.ipynb``.
    """
    source = Path(source)
    if not source.is_dir():
        raise ReleaseError(f"{source}: not a directory of notebooks")
    paths = sorted(p for p in source.iterdir() if _NAME.match(p.name))
    if not paths:
        raise ReleaseError(f"{source}: no notebook named NN_name.ipynb")
    return paths


def _cut_solutions(text: str, where: str) -> tuple[str, int]:
    """``text`` without its ``<details><summary>Solution`` blocks, and how many were cut."""
    out, pos, cut = [], 0, 0
    while True:
        m = _OPEN.search(text, pos)
        if m is None:
            break
        depth, end = 0, None
        for tag in _TAG.finditer(text, m.start()):
            depth += -1 if tag.group().startswith("</") else 1
            if depth == 0:
                end = tag.end()
                break
        if end is None:
            raise ReleaseError(f"{where}: a <details><summary>Solution block has no closing </details>")
        out.append(text[pos:m.start()])
        pos, cut = end, cut + 1
    rest = text[pos:]
    out.append(rest)
    kept = "".join(out)
    if _SUMMARY_SOLUTION.search(kept):
        raise ReleaseError(f"{where}: a <summary> names a solution but does not follow the convention "
                           "'<details><summary>Solution ... </details>' (or tag the cell 'solution')")
    # the blank lines the block leaves between the text before and after it
    kept = re.sub(r"\n{3,}", "\n\n", kept).strip("\n") if cut else kept
    return kept, cut


def _is_solution_cell(cell) -> bool:
    return SOLUTION_TAG in (cell.get("metadata", {}).get("tags") or [])


def strip_solutions(nb, name: str = "notebook"):
    """A copy of ``nb`` (a ``nbformat`` notebook) without its worked solutions.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The notebook (left unchanged).
    name : str, optional
        How messages name it (default ``"notebook"``).

    Returns
    -------
    nb : NotebookNode
        The student edition's notebook.
    removed : int
        How many solutions (blocks and tagged cells) were removed.

    Raises
    ------
    ReleaseError
        If a solution does not follow the convention (see the module's docstring).
    """
    nb = copy.deepcopy(nb)
    cells, removed = [], 0
    for k, cell in enumerate(nb.cells):
        where = f"{name}: cell {k}"
        if _is_solution_cell(cell):
            removed += 1
            continue
        if cell.cell_type == "markdown":
            text, cut = _cut_solutions(cell.source, where)
            removed += cut
            if cut and not text.strip():
                continue
            cell.source = text
        cells.append(cell)
    nb.cells = cells
    return nb, removed


def _clean(nb, edition: str):
    """Outputs and execution counts cleared; the edition named in the metadata."""
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
        cell.get("metadata", {}).pop("execution", None)
    nb.metadata.pop("widgets", None)
    nb.metadata["nutrunner"] = {"edition": edition}
    return nb


def release(out_dir: Path | str, edition: str = "student", source: Path | str = NOTEBOOK_DIR) -> dict:
    """Write the ``edition`` of every notebook of ``source`` as the folder ``out_dir``.

    ``out_dir`` is new, empty, or an earlier release's (see :func:`prepare_output`);
    afterwards it holds exactly the series and the manifest.

    Parameters
    ----------
    out_dir : path
        The folder to write: new, empty, or an earlier release's.
    edition : {'student', 'teacher'}, optional
        The student edition strips the worked solutions; the teacher's keeps them
        (default ``'student'``).
    source : path, optional
        The folder of the notebooks (default: the clone's ``notebooks/``).

    Returns
    -------
    dict
        ``{notebook name: number of solutions removed}`` (0 for the teacher edition).

    Raises
    ------
    ReleaseError
        In one line, for a notebook that breaks the convention or a folder that
        cannot be used; nothing is written then.
    """
    import nbformat

    if edition not in EDITIONS:
        raise ReleaseError(f"edition {edition!r}: use one of {', '.join(EDITIONS)}")
    out = prepare_output(out_dir, "release", source)
    paths = notebook_paths(source)
    written, counts = {}, {}
    for p in paths:
        try:
            nb = nbformat.read(p, as_version=4)
        except Exception as exc:  # noqa: BLE001 - one line for the user
            raise ReleaseError(f"{p.name}: not a readable notebook ({type(exc).__name__}: {exc})") from None
        removed = 0
        if edition == "student":
            nb, removed = strip_solutions(nb, p.name)
        written[p.name] = nbformat.writes(_clean(nb, edition)) + "\n"
        counts[p.name] = removed
    write_output(out, written)
    return counts
