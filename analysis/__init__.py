"""The analysis notebooks of colony, and the runner that executes them (``python -m analysis``).

- ``foraging_efficiency.ipynb``: a `mesa.batch_run` sweep of colony size x strategy x sharing
  over seeds: food per distance, time to first find, return ratios, coverage over time.
- ``exploration.ipynb``: one explorer: out and return ratios against obstacle density, and the
  paper's figure 16 (edge following) drawn.

Each notebook reads ``SIZE`` (``"small"`` or ``"full"``) and ``OUT`` (where it writes its
figures) from its cell tagged ``parameters``; `analysis.runner` replaces that cell, executes the
notebook with nbclient and writes it as HTML beside the figures. Each notebook also computes
its findings from the data (`common.compare`, `common.Findings`) and writes them to
``OUT/findings.md`` (laid out as the README's findings) and ``OUT/findings.csv``.
"""

from analysis.runner import NOTEBOOKS, SIZES, execute_notebook, main

__all__ = ["NOTEBOOKS", "SIZES", "execute_notebook", "main"]
