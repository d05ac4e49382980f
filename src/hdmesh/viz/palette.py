"""One colour per level, shared by every picture hdmesh draws.

Level ``k`` has the same colour in the 2D layer map (``layers.png``), the marks of the 2D and 3D
levels figures (``levels.png``: a node removed after level ``k`` has ``k`` as its coarsest level)
and the per-level curves of ``track``'s plots, so one legend reads them all.  The colours are
Okabe-Ito's (told apart by colour-blind readers), repeated past eight levels.
"""

from __future__ import annotations

__all__ = ["LEVEL_COLOURS", "level_colour", "level_colour_hex", "draw_level_legend", "LEGEND_ROW"]

#: level 0 (finest) first
LEVEL_COLOURS = [(0, 114, 178), (230, 159, 0), (0, 158, 115), (204, 121, 167), (86, 180, 233), (213, 94, 0),
                 (240, 228, 66), (0, 0, 0)]

#: pixel height of one legend row
LEGEND_ROW = 16


def level_colour(level: int) -> tuple:
    """The RGB colour of level number ``level``.

    >>> level_colour(0), level_colour(8) == level_colour(0)
    ((0, 114, 178), True)
    """
    return LEVEL_COLOURS[int(level) % len(LEVEL_COLOURS)]


def level_colour_hex(level: int) -> str:
    """:func:`level_colour` as matplotlib's ``'#rrggbb'``.

    >>> level_colour_hex(1)
    '#e69f00'
    """
    r, g, b = level_colour(level)
    return f"#{r:02x}{g:02x}{b:02x}"


def draw_level_legend(draw, x: int, y: int, rows) -> int:
    """Draw legend rows ``[(level, text, filled), ...]`` with Pillow at ``(x, y)``: a swatch in the
    level's colour (a filled or an empty square, as the marks are drawn) and the text.  Returns the
    height used."""
    for j, (level, text, filled) in enumerate(rows):
        col = level_colour(level)
        top = y + LEGEND_ROW * j
        box = (x, top + 2, x + 10, top + 12)
        if filled:
            draw.rectangle(box, fill=col, outline=(0, 0, 0))
        else:
            draw.rectangle(box, outline=col, width=2)
        draw.text((x + 18, top + 1), text, fill=(0, 0, 0))
    return LEGEND_ROW * len(rows)
