"""The colours of the report's figures and of the grasp renders: one per label, everywhere.

:mod:`graspqm.report` and :mod:`graspqm.grasp_figures` import them from here.
"""

from __future__ import annotations

#: One colour per label, everywhere (figures and renders).
CATEGORY_COLOURS: dict[str, str] = {
    "robust": "#2e9e44",    # green
    "fragile": "#f0a202",   # amber
    "futile": "#d62c2c",    # red
    "stable": "#2e9e44",
    "unstable": "#d62c2c",
    "excluded": "#8c8c8c",
}
OURS_COLOURS = ("#1f4e9c", "#7fa7de")    # our CV mean, our test accuracy
PAPER_COLOURS = ("#4d4d4d", "#b3b3b3")   # the paper's train, test
#: Hands, in order of their names (no green, amber or red: those are the labels')
HAND_COLOURS = ("#1f4e9c", "#7b4fa0", "#5f5f5f", "#1b9aaa", "#8c564b", "#e377c2")


def hex_to_rgb(colour: str) -> tuple[int, int, int]:
    """``"#rrggbb"`` -> (r, g, b) in 0..255."""
    c = colour.lstrip("#")
    return int(c[0:2], 16), int(c[2:4], 16), int(c[4:6], 16)
