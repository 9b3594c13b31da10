"""What every thesis reproduction (``./racoon repro NAME --out DIR``) shares: its folder, its metrics, its plots.

No rclpy here: the reproductions run the pure cores.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any


def reproduction_arguments(
    description: str, argv: Sequence[str] | None, configure: Callable[[argparse.ArgumentParser], None] | None = None
) -> argparse.Namespace:
    """Parse ``--out DIR`` (created) and whatever ``configure`` adds to the parser."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=Path, required=True, help="output folder (metrics.json and PNG figures)")
    if configure is not None:
        configure(parser)
    arguments = parser.parse_args(argv)
    arguments.out.mkdir(parents=True, exist_ok=True)
    return arguments


def output_folder(description: str, argv: Sequence[str] | None) -> Path:
    """Parse ``--out DIR`` and create the folder."""
    return reproduction_arguments(description, argv).out


def write_metrics(out: Path, metrics: dict[str, Any]) -> Path:
    path = out / "metrics.json"
    path.write_text(json.dumps(metrics, indent=2) + "\n")
    return path


def pyplot() -> ModuleType:
    """matplotlib's pyplot on the file-only Agg backend (no display on a lab machine or in CI)."""
    import matplotlib  # noqa: PLC0415 - only the reproductions draw

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def save_figure(figure: Any, path: Path, dpi: int = 110) -> Path:
    """Lay out, write the PNG and free the figure (pyplot keeps every open figure otherwise)."""
    figure.tight_layout()
    figure.savefig(path, dpi=dpi)
    import matplotlib.pyplot as plt  # noqa: PLC0415 - pyplot() has loaded it already

    plt.close(figure)
    return path
