"""Figure titles that fit: matplotlib clips a title wider than the figure (it does not shrink
or wrap it), and the study's titles name the gear set, torque, damping, backlash and
stiffness model, often more than one line holds. :func:`fit_titles` wraps each one that would
not fit onto as many lines as it needs, just before the figure is rendered
(:func:`gearjax.writing.figure_bytes`)."""

from __future__ import annotations

import textwrap

WIDTH = 0.84
"""Widest line of a title, as a fraction of the figure's width: a title is centred on its
Axes, which a colour bar or a legend outside may push off the figure's centre."""


def fit_titles(fig) -> None:
    """Wrap every Axes title and the figure's suptitle of ``fig`` that is wider than
    :data:`WIDTH` of the figure (measured with the figure's renderer)."""
    renderer = fig.canvas.get_renderer()
    limit = WIDTH * fig.bbox.width
    texts = [ax.title for ax in fig.axes]
    if getattr(fig, "_suptitle", None) is not None:
        texts.append(fig._suptitle)
    for text in texts:
        content = text.get_text()
        if not content:
            continue
        flat = " ".join(content.split())
        for _ in range(4):  # (a wrapped line can come out a little wider than estimated)
            width = text.get_window_extent(renderer).width  # (of its widest line)
            if width <= limit:
                break
            widest = max(len(line) for line in text.get_text().splitlines())
            chars = max(20, int(widest * limit / width))
            text.set_text(textwrap.fill(flat, chars))
