"""JSON outputs: a products' summary written whole — ``summary.json`` (through the tables
sinks) and the Monte Carlo's ``montecarlo.json``.

Each file is written atomically (:mod:`.atomic`): a crash or kill leaves the previous complete
file or none, and a symlink at the path is refused, never followed. The text is the typed
summary's (its model fixes the keys, their order and absent sections).
"""

from __future__ import annotations

from pathlib import Path

from ..products.montecarlo import MonteCarloProducts
from ..products.summary import SummaryModel, summary_json
from .atomic import output_folder, write_text

__all__ = ["MONTECARLO_JSON", "write_json", "write_montecarlo"]

MONTECARLO_JSON = "montecarlo.json"


def write_json(summary: SummaryModel, path: Path) -> Path:
    """A typed summary as its JSON (:func:`~ops_replay.products.summary.summary_json`) at
    ``path``, atomically; raises ``OSError`` on failure."""
    return write_text(Path(path), summary_json(summary))


def write_montecarlo(products: MonteCarloProducts, out_dir: Path) -> Path:
    """``<out_dir>/montecarlo.json``: the Monte Carlo's summary (``out_dir`` created)."""
    out_dir = output_folder(Path(out_dir))
    return write_json(products.summary, out_dir / MONTECARLO_JSON)
