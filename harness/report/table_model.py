"""A report table as data (what the tables compute) apart from its Typst (how the
document shows it), and the number formats the tables share."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Cell:
    text: str
    bold: bool = False  # the best of its category, or a table's reference
    alarm: bool = False  # a value to worry about: shown red
    colspan: int = 1


@dataclass(frozen=True)
class Row:
    cells: tuple[Cell, ...]
    paper: bool = False  # the paper's values, shown apart from ours


@dataclass(frozen=True)
class Table:
    title: str  # "Table 5", as the paper numbers it
    caption: str  # Typst markup
    header: tuple[str, ...]
    rows: tuple[Row, ...]
    labels: int  # leading text columns; the others hold numbers
    merged: int = 0  # leading columns whose repeated values span rows


def cells(*texts: str) -> tuple[Cell, ...]:
    return tuple(Cell(text) for text in texts)


def missing(value: object) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def magnitude(value: float) -> str:
    """Three significant digits or whole numbers: 1600, 13.3, 0.81 (the paper's style)."""
    if missing(value):
        return "—"
    if abs(value) >= 100:
        return f"{value:.0f}"
    return f"{value:.1f}" if abs(value) >= 10 else f"{value:.2f}"


def ratio(value: float) -> str:
    return "—" if missing(value) else f"{value:.2f}"


def one_decimal(value: float) -> str:
    return "—" if missing(value) else f"{value:.1f}"


def triangle_count(triangles: int) -> str:
    """1040000 -> '1.04 Mtris' (the paper's row header), 863 -> '863 tris'."""
    if triangles >= 1_000_000:
        return f"{triangles / 1e6:.2f} Mtris"
    return f"{triangles / 1e3:.1f} Ktris" if triangles >= 10_000 else f"{triangles} tris"
