"""Occupancy grids: the scenario's obstacle grid and Moving AI street maps (docs/model.md section 1).

A grid is a boolean array ``blocked[x, y]`` (x = column, y = row) of square cells of side
``cell``. Cell ``(x, y)`` covers ``[x*cell, (x+1)*cell) x [y*cell, (y+1)*cell)``
(docs/interface.md). Scenario grids use metres (``cell = S / G``); Moving AI maps use cell
units (``cell = 1``), with (0, 0) the upper-left cell as in the ``.map`` files.

Segment tests are exact: a segment is cut at every crossing with a vertical or horizontal
grid line, and each piece lies inside exactly one cell, so the cells a segment traverses
are found without sampling.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from formulations.core.errors import InputError
from formulations.core.jit import njit
from formulations.core.jsonfile import read_text

#: Width of the band around a grid line inside which a point counts as lying on it.
_ON_LINE = 1e-9
#: Pieces of a segment shorter than this (in parameter t) are corner touches, not traversals.
_MIN_PIECE = 1e-12


@dataclass(frozen=True, eq=False)
class Grid:
    """An occupancy grid: ``blocked[x, y]`` is True where cell (x, y) is an obstacle."""

    blocked: np.ndarray
    cell: float = 1.0

    def __post_init__(self):
        blocked = np.asarray(self.blocked, dtype=bool)
        if blocked.ndim != 2 or min(blocked.shape) < 1:
            raise InputError(f"grid: blocked must be a non-empty 2-D array, got shape {blocked.shape}")
        if not (np.isfinite(self.cell) and self.cell > 0):
            raise InputError(f"grid: cell size must be positive, got {self.cell}")
        blocked.setflags(write=False)
        object.__setattr__(self, "blocked", blocked)

    @property
    def width(self) -> int:
        return self.blocked.shape[0]

    @property
    def height(self) -> int:
        return self.blocked.shape[1]

    @property
    def n_free(self) -> int:
        return int(self.blocked.size - np.count_nonzero(self.blocked))

    def in_bounds(self, cells) -> np.ndarray:
        """True where integer cell coordinates ``cells[..., 2]`` lie inside the grid."""
        c = np.asarray(cells)
        return (c[..., 0] >= 0) & (c[..., 0] < self.width) & (c[..., 1] >= 0) & (c[..., 1] < self.height)

    def is_free(self, cells) -> np.ndarray:
        """True where ``cells[..., 2]`` are inside the grid and not blocked."""
        c = np.asarray(cells, dtype=np.int64)
        inside = self.in_bounds(c)
        x = np.where(inside, c[..., 0], 0)
        y = np.where(inside, c[..., 1], 0)
        return inside & ~self.blocked[x, y]

    def cell_of(self, points) -> np.ndarray:
        """Integer cell ``floor(p / cell)`` containing each point ``points[..., 2]``."""
        return np.floor(np.asarray(points, dtype=float) / self.cell).astype(np.int64)

    def centre(self, cells) -> np.ndarray:
        """Centre point of each cell ``cells[..., 2]``, in the grid's length unit."""
        return (np.asarray(cells, dtype=float) + 0.5) * self.cell

    def segments_hit(self, p0, p1, *, closed: bool = False) -> np.ndarray:
        """Whether each segment ``p0[i] -> p1[i]`` meets a blocked cell (or leaves the grid).

        ``closed=False`` tests the open cells (the segment must pass through a blocked
        cell's interior: the link model's line of sight, docs/model.md section 3).
        ``closed=True`` tests the closed cells, so touching a blocked cell's edge or corner
        counts too: this is motion checking without corner cutting (docs/model.md section 6),
        under which a diagonal step between cell centres is free exactly when both side
        cells are free.

        Exact: the segment is split at its crossings with the grid lines; every piece
        between two consecutive crossings lies in one cell, found from its midpoint; with
        ``closed`` every crossing point is also tested against all cells touching it.
        """
        a = np.atleast_2d(np.asarray(p0, dtype=float)) / self.cell
        b = np.atleast_2d(np.asarray(p1, dtype=float)) / self.cell
        a, b = np.broadcast_arrays(a, b)
        if not closed:  # the line of sight of every link table: compiled, same pieces and cells
            return _open_hits(np.ascontiguousarray(a), np.ascontiguousarray(b), self.blocked, _MIN_PIECE)
        t = _crossing_parameters(a, b)
        d = b - a
        mids = 0.5 * (t[:, 1:] + t[:, :-1])
        real_piece = (t[:, 1:] - t[:, :-1]) > _MIN_PIECE
        pts = a[:, None, :] + mids[..., None] * d[:, None, :]
        hit = np.any(real_piece & self._blocked_at(np.floor(pts).astype(np.int64)), axis=1)
        cross = a[:, None, :] + t[..., None] * d[:, None, :]
        for dx in (-_ON_LINE, _ON_LINE):
            for dy in (-_ON_LINE, _ON_LINE):
                shifted = np.floor(cross + np.array([dx, dy])).astype(np.int64)
                hit |= np.any(self._blocked_at(shifted), axis=1)
        return hit

    def segment_hits(self, p0, p1, *, closed: bool = False) -> bool:
        """``segments_hit`` for one segment."""
        return bool(self.segments_hit(np.asarray(p0)[None], np.asarray(p1)[None], closed=closed)[0])

    def _blocked_at(self, cells: np.ndarray) -> np.ndarray:
        """Blocked-or-outside test for integer cells; outside the grid counts as blocked."""
        return ~self.is_free(cells)


@njit(cache=True)
def _open_hits(a, b, blocked, min_piece):  # pragma: no cover - compiled
    """``segments_hit(closed=False)`` for segments a->b in cell units: the same crossing
    parameters as ``_crossing_parameters`` (per axis already in order, merged instead of
    sorted), the same piece midpoints, the same cell lookups; early exit at the first hit."""
    W, H = blocked.shape
    n = a.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    tx = np.empty(W + H + 4)
    ty = np.empty(W + H + 4)
    for i in range(n):
        ax, ay, bx, by = a[i, 0], a[i, 1], b[i, 0], b[i, 1]
        dx, dy = bx - ax, by - ay
        nx = _axis_params(ax, bx, dx, tx)
        ny = _axis_params(ay, by, dy, ty)
        prev = 0.0
        jx, jy = 0, 0
        while True:
            if jx < nx and (jy >= ny or tx[jx] <= ty[jy]):
                cur = tx[jx]
                jx += 1
            elif jy < ny:
                cur = ty[jy]
                jy += 1
            else:
                cur = 1.0
            if cur - prev > min_piece:
                mid = 0.5 * (cur + prev)
                cx, cy = np.floor(ax + mid * dx), np.floor(ay + mid * dy)
                if cx < 0 or cy < 0 or cx >= W or cy >= H or blocked[int(cx), int(cy)]:
                    out[i] = True
                    break
            if cur == 1.0 and jx >= nx and jy >= ny:
                break
            prev = cur
    return out


@njit(cache=True)
def _axis_params(a, b, d, out):  # pragma: no cover - compiled
    """The parameters in (0, 1) where a + t d crosses an integer line, increasing; their count."""
    if d == 0:
        return 0
    lo = np.floor(min(a, b))
    n_lines = int(np.floor(max(a, b)) - lo + 1)
    m = 0
    for k in range(n_lines):
        kk = k if d > 0 else n_lines - 1 - k
        t = (lo + kk - a) / d
        if t > 0 and t < 1:
            out[m] = t
            m += 1
    return m


def _crossing_parameters(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sorted parameters t in [0, 1] where segments a->b cross integer grid lines.

    Rows are padded with 1.0 (zero-length pieces, ignored by the caller). Includes 0 and 1.
    """
    lo = np.floor(np.minimum(a, b))
    n_lines = (np.floor(np.maximum(a, b)) - lo + 1).astype(np.int64)
    width = int(n_lines.max(initial=1))
    offsets = np.arange(width)
    lines = lo[:, None, :] + offsets[None, :, None]  # (n, width, 2)
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (lines - a[:, None, :]) / d[:, None, :]
    valid = (offsets[None, :, None] < n_lines[:, None, :]) & (d[:, None, :] != 0) & (t > 0) & (t < 1)
    t = np.where(valid, t, 1.0).reshape(len(a), -1)
    ends = np.tile([0.0, 1.0], (len(a), 1))
    return np.sort(np.concatenate([ends, t], axis=1), axis=1)


def grid_from_cells(width: int, height: int, cells, cell: float = 1.0) -> Grid:
    """A grid with the listed ``[x, y]`` cells blocked."""
    blocked = np.zeros((width, height), dtype=bool)
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(c):
        blocked[c[:, 0], c[:, 1]] = True
    return Grid(blocked, cell)


_PASSABLE = frozenset(".G")
_BLOCKED = frozenset("@OTSW")


def load_movingai(path: str | Path) -> Grid:
    """Read a Moving AI ``.map`` file (``type octile``, ``height``, ``width``, ``map``, rows).

    ``.`` and ``G`` are passable; ``@ O T S W`` are blocked (Moving AI's street maps use
    only ``.`` and ``@``). Row 0 of the file is y = 0. Cell size 1.
    """
    path = Path(path)
    lines = read_text(path, "map").splitlines()
    header = {}
    i = 0
    while i < len(lines) and lines[i].strip() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0]] = parts[1]
        elif parts:
            raise InputError(f"{path}: line {i + 1}: malformed header line {lines[i]!r}")
        i += 1
    if header.get("type", "octile") != "octile":
        raise InputError(f"{path}: map type {header['type']!r} is not supported (only 'type octile')")
    try:
        height, width = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise InputError(f"{path}: header must give integer 'height' and 'width' before 'map'") from None
    for name, value in (("height", height), ("width", width)):
        if value < 1:
            raise InputError(f"{path}: {name} must be a positive integer, got {value}")
    rows = [r.rstrip("\r\n") for r in lines[i + 1 : i + 1 + height]]
    if i >= len(lines) or len(rows) != height or any(len(r) != width for r in rows):
        raise InputError(f"{path}: expected {height} rows of {width} characters after 'map'")
    chars = np.array([list(r) for r in rows], dtype="<U1")  # (height, width), [y, x]
    unknown = set(np.unique(chars)) - _PASSABLE - _BLOCKED
    if unknown:
        raise InputError(f"{path}: unknown map characters {sorted(unknown)}")
    blocked = ~np.isin(chars, list(_PASSABLE))
    return Grid(blocked.T.copy(), 1.0)


@dataclass(frozen=True)
class ScenRow:
    """One row of a Moving AI ``.scen`` file: start and goal cells and the optimal octile length."""

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float


def load_movingai_scen(path: str | Path) -> list[ScenRow]:
    """Read a Moving AI ``.scen`` file (``version 1`` then tab-separated rows)."""
    path = Path(path)
    lines = read_text(path, "scenario list").splitlines()
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        parts = line.split("\t") if "\t" in line else line.split()
        if not parts or not line.strip():
            continue
        if len(parts) != 9:
            raise InputError(f"{path}: line {k}: expected 9 fields, got {len(parts)}")
        b, name, w, h, sx, sy, gx, gy, opt = parts
        rows.append(ScenRow(int(b), name, int(w), int(h), (int(sx), int(sy)), (int(gx), int(gy)), float(opt)))
    return rows
