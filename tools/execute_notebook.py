"""Execute the tuning notebook and store it with its outputs, so its plots show where people
look (GitHub, a file browser). ``tests/test_notebook.py`` re-executes it and checks the stored
figures are still what it draws.

Run: python tools/execute_notebook.py [notebooks/pi_tuning.ipynb]
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parent.parent


def execute(path: Path) -> nbformat.NotebookNode:
    """The notebook at ``path``, run top to bottom in a fresh kernel (working directory: its
    folder; figures as the kernel's inline backend draws them, PNG)."""
    os.environ.pop("MPLBACKEND", None)  # the kernel's inline backend, which keeps the figures
    notebook = nbformat.read(path, as_version=4)
    client = NotebookClient(
        notebook,
        timeout=600,
        kernel_name="python3",
        record_timing=False,  # no timestamps: a re-run changes the file only if outputs change
        resources={"metadata": {"path": str(path.parent)}},
    )
    client.execute()
    return notebook


def main() -> int:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "notebooks" / "pi_tuning.ipynb"
    notebook = execute(path)
    nbformat.write(notebook, path)
    figures = sum(
        "image/png" in output.get("data", {})
        for cell in notebook.cells
        if cell.cell_type == "code"
        for output in cell.outputs
    )
    print(f"executed {path} and stored it with its outputs ({figures} figures)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
