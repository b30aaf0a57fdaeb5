"""A Markdown summary beside any dataset output: results, figures, settings and definitions.

``write_summary(ds, path, figures)`` works on any xarray Dataset: the ``accuracy``, ``study``,
``tolerance`` and ``mission`` outputs all call it once. The page has, in this order:

1. the title and any notes the caller gives;
2. the results: the caller's tables (:class:`Table`), or, by
   default, one table per group of small variables sharing their dimensions;
3. the figures, embedded by relative path, each with its caption;
4. the settings: every scalar attribute of the dataset (the run settings);
5. the definitions: every variable and coordinate with its dimensions, units and meaning
   (``long_name``, ``definition``/``description``/``comment`` attributes), and the dataset's
   ``*_definition``/``*_convention`` attributes;
6. the scene: the full scene TOML the run used (``scene_toml`` attribute), folded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from sunsim.atomic import atomic_text

#: Dimensions over samples: variables along them are data, not summary rows.
SAMPLE_DIMS = frozenset({"case", "repeat", "cal_point", "xyz", "row", "col", "time", "sample",
                         "pixel", "element", "power"})
#: Attributes too long or too structured for the settings table (shown elsewhere or omitted).
LONG_ATTRS = frozenset({"scene_toml", "outputs", "study_toml", "mission_toml", "versions",
                        "Conventions", "history"})
MAX_ROWS = 60


@dataclass(frozen=True)
class Table:
    """A titled table of text cells with the legend lines printed under it."""

    title: str
    header: Sequence[str]
    rows: Sequence[Sequence[str]]
    legend: Sequence[str] = field(default_factory=tuple)
    #: Columns aligned left (the others are numbers, aligned right).
    text_columns: int = 1


def cell(value: object) -> str:
    """One value as table text: 4 significant digits, '–' for NaN, yes/no for booleans."""
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return f"{int(value):,}" if abs(int(value)) >= 10_000 else str(int(value))
    if isinstance(value, float | np.floating):
        return "–" if not math.isfinite(float(value)) else f"{float(value):.4g}"
    return str(value)


def _escape(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    """GitHub Markdown table lines."""
    lines = ["| " + " | ".join(_escape(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(_escape(c) for c in row) + " |" for row in rows]
    return lines


def _table_lines(table: Table) -> list[str]:
    lines = [f"**{table.title}**", "", *markdown_table(table.header, table.rows), ""]
    lines += [f"- {line}" for line in table.legend]
    return [*lines, ""]


def label(var: xr.DataArray, name: str) -> str:
    """A column header: the long name (or the name) and the units."""
    units = var.attrs.get("units")
    base = var.attrs.get("long_name") or name
    return f"{base} ({units})" if units and units != "1" else str(base)


def variable_tables(ds: xr.Dataset, max_rows: int = MAX_ROWS) -> list[Table]:
    """Default results: variables with no sample dimension, one table per shared set of
    dimensions (a row per coordinate combination, at most ``max_rows``)."""
    groups: dict[tuple[str, ...], list[str]] = {}
    for name, var in ds.data_vars.items():
        if var.ndim and not SAMPLE_DIMS & set(var.dims) and var.dtype.kind in "biuf":
            groups.setdefault(tuple(var.dims), []).append(str(name))
    tables = []
    for dims, names in groups.items():
        stacked = ds[names].stack(_row=dims) if len(dims) > 1 else ds[names]
        index_dim = "_row" if len(dims) > 1 else dims[0]
        n = stacked.sizes[index_dim]
        rows = []
        for k in range(min(n, max_rows)):
            point = stacked.isel({index_dim: k})
            keys = [cell(point[d].values.item()) for d in dims]
            rows.append(keys + [cell(point[v].values.item()) for v in names])
        legend = [f"first {max_rows} of {n} rows; all in the netCDF file."] if n > max_rows else []
        header = [label(ds[d], d) if d in ds.coords else d for d in dims]
        tables.append(Table(f"by {', '.join(dims)}",
                            header + [label(ds[v], v) for v in names], rows, legend,
                            text_columns=len(dims)))
    return tables


def definition(var: xr.DataArray, ds: xr.Dataset, name: str) -> str:
    """What a variable means: its own attributes, or the dataset's ``<name>_definition``."""
    parts = [var.attrs.get(k) for k in ("long_name", "definition", "description", "comment")]
    parts.append(ds.attrs.get(f"{name}_definition"))
    seen: list[str] = []
    for p in parts:
        if p and str(p) not in seen:
            seen.append(str(p))
    return "; ".join(seen) or "–"


def definition_rows(ds: xr.Dataset) -> list[list[str]]:
    """One row per coordinate and variable: name, dimensions, units, meaning."""
    rows = []
    for kind, items in (("coordinate", ds.coords.items()), ("variable", ds.data_vars.items())):
        for name, var in items:
            dims = ", ".join(str(d) for d in var.dims) or "scalar"
            rows.append([f"`{name}`", kind, dims, str(var.attrs.get("units", "–")),
                         definition(var, ds, str(name))])
    return rows


def settings_rows(ds: xr.Dataset) -> list[list[str]]:
    """Scalar attributes (the run settings), definitions and long texts left out."""
    rows = []
    for key, value in ds.attrs.items():
        if key in LONG_ATTRS or key.endswith(("_definition", "_convention")):
            continue
        text = cell(value.item() if isinstance(value, np.generic) else value)
        if len(text) > 200:
            text = text[:197] + "…"
        rows.append([f"`{key}`", text])
    return rows


def summary_markdown(ds: xr.Dataset, figures: Sequence[Path] | Mapping[Path, str] = (), *,
                     base: Path | None = None, title: str | None = None,
                     tables: Sequence[Table] | None = None, notes: Sequence[str] = (),
                     files: Sequence[Path] = ()) -> str:
    """The summary page as Markdown text; figure and file links relative to ``base``."""
    def rel(p: Path) -> str:
        p = Path(p)
        try:
            return p.resolve().relative_to(base.resolve()).as_posix() if base else p.as_posix()
        except ValueError:
            return p.as_posix()

    scene = ds.attrs.get("scene", "")
    kind = ds.attrs.get("kind", "")
    head = title or " ".join(x for x in (str(scene), f"({kind})" if kind else "", "summary") if x)
    lines = [f"# {head}", ""]
    lines += [*(f"{n}\n" for n in notes)]
    lines += ["## Results", ""]
    for table in (variable_tables(ds) if tables is None else tables):
        lines += _table_lines(table)
    captions = dict(figures) if isinstance(figures, Mapping) else {Path(f): "" for f in figures}
    if captions:
        lines += ["## Figures", ""]
        for path, caption in captions.items():
            name = Path(path).stem.replace("_", " ")
            lines += [f"![{name}]({rel(path)})", "", f"*{caption or name}*", ""]
    if files:
        lines += ["## Files", "", *(f"- [{Path(f).name}]({rel(f)})" for f in files), ""]
    lines += ["## Settings", "", *markdown_table(("setting", "value"), settings_rows(ds)), ""]
    defs = [[f"`{k}`", str(v)] for k, v in ds.attrs.items()
            if k.endswith(("_definition", "_convention"))]
    lines += ["## Definitions", "", *markdown_table(
        ("name", "kind", "dimensions", "units", "meaning"), definition_rows(ds)), ""]
    if defs:
        lines += [*markdown_table(("term", "definition"), defs), ""]
    if "scene_toml" in ds.attrs:
        lines += ["## Scene", "", "<details><summary>the scene TOML this run used</summary>", "",
                  "```toml", str(ds.attrs["scene_toml"]).rstrip(), "```", "", "</details>", ""]
    return "\n".join(lines)


def write_summary(ds: xr.Dataset, path: str | Path,
                  figures: Sequence[Path] | Mapping[Path, str] = (), *,
                  title: str | None = None, tables: Sequence[Table] | None = None,
                  notes: Sequence[str] = (), files: Sequence[Path] = ()) -> Path:
    """Write the Markdown summary of ``ds`` to ``path`` (atomically); returns the path.

    ``figures``: PNG paths (or a mapping path → caption) embedded relative to the page;
    ``files``: other outputs linked (the netCDF file); ``tables``: the results tables (default
    :func:`variable_tables`); ``notes``: paragraphs under the title.
    """
    path = Path(path)
    text = summary_markdown(ds, figures, base=path.parent, title=title, tables=tables,
                            notes=notes, files=files)
    return atomic_text(path, text)
