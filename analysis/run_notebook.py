"""Executes a notebook headless (nbclient), failing on the first cell that fails.

    python analysis/run_notebook.py RESULTS SWEEP FIGURES [NOTEBOOK]

RESULTS, SWEEP and FIGURES reach the notebook's parameter cell as TACTBENCH_RESULTS,
TACTBENCH_SWEEP and TACTBENCH_FIGURES. The executed notebook is written next to the
figures.
"""

import os
import sys
from pathlib import Path

import nbformat
from nbclient import NotebookClient

HERE = Path(__file__).resolve().parent


def run(results, sweep, figures, notebook=HERE / "dimensions.ipynb"):
    os.environ["TACTBENCH_RESULTS"] = str(Path(results).resolve())
    os.environ["TACTBENCH_SWEEP"] = sweep
    os.environ["TACTBENCH_FIGURES"] = str(Path(figures).resolve())
    nb = nbformat.read(notebook, as_version=4)
    client = NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(HERE)}})
    client.execute()
    Path(figures).mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, Path(figures) / Path(notebook).name)
    return nb


if __name__ == "__main__":
    if len(sys.argv) not in (4, 5):
        sys.exit(__doc__)
    run(*sys.argv[1:])
