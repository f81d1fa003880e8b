"""The paper's own Tables 1–7, transcribed in ``data/paper/table<N>.csv``, for side-by-side display.

Each file starts with ``# key: value`` comment lines (``source`` is the paper's caption,
``kind`` is ``grid`` or ``methods``, ``keys`` names the physics variables in the order the
paper writes them, ``metric`` is ``success`` or ``error``), then a CSV body laid out as the
paper prints it:

* ``grid`` (Tables 1, 2, 6, 7): first column ``train``, one column per test setting, then
  ``Avg``. Headings are the paper's: ``4`` for one variable, ``(0.1,1)`` for two (in
  ``keys`` order: Table 7 writes (pole, cart)).
* ``methods`` (Tables 3, 4, 5): one column per key (``mass``, or ``cart_mass,pole_mass``),
  then one column per method (``oracle``, ``joint``, ``per``, ``td``, ``rgsc``); the last row
  is ``Avg``.

:func:`load_paper_table` relabels rows and columns with rgsc's setting labels
(``mass=4``, ``cart_mass=1,pole_mass=0.1``, as :func:`rgsc.names.setting_label`
writes them), so a paper table lines up with ours by label. The numbers are the paper's,
never recomputed: its ``Avg`` cells are kept as printed.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from rgsc.names import setting_label
from rgsc.paths import PAPER_TABLES

PAPER_TABLE_NAMES = tuple(f"table{i}" for i in range(1, 8))


@dataclass(frozen=True)
class PaperTable:
    name: str
    caption: str
    """The paper's caption (the file's ``# source:`` line)."""
    kind: str
    """``grid`` or ``methods``."""
    keys: tuple[str, ...]
    metric: str
    frame: pd.DataFrame
    """Grid: train label × (test labels + ``Avg``). Methods: (test labels + ``Avg``) × method."""
    meta: dict[str, str]


def _parse_heading(text: str, keys: tuple[str, ...]) -> str:
    """``"4"`` or ``"(0.1,1)"`` (values in ``keys`` order) -> rgsc's setting label."""
    text = str(text).strip()
    if text.lower() == "avg":
        return "Avg"
    parts = [p for p in text.strip("()").split(",") if p.strip()]
    if len(parts) != len(keys):
        raise ValueError(f"heading {text!r} does not have one value per key {keys}")
    return setting_label({k: float(v) for k, v in zip(keys, parts, strict=True)})


def read_commented_csv(path: str | Path) -> tuple[dict[str, str], pd.DataFrame]:
    """Leading ``# key: value`` lines as a dict, and the CSV body after them."""
    meta: dict[str, str] = {}
    body: list[str] = []
    in_header = True
    for line in Path(path).read_text().splitlines(keepends=True):
        if in_header and line.startswith("#"):
            key, _, value = line[1:].partition(":")
            meta[key.strip()] = value.strip()
            continue
        in_header = False
        body.append(line)
    return meta, pd.read_csv(io.StringIO("".join(body)), dtype=str, keep_default_na=False)


def load_paper_table(name: str, root: str | Path | None = None) -> PaperTable:
    """The paper's table ``name`` (``table1`` .. ``table7``), relabelled with rgsc's labels."""
    if name not in PAPER_TABLE_NAMES:
        raise ValueError(f"the paper has no {name!r} (known: {', '.join(PAPER_TABLE_NAMES)})")
    path = Path(root or PAPER_TABLES) / f"{name}.csv"
    meta, raw = read_commented_csv(path)
    for k in ("source", "kind", "keys", "metric"):
        if k not in meta:
            raise ValueError(f"{path}: missing '# {k}:' line")
    keys = tuple(k.strip() for k in meta["keys"].split(","))
    kind = meta["kind"]
    if kind == "grid":
        index = [_parse_heading(v, keys) for v in raw["train"]]
        columns = [_parse_heading(c, keys) for c in raw.columns[1:]]
        frame = pd.DataFrame(raw.iloc[:, 1:].to_numpy(dtype=float), index=index, columns=columns)
        frame.index.name, frame.columns.name = "train", "test"
    elif kind == "methods":
        methods = [c for c in raw.columns if c not in keys]
        index = []
        for _, row in raw.iterrows():
            first = str(row[keys[0]]).strip()
            if first.lower() == "avg":
                index.append("Avg")
            else:
                index.append(setting_label({k: float(row[k]) for k in keys}))
        frame = pd.DataFrame(raw[methods].to_numpy(dtype=float), index=index, columns=methods)
        frame.index.name, frame.columns.name = "test", "method"
    else:
        raise ValueError(f"{path}: unknown kind {kind!r} (grid or methods)")
    return PaperTable(name, meta["source"], kind, keys, meta["metric"], frame, meta)


def paper_tables(root: str | Path | None = None) -> dict[str, PaperTable]:
    """Every transcribed table, by name."""
    return {n: load_paper_table(n, root) for n in PAPER_TABLE_NAMES}
