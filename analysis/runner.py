"""Execute the notebooks of ``analysis/`` with nbclient; write them as HTML beside their figures.

``python -m analysis --size {small,full} --out DIR [--only NAME ...]`` (``make analysis`` runs
``--size full --out results/analysis``). For each notebook:

1. read it and replace, in memory, the source of its one cell tagged ``parameters`` with
   ``SIZE = ...`` and ``OUT = ...`` (the committed notebook is never touched; no papermill);
2. execute it in a fresh kernel of *this* Python, with ``analysis/`` as the working directory
   (so that ``import common`` works, as it does in Jupyter);
3. write ``DIR/<notebook>.html`` (nbconvert's `HTMLExporter`); the notebooks write their figures
   themselves, as ``DIR/<figure>.png``.

**The kernel.** ``python3`` is used when its kernelspec runs this interpreter: its command is a
bare ``python``/``python3`` (jupyter_client replaces it with `sys.executable`) or the path of
`sys.executable` (the venv's own spec under ``sys.prefix``). Otherwise, e.g. a user-wide
``python3`` spec that runs another Python, a spec pointing to `sys.executable` is written to a
temporary folder and used instead. The kernel talks over local (IPC) sockets in a temporary
folder, not TCP ports.

``--readme README.md`` (full size only): when every notebook ran, the README's block between
``<!-- findings begin -->`` and ``<!-- findings end -->`` is replaced by the run's
``DIR/findings.md`` (`copy_findings`), so refreshing the README's findings is one step.

Exit status: 0 when every notebook ran; 1 when one failed (its HTML is still written, with the
error in it, and the others still run); 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import nbformat
from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel
from jupyter_client.manager import AsyncKernelManager
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError
from nbconvert import HTMLExporter
from nbformat import NotebookNode

__all__ = [
    "FINDINGS_BEGIN",
    "FINDINGS_END",
    "HERE",
    "NOTEBOOKS",
    "SIZES",
    "copy_findings",
    "execute_notebook",
    "inject_parameters",
    "kernel_manager",
    "main",
    "notebook_path",
    "runs_this_python",
    "write_html",
]

SIZES = ("small", "full")
NOTEBOOKS = ("foraging_efficiency", "exploration")
HERE = Path(__file__).resolve().parent
KERNEL_NAME = "python3"
# Seconds one cell may run, by size (the full sweep is one long cell).
TIMEOUTS = {"small": 600, "full": 4 * 3600}
FINDINGS_BEGIN, FINDINGS_END = "<!-- findings begin -->", "<!-- findings end -->"


def notebook_path(name: str) -> Path:
    """``analysis/<name>.ipynb``."""
    return HERE / f"{name}.ipynb"


def inject_parameters(nb: NotebookNode, **values: Any) -> NotebookNode:
    """Replace the source of the notebook's cell tagged ``parameters`` by ``name = repr(value)``
    lines (in place; also returned).

    Raises:
        ValueError: when the notebook has no such cell, or more than one.
    """
    cells = [c for c in nb.cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    if len(cells) != 1:
        raise ValueError(f"expected one cell tagged 'parameters', found {len(cells)}")
    cells[0].source = "\n".join(f"{name} = {value!r}" for name, value in values.items())
    return nb


def runs_this_python(argv: Sequence[str]) -> bool:
    """Whether a kernelspec command runs `sys.executable` (see the module docstring)."""
    if not argv:
        return False
    exe = argv[0]
    major, minor = sys.version_info[:2]
    if exe in {"python", f"python{major}", f"python{major}.{minor}"}:
        return True  # jupyter_client launches sys.executable for these
    return os.path.abspath(exe) == os.path.abspath(sys.executable)


@contextmanager
def kernel_manager() -> Iterator[AsyncKernelManager]:
    """A kernel manager whose kernel is this Python's ipykernel (see the module docstring)."""
    specs = KernelSpecManager()
    try:
        argv = specs.get_kernel_spec(KERNEL_NAME).argv
    except NoSuchKernel:
        argv = []
    with tempfile.TemporaryDirectory(prefix="colony-kernels-") as tmp:
        name = KERNEL_NAME
        if not runs_this_python(argv):
            name = "colony-python"
            folder = Path(tmp) / name
            folder.mkdir()
            spec = {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "display_name": f"Python ({sys.executable})",
                "language": "python",
            }
            (folder / "kernel.json").write_text(json.dumps(spec), encoding="utf-8")
            specs = KernelSpecManager(kernel_dirs=[tmp])
        # Local sockets in the temporary folder rather than TCP ports on the loopback.
        yield AsyncKernelManager(
            kernel_name=name,
            kernel_spec_manager=specs,
            transport="ipc",
            ip=str(Path(tmp) / "kernel"),
        )


def execute_notebook(
    nb: NotebookNode | str | os.PathLike,
    *,
    parameters: dict[str, Any] | None = None,
    cwd: str | os.PathLike = HERE,
    timeout: int | None = None,
) -> NotebookNode:
    """Execute a notebook (a path or a node, changed in place) with its parameters replaced.

    Returns:
        The executed notebook.

    Raises:
        CellExecutionError: when a cell fails (the notebook then holds the outputs so far).
    """
    if not isinstance(nb, NotebookNode):
        nb = nbformat.read(os.fspath(nb), as_version=4)
    if parameters:
        inject_parameters(nb, **parameters)
    with kernel_manager() as km:
        client = NotebookClient(
            nb,
            km=km,
            timeout=timeout,
            startup_timeout=120,
            resources={"metadata": {"path": os.fspath(cwd)}},
        )
        client.execute(cleanup_kc=True)
    return nb


def write_html(nb: NotebookNode, path: str | os.PathLike) -> Path:
    """The notebook as one self-contained HTML file (figures embedded), written atomically."""
    from colony.output import write_text

    body, _ = HTMLExporter().from_notebook_node(nb)
    return write_text(Path(path), body)


def copy_findings(findings: str | os.PathLike, readme: str | os.PathLike) -> Path:
    """Replace the block between the findings markers of ``readme`` by the text of ``findings``
    (its first line, an HTML comment saying where it came from, is kept too); written atomically.

    Raises:
        ValueError: when ``readme`` does not have each marker once, in order.
    """
    from colony.output import write_text

    text = Path(readme).read_text(encoding="utf-8")
    if text.count(FINDINGS_BEGIN) != 1 or text.count(FINDINGS_END) != 1:
        raise ValueError(f"{readme}: needs one {FINDINGS_BEGIN!r} and one {FINDINGS_END!r}")
    head, _, rest = text.partition(FINDINGS_BEGIN)
    if FINDINGS_END not in rest:
        raise ValueError(f"{readme}: {FINDINGS_END!r} comes before {FINDINGS_BEGIN!r}")
    _, _, tail = rest.partition(FINDINGS_END)
    body = Path(findings).read_text(encoding="utf-8").strip("\n")
    return write_text(Path(readme), f"{head}{FINDINGS_BEGIN}\n{body}\n{FINDINGS_END}{tail}")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m analysis",
        description="Execute the analysis notebooks at a size; write HTML and PNG figures.",
    )
    p.add_argument(
        "--size", default="full", help="small (a quick check, as the tests run) or full (default)"
    )
    p.add_argument("--out", type=Path, default=Path("results/analysis"), help="output folder")
    p.add_argument(
        "--only", action="append", default=None, metavar="NAME", help="run only this notebook"
    )
    p.add_argument(
        "--readme",
        type=Path,
        default=None,
        metavar="PATH",
        help="full size only: copy the run's findings.md into this README's findings block",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """The command; returns the exit status."""
    args = _parser().parse_args(argv)
    problems = []
    if args.size not in SIZES:
        problems.append(f"--size: must be one of {', '.join(SIZES)} (got {args.size!r})")
    names = list(args.only) if args.only else list(NOTEBOOKS)
    for name in names:
        if name not in NOTEBOOKS:
            problems.append(f"--only: no notebook {name!r}; one of {', '.join(NOTEBOOKS)}")
    if args.readme is not None:
        if args.size != "full":
            problems.append("--readme: only the findings of a full-size run go into the README")
        elif not args.readme.is_file():
            problems.append(f"--readme: no file {str(args.readme)!r}")
        else:
            text = args.readme.read_text(encoding="utf-8")
            if text.count(FINDINGS_BEGIN) != 1 or text.count(FINDINGS_END) != 1:
                problems.append(
                    f"--readme: {str(args.readme)!r} needs exactly one findings block, "
                    f"{FINDINGS_BEGIN} ... {FINDINGS_END}"
                )
    if problems:
        for line in problems:
            print(f"python -m analysis: {line}", file=sys.stderr)
        return 2
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    failed = []
    clock = time.perf_counter()
    for name in names:
        start = time.perf_counter()
        before = {p.name: p.stat().st_mtime_ns for p in out.glob("*.png")}
        nb = nbformat.read(notebook_path(name), as_version=4)
        print(f"{name}: running at size {args.size} ...", flush=True)
        error = None
        try:
            execute_notebook(
                nb, parameters={"SIZE": args.size, "OUT": str(out)}, timeout=TIMEOUTS[args.size]
            )
        except CellExecutionError as exc:
            error = exc
        html = write_html(nb, out / f"{name}.html")
        figures = sorted(
            p.name for p in out.glob("*.png") if before.get(p.name) != p.stat().st_mtime_ns
        )
        seconds = time.perf_counter() - start
        if error is not None:
            failed.append(name)
            print(f"{name}: FAILED after {seconds:.0f} s; see {html}", file=sys.stderr)
            print(str(error).strip().splitlines()[-1], file=sys.stderr)
        else:
            print(f"{name}: {seconds:.0f} s; wrote {html.name} and {', '.join(figures)}")
    total = time.perf_counter() - clock
    print(f"{len(names) - len(failed)} of {len(names)} notebooks ran, in {total:.0f} s")
    if args.readme is not None and not failed:
        readme = copy_findings(out / "findings.md", args.readme)
        print(f"copied {out / 'findings.md'} into {readme}")
    return 1 if failed else 0
